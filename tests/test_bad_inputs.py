# ruff: noqa: E501  (one bad input per row: the table reads best unwrapped)
"""Every public entry point refuses bad input with a clear error (issue 16's table, tightened in issue 27).

Each row of `API` is one bad input: the call, the exact exception class it must raise (not a subclass,
not a base class), the parameter that the message must name, and a pattern that the message must match
from its first character. Every pattern starts with the name of the function or class that refused the
input, `name: `, and that name must be one the row's call uses: so the message comes from jaxrod's own
check, not from JAX, NumPy or h5py internals, and names the function, the parameter and (where it helps)
the value received and what is accepted. The message is one line.

The command-line rows run `jaxrod.frontends.cli.main` and require status 2 and one line on stderr
(after argparse's usage, for its own errors), without a traceback. That line must match the row's pattern
from its start, `jaxrod <command>: `, and name the row's key or option; and no other row's error may match
the pattern, so that each pattern tells its error apart from every other.
"""

import contextlib
import inspect
import io
import re

import h5py
import jax.numpy as jnp
import numpy as np
import pytest
from jaxrod.io import FileFormatError

import jaxrod
from jaxrod.scene import centered

ROD = jaxrod.ring(16, 1.0, 1, perturbation=(2, 0.1))
M = jaxrod.Moduli([1.0, 1.0, 0.8], 10.0)
GRID = jaxrod.Grid(8, 4.0)
DRY = jaxrod.Scene(ROD, M, jaxrod.Dry())
STOKES = jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.Stokes(GRID, 1.0))
OBS = {"t": [0.0, 0.01], "X": np.zeros((2, 16, 3))}
_R0 = jaxrod.straight(8, 1.5)
TWO = jaxrod.Scene(
    (jaxrod.Rod(_R0.X + 1.0, _R0.D, _R0.ds, closed=False), jaxrod.Rod(_R0.X + 2.0, _R0.D, _R0.ds, closed=False)), M,
    jaxrod.Dry(), terms=(jaxrod.Motor(0, 1.0, 1.0, rod_at=jaxrod.Rod(_R0.X + 1.0, _R0.D, _R0.ds, closed=False)), jaxrod.Tether(0, stiffness=1.0, rod=1, rod_at=jaxrod.Rod(_R0.X + 2.0, _R0.D, _R0.ds, closed=False))),
)  # fmt: skip
TR = jaxrod.Trajectory(
    t=np.arange(3.0), X=np.zeros((3, 16, 3)), D=np.zeros((3, 16, 3, 3)), energy=np.zeros(3),
    kinetic_energy=np.zeros(3), step=np.arange(3), ds=ROD.ds, closed=False,
)  # fmt: skip
TR2 = jaxrod.Trajectory(
    t=np.arange(3.0),
    X=(np.zeros((3, 16, 3)), np.zeros((3, 11, 3))),
    D=(np.zeros((3, 16, 3, 3)), np.zeros((3, 10, 3, 3))),
    energy=np.zeros(3),
    kinetic_energy=np.zeros(3),
    step=np.arange(3),
    ds=(ROD.ds, 0.1),
    closed=(True, False),
)  # two rods: a ring and an open rod
nan, inf = float("nan"), float("inf")

# (id, call, exception class, parameter named in the message, pattern the message matches from its start)
API = [
    # constructors
    # a vector where a declared scalar parameter belongs (jaxrod._declare: each class's declarations)
    ("Stokes mu vector", lambda: jaxrod.Stokes(GRID, [1.0, 2.0]), ValueError, "mu", r"Stokes: mu must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("NavierStokes rho vector", lambda: jaxrod.NavierStokes(GRID, [1.0, 2.0], 1.0), ValueError, "rho", r"NavierStokes: rho must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Contact distance vector", lambda: jaxrod.Contact([0.3, 0.3]), ValueError, "distance", r"Contact: distance must be a positive scalar; got \[0\.3, 0\.3\] \(shape \(2,\)\)"),
    ("Contact sharpness vector", lambda: jaxrod.Contact(0.3, sharpness=[1.0, 2.0]), ValueError, "sharpness", r"Contact: sharpness must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Motor rate vector", lambda: jaxrod.Motor(0, rate=[1.0, 2.0], initial=np.eye(3)), ValueError, "rate", r"Motor: rate must be a finite scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Dry drag vector", lambda: jaxrod.Dry([1.0, 1.0, 1.0]), ValueError, "drag", r"Dry: drag must be a positive scalar; got \[1\.0, 1\.0, 1\.0\] \(shape \(3,\)\)"),
    ("Tether stiffness vector", lambda: jaxrod.Tether((0, 1), np.zeros((2, 3)), stiffness=[1.0, 2.0, 3.0]), ValueError, "stiffness", r"Tether: stiffness must be a positive scalar; got \[1\.0, 2\.0, 3\.0\] \(shape \(3,\)\)"),
    ("Tether rotational_stiffness vector", lambda: jaxrod.Tether(triads=(0,), target_triads=np.eye(3), rotational_stiffness=[1.0, 2.0]), ValueError, "rotational_stiffness", r"Tether: rotational_stiffness must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Rod X shape", lambda: jaxrod.Rod(np.zeros((5, 2)), ROD.D, 0.1), ValueError, "X", r"Rod: X must have shape \(M, 3\) or \(M\+1, 3\); got \(5, 2\)"),
    ("Rod X str", lambda: jaxrod.Rod("x", ROD.D, 0.1), TypeError, "X", r"Rod: X must be an array of real numbers; got 'x'"),
    ("Rod ds str", lambda: jaxrod.Rod(ROD.X, ROD.D, "x"), TypeError, "ds", r"Rod: ds must be an array of real numbers; got 'x'"),
    ("Rod ds nan", lambda: jaxrod.Rod(ROD.X, ROD.D, nan), ValueError, "ds", r"Rod: ds must be a positive spacing; got nan"),
    ("Rod closed str", lambda: jaxrod.Rod(ROD.X, ROD.D, ROD.ds, closed="no"), TypeError, "closed", r"Rod: closed must be True or False; got 'no'"),
    ("Rod D not ortho", lambda: jaxrod.Rod(ROD.X, 2 * ROD.D, ROD.ds), ValueError, "D", r"Rod: D: triad at node 0 is not orthonormal: max \|DᵢDⱼᵀ − δᵢⱼ\| = 3"),
    ("Rod X nan", lambda: jaxrod.Rod(ROD.X.at[3, 0].set(nan), ROD.D, ROD.ds), ValueError, "X", r"Rod: every component of X must be finite; .*first at index \(3, 0\)"),
    ("Moduli a 2 comps", lambda: jaxrod.Moduli([1.0, 1.0], 1.0), ValueError, "a", r"Moduli: a must have 3 components; got shape \(2,\)"),
    ("Moduli a nan", lambda: jaxrod.Moduli(nan, 1.0), ValueError, "a", r"Moduli: every component of a must be positive and finite, in \(0, inf\); got \[nan"),
    ("Moduli a inf", lambda: jaxrod.Moduli(inf, 1.0), ValueError, "a", r"Moduli: every component of a must be positive and finite, in \(0, inf\); got \[inf"),
    ("Moduli b neg", lambda: jaxrod.Moduli(1.0, -2.0), ValueError, "b", r"Moduli: every component of b must be positive and finite, in \(0, inf\); got \[-2\.0"),
    ("Moduli a str", lambda: jaxrod.Moduli("x", 1.0), TypeError, "a", r"Moduli: a must be an array of real numbers; got 'x'"),
    ("Moduli a complex", lambda: jaxrod.Moduli(1j, 1.0), TypeError, "a", r"Moduli: a must be real; got the complex value 1j"),
    ("Moduli kappa nan", lambda: jaxrod.Moduli(1.0, 1.0, [0, 0, nan]), ValueError, "kappa", r"Moduli: every component of kappa must be finite; got \[0\.0, 0\.0, nan\]"),
    ("ring n str", lambda: jaxrod.ring("a", 1.0, 1), TypeError, "n", r"ring: n must be an integer ≥ 3; got 'a'"),
    ("ring n 2", lambda: jaxrod.ring(2, 1.0, 1), ValueError, "n", r"ring: n must be an integer ≥ 3; got 2\."),
    ("ring radius", lambda: jaxrod.ring(16, -1.0, 1), ValueError, "radius", r"ring: radius must be positive and finite; got -1\.0"),
    ("ring twist 1.5", lambda: jaxrod.ring(16, 1.0, 1.5), ValueError, "twist", r"ring: twist must be an integer; got 1\.5"),
    ("ring mode 0", lambda: jaxrod.ring(16, 1.0, 1, perturbation=(0, 0.1)), ValueError, "perturbation", r"ring: perturbation mode must be an integer ≥ 1; got 0"),
    ("ring amp nan", lambda: jaxrod.ring(16, 1.0, 1, perturbation=(2, nan)), ValueError, "perturbation", r"ring: perturbation amplitude must be finite; got nan"),
    ("ring pert shape", lambda: jaxrod.ring(16, 1.0, 1, perturbation=3), TypeError, "perturbation", r"ring: perturbation must be a \(mode, amplitude\) pair .*; got 3"),
    ("ring dtype", lambda: jaxrod.ring(16, 1.0, 1, dtype=jnp.int32), TypeError, "dtype", r"ring: dtype must be a floating dtype .*; got int32"),
    ("straight length", lambda: jaxrod.straight(8, 0.0), ValueError, "length", r"straight: length must be positive and finite; got 0\.0"),
    ("helix pitch", lambda: jaxrod.helix(8, 1.0, "x", 2.0), TypeError, "pitch", r"helix: pitch must be a real number; got str 'x'"),
    ("Grid n odd", lambda: jaxrod.Grid(7, 1.0), ValueError, "n", r"Grid: n must be an even integer ≥ 4; got 7"),
    ("Grid n str", lambda: jaxrod.Grid("a", 1.0), TypeError, "n", r"Grid: n must be an integer ≥ 4; got 'a'"),
    ("Grid length", lambda: jaxrod.Grid(8, -1.0), ValueError, "length", r"Grid: length must be positive and finite; got -1\.0"),
    ("Delta kind", lambda: jaxrod.Delta(0.5, "gauss"), ValueError, "kind", r"Delta: kind must be one of 'peskin4', 'cosine'; got 'gauss'"),
    ("Delta width", lambda: jaxrod.Delta(0.0), ValueError, "width", r"Delta: width must be positive and finite; got 0\.0"),
    ("Stokes mu str", lambda: jaxrod.Stokes(GRID, "x"), TypeError, "mu", r"Stokes: mu must be an array of real numbers; got 'x'"),
    ("Stokes mu nan", lambda: jaxrod.Stokes(GRID, nan), ValueError, "mu", r"Stokes: every component of mu must be positive and finite, in \(0, inf\); got nan"),
    ("Stokes mu inf", lambda: jaxrod.Stokes(GRID, inf), ValueError, "mu", r"Stokes: every component of mu must be positive and finite, in \(0, inf\); got inf"),
    ("Stokes grid", lambda: jaxrod.Stokes(8, 1.0), TypeError, "grid", r"Stokes: grid must be a jaxrod\.Grid; got int 8"),
    ("Stokes delta", lambda: jaxrod.Stokes(GRID, 1.0, 0.5), TypeError, "delta", r"Stokes: delta must be a jaxrod\.Delta; got float 0\.5"),
    ("Stokes delta width", lambda: jaxrod.Stokes(GRID, 1.0, jaxrod.Delta(0.3)), ValueError, "width", r"Delta: width/h must be a positive integer .*; got width = 0\.3, h = 0\.5, width/h = 0\.6"),
    ("NS rho", lambda: jaxrod.NavierStokes(GRID, 0.0, 1.0), ValueError, "rho", r"NavierStokes: every component of rho must be positive and finite, in \(0, inf\); got 0\.0"),
    ("NS advect", lambda: jaxrod.NavierStokes(GRID, 1.0, 1.0, advect="yes"), TypeError, "advect", r"NavierStokes: advect must be True or False; got 'yes'"),
    ("Dry drag inf", lambda: jaxrod.Dry(inf), ValueError, "drag", r"Dry: every component of drag must be positive and finite, in \(0, inf\); got inf"),
    ("Dry drag str", lambda: jaxrod.Dry("x"), TypeError, "drag", r"Dry: drag must be an array of real numbers; got 'x'"),
    ("Scene rod", lambda: jaxrod.Scene("x", M, jaxrod.Dry()), TypeError, "rod", r"Scene: rod must be a jaxrod\.Rod; got str 'x'"),
    ("Scene moduli", lambda: jaxrod.Scene(ROD, 1.0, jaxrod.Dry()), TypeError, "moduli", r"Scene: moduli must be a jaxrod\.Moduli; got float 1\.0"),
    ("Scene fluid", lambda: jaxrod.Scene(ROD, M, "stokes"), TypeError, "fluid", r"Scene: fluid must be a fluid model .*; got str 'stokes'"),
    ("Scene outside box", lambda: jaxrod.Scene(ROD, M, jaxrod.Stokes(GRID, 1.0)), ValueError, "rod", r"Scene: the rod must lie inside the box \[0, 4\)³; its points span \[-0\.98"),
    ("Scene couples", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), couples="no"), TypeError, "couples", r"Scene: couples must be True or False; got 'no'"),
    ("Scene u for Stokes", lambda: jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.Stokes(GRID, 1.0), u=0), ValueError, "u", r"Scene: u is the initial velocity of a NavierStokes scene; got Stokes"),
    ("Scene dtype mix", lambda: jaxrod.Scene(jaxrod.ring(16, 1.0, 1, dtype=jnp.float32), M, jaxrod.Stokes(GRID, 1.0)), TypeError, "rod", r"Scene: the rod is float32 but the fluid's grid is float64; a scene has one dtype"),
    ("Scene rods empty", lambda: jaxrod.Scene((), M, jaxrod.Dry()), ValueError, "rod", r"Scene: rod must be a jaxrod\.Rod or a non-empty tuple of rods; got an empty tuple"),
    ("Scene rods item", lambda: jaxrod.Scene((ROD, "x"), M, jaxrod.Dry()), TypeError, "rod[1]", r"Scene: rod\[1\] must be a jaxrod\.Rod; got str 'x'"),
    ("Scene moduli count", lambda: jaxrod.Scene((ROD, ROD), (M, M, M), jaxrod.Dry()), ValueError, "moduli", r"Scene: moduli must be one jaxrod\.Moduli or a tuple of one per rod \(2\); got a tuple of 3"),
    ("Scene moduli item", lambda: jaxrod.Scene((ROD, ROD), (M, 1.0), jaxrod.Dry()), TypeError, "moduli[1]", r"Scene: moduli\[1\] must be a jaxrod\.Moduli; got float 1\.0"),
    ("Scene rods dtypes", lambda: jaxrod.Scene((ROD, jaxrod.ring(16, 1.0, 1, dtype=jnp.float32)), M, jaxrod.Dry()), TypeError, "rod", r"Scene: every rod must have one dtype; rod\[0\] is float64, rod\[1\] is float32"),
    ("Scene second rod outside box", lambda: jaxrod.Scene((centered(ROD, 4.0), ROD), M, jaxrod.Stokes(GRID, 1.0)), ValueError, "rod", r"Scene: the rod must lie inside the box \[0, 4\)³; its points span \[-0\.98"),
    ("Scene terms type", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms="contact"), TypeError, "terms", r"Scene: terms must be a tuple of energy terms .*; got str 'contact'"),
    ("Scene terms item", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(1.0,)), TypeError, "terms[0]", r"Scene: terms\[0\] must be a jaxrod\.AbstractTerm \(an energy term\); got float 1\.0"),
    ("Scene tether rod index", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(jaxrod.Tether((0,), [[0.0, 0, 0]], rod=1),)), ValueError, "terms", r"Scene: terms must name rods in \[0, 0\] \(the scene has 1 rods\); got 1\."),
    ("Scene tether point index", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(jaxrod.Tether((16,), [[0.0, 0, 0]]),)), ValueError, "points", r"Scene: Tether points must be in \[0, 15\] \(rod 0 has 16 centerline points\); got 16"),
    ("Scene motor triad index", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(jaxrod.Motor(20, 1.0, 1.0, initial=np.eye(3)),)), ValueError, "triad", r"Scene: Motor triad must be in \[0, 15\] \(rod 0 has 16 triads\); got 20"),
    ("Tether nothing", lambda: jaxrod.Tether(), ValueError, "points", r"Tether: give points \(with targets\) or triads \(with target_triads\); got neither"),
    ("Tether targets shape", lambda: jaxrod.Tether((0, 1), [[0.0, 0, 0]]), ValueError, "targets", r"Tether: targets must have shape \(2, 3\); got \(1, 3\)"),
    ("Tether targets missing", lambda: jaxrod.Tether((0,)), ValueError, "targets", r"Tether: targets \(P, 3\) are needed for points \(or give rod_at"),
    ("Tether index negative", lambda: jaxrod.Tether((-1,), [[0.0, 0, 0]]), ValueError, "points", r"Tether: points must be non-negative indices; got \(-1,\)"),
    ("Tether index float", lambda: jaxrod.Tether((0.5,), [[0.0, 0, 0]]), TypeError, "points", r"Tether: points must be integer indices; got \(0\.5,\)"),
    ("Tether stiffness", lambda: jaxrod.Tether((0,), [[0.0, 0, 0]], -1.0), ValueError, "stiffness", r"Tether: every component of stiffness must be positive and finite, in \(0, inf\); got -1\.0"),
    ("Tether targets nan", lambda: jaxrod.Tether((0,), [[nan, 0, 0]]), ValueError, "targets", r"Tether: every component of targets must be finite; got \[\[nan"),
    ("Tether target triads", lambda: jaxrod.Tether(triads=(0,), target_triads=2 * np.eye(3)), ValueError, "target_triads", r"Tether: target_triads must be orthonormal right-handed triads; max \|TTᵀ − I\| = 3"),
    ("Tether rot stiffness", lambda: jaxrod.Tether(triads=(0,), target_triads=np.eye(3), rotational_stiffness=0.0), ValueError, "rotational_stiffness", r"Tether: every component of rotational_stiffness must be positive and finite, in \(0, inf\); got 0\.0"),
    ("Motor initial missing", lambda: jaxrod.Motor(0, 1.0, 1.0), ValueError, "initial", r"Motor: initial \(3, 3\), the target triad at t = 0, is needed \(or give rod_at\)"),
    ("Motor axis zero", lambda: jaxrod.Motor(0, 1.0, 1.0, initial=np.eye(3), axis=[0.0, 0, 0]), ValueError, "axis", r"Motor: axis must be a non-zero vector; got \[0, 0, 0\]"),
    ("Motor axis shape", lambda: jaxrod.Motor(0, 1.0, 1.0, initial=np.eye(3), axis=[1.0, 0]), ValueError, "axis", r"Motor: axis must have shape \(3,\); got \(2,\)"),
    ("Motor rate nan", lambda: jaxrod.Motor(0, nan, 1.0, initial=np.eye(3)), ValueError, "rate", r"Motor: every component of rate must be finite; got nan"),
    ("Motor stiffness", lambda: jaxrod.Motor(0, 1.0, 0.0, initial=np.eye(3)), ValueError, "stiffness", r"Motor: every component of stiffness must be positive and finite, in \(0, inf\); got 0\.0"),
    ("Motor triad str", lambda: jaxrod.Motor("a", 1.0, 1.0, initial=np.eye(3)), TypeError, "triad", r"Motor: triad must be an integer ≥ 0; got 'a'"),
    ("Motor initial", lambda: jaxrod.Motor(0, 1.0, 1.0, initial=np.ones((3, 3))), ValueError, "initial", r"Motor: initial must be orthonormal right-handed triads; max \|TTᵀ − I\| = 3"),
    ("BodyForce shape", lambda: jaxrod.BodyForce([0.0, 1.0]), ValueError, "force", r"BodyForce: force must have shape \(3,\); got \(2,\)"),
    ("BodyForce nan", lambda: jaxrod.BodyForce([0.0, nan, 1.0]), ValueError, "force", r"BodyForce: every component of force must be finite; got \[0\.0, nan, 1\.0\]"),
    ("BodyForce str", lambda: jaxrod.BodyForce("down"), TypeError, "force", r"BodyForce: force must be an array of real numbers; got 'down'"),
    ("BodyForce rod index", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(jaxrod.BodyForce([0.0, 0, 1], rods=(2,)),)), ValueError, "terms", r"Scene: terms must name rods in \[0, 0\] \(the scene has 1 rods\); got 2\."),
    ("step state layout rods", lambda: jaxrod.step(jaxrod.Scene((ROD, ROD), M, jaxrod.Dry()), jaxrod.State(ROD), 0.1), ValueError, "state", r"step: state\.rod must have the layout of scene\.rod \(2 rods\); got one Rod"),
    # parameters
    ("set a negative", lambda: jaxrod.set_parameter(DRY, "a", -1.0), ValueError, "a", r"set_parameter: parameter 'a' must be a positive, finite vector .*; got -1\.0"),
    ("set a 2 comps", lambda: jaxrod.set_parameter(DRY, "a", [1.0, 2.0]), ValueError, "a", r"set_parameter: parameter 'a' takes a positive, finite vector .*; the value has shape \(2,\)"),
    ("set a1 nan", lambda: jaxrod.set_parameter(DRY, "a1", nan), ValueError, "a1", r"set_parameter: parameter 'a1' must be a positive, finite scalar; got nan"),
    ("set a1 vector", lambda: jaxrod.set_parameter(DRY, "a1", [1.0, 2.0, 3.0]), ValueError, "a1", r"set_parameter: parameter 'a1' takes a positive, finite scalar; the value has shape \(3,\)"),
    ("set kappa3 str", lambda: jaxrod.set_parameter(DRY, "kappa3", "x"), TypeError, "kappa3", r"set_parameter: kappa3 must be an array of real numbers; got 'x'"),
    ("set kappa inf", lambda: jaxrod.set_parameter(DRY, "kappa", inf), ValueError, "kappa", r"set_parameter: parameter 'kappa' must be a finite vector .*; got inf"),
    ("set mu negative", lambda: jaxrod.set_parameter(STOKES, "mu", -1.0), ValueError, "mu", r"set_parameter: parameter 'mu' must be a positive, finite scalar; got -1\.0"),
    ("set mu on Dry", lambda: jaxrod.set_parameter(DRY, "mu", 1.0), ValueError, "mu", r"set_parameter: parameter 'mu' belongs to Stokes or NavierStokes scenes; this scene's fluid is Dry"),
    ("set unknown", lambda: jaxrod.set_parameter(DRY, "a4", 1.0), ValueError, "parameter 'a4'", r"set_parameter: unknown parameter 'a4'; accepted names: a, b, kappa, "),
    ("set rod wrong", lambda: jaxrod.set_parameter(DRY, "rod", jaxrod.ring(12, 1.0, 1)), ValueError, "rod", r"set_parameter: the new rod must have the scene's layout \(closed, X \(16, 3\), D \(16, 3, 3\)\); got closed, X \(12, 3\)"),
    ("get name int", lambda: jaxrod.get_parameter(DRY, 3), TypeError, "name", r"get_parameter: a parameter name must be a string; got 3"),
    ("set rod index out of range", lambda: jaxrod.set_parameter(TWO, "moduli[2].a12", 1.0), ValueError, "moduli[2].a12", r"set_parameter: parameter 'moduli\[2\]\.a12' names rod 2, but the scene has 2 rods \(indices 0\.\.1\)"),
    ("set term index out of range", lambda: jaxrod.set_parameter(TWO, "terms[4].rate", 1.0), ValueError, "terms[4].rate", r"set_parameter: parameter 'terms\[4\]\.rate' names term 4, but the scene has 2 terms"),
    ("set term no terms", lambda: jaxrod.set_parameter(DRY, "terms[0].rate", 1.0), ValueError, "terms[0].rate", r"set_parameter: parameter 'terms\[0\]\.rate' names term 0, but the scene has no terms"),
    ("set term field", lambda: jaxrod.set_parameter(TWO, "terms[0].axis", 1.0), ValueError, "terms[0].axis", r"set_parameter: parameter 'terms\[0\]\.axis': terms\[0\] is a Motor, whose array parameters are rate, stiffness; got 'axis'"),
    ("set term stiffness negative", lambda: jaxrod.set_parameter(TWO, "terms[1].stiffness", -1.0), ValueError, "terms[1].stiffness", r"set_parameter: parameter 'terms\[1\]\.stiffness' must be a positive, finite scalar; got -1\.0"),
    ("set term rate shape", lambda: jaxrod.set_parameter(TWO, "terms[0].rate", [1.0, 2.0]), ValueError, "terms[0].rate", r"set_parameter: parameter 'terms\[0\]\.rate' takes a finite scalar; the value has shape \(2,\)"),
    ("set unknown indexed", lambda: jaxrod.set_parameter(TWO, "moduli[0].q", 1.0), ValueError, "moduli[0].q", r"set_parameter: unknown parameter 'moduli\[0\]\.q'; accepted names: .*moduli\[i\].*terms\[0\]\.rate"),
    ("set rods not a tuple", lambda: jaxrod.set_parameter(TWO, "rod", ROD), TypeError, "rod", r"set_parameter: the value of 'rod' in a scene of 2 rods must be a tuple of 2 jaxrod\.Rod; got a Rod"),
    ("fit one rod observed as two", lambda: jaxrod.fit(DRY, {"t": [0.01], "X": (np.zeros((1, 16, 3)),) * 2}, ("a1",), dt=0.01), ValueError, "observed", r"fit: the scene has one rod, so observed 'X' must be one \(T, Mo, 3\) array \(or a tuple of one\); got a tuple of 2"),
    ("fit observed rods count", lambda: jaxrod.fit(TWO, {"t": [0.01], "X": (np.zeros((1, 9, 3)),) * 3}, ["moduli[1].a12"], dt=0.01), ValueError, "observed", r"fit: the scene has 2 rods, so observed 'X' must be a tuple of 2 .*got a tuple of 3 arrays"),
    ("fit observed one array", lambda: jaxrod.fit(TWO, {"t": [0.01], "X": np.zeros((1, 9, 3))}, ["moduli[1].a12"], dt=0.01), ValueError, "observed", r"fit: the scene has 2 rods, so observed 'X' must be a tuple of 2 .*got one array of shape \(1, 9, 3\)"),
    ("fit observed rod X shape", lambda: jaxrod.fit(TWO, {"t": [0.01], "X": (np.zeros((1, 9, 3)), np.zeros((1, 9)))}, ["moduli[1].a12"], dt=0.01), ValueError, "observed", r"fit: observed needs .* X\[1\] of shape \(T, Mo, 3\); got t \(1,\), X\[1\] \(1, 9\)"),
    ("fit several triads none", lambda: jaxrod.fit(TWO, {"t": [0.01], "X": (np.ones((1, 9, 3)) * np.arange(9.0)[:, None],) * 2}, ["moduli[1].a12"], dt=0.01, triads=True), ValueError, "triads", r"fit: triads=True needs observed triads 'D' of at least one rod .*; got none"),
    ("ensemble term batch shape", lambda: jaxrod.ensemble(TWO, {"terms[0].rate": jnp.ones((2, 3))}, 0.01, 0.001), ValueError, "terms[0].rate", r"ensemble: parameter 'terms\[0\]\.rate' takes a finite scalar; each member's value has shape \(3,\)"),
    ("ensemble rod index", lambda: jaxrod.ensemble(TWO, {"rod[1]": ROD}, 0.01, 0.001), ValueError, "batch", r"ensemble: batch\['rod\[1\]'\] needs a leading batch axis; got a scalar"),
    ("ensemble rod index layout", lambda: jaxrod.ensemble(TWO, {"rod[1]": jaxrod.stack([DRY, DRY]).rod}, 0.01, 0.001), ValueError, "batch", r"ensemble: batch\['rod\[1\]'\] must be the scene's rod layout .*open, X \(B, \*\(9, 3\)\)"),
    # integrators
    ("solve scene", lambda: jaxrod.solve(ROD, 1.0, 0.1), TypeError, "scene", r"solve: scene must be a jaxrod\.Scene; got a Rod"),
    ("solve dt str", lambda: jaxrod.solve(DRY, 1.0, "x"), TypeError, "dt", r"solve: dt must be a real number; got str 'x'"),
    ("solve dt array", lambda: jaxrod.solve(DRY, 1.0, np.array([0.1, 0.2])), TypeError, "dt", r"solve: dt must be a real number; got ndarray \[0\.1, 0\.2\]"),
    ("solve dt 0", lambda: jaxrod.solve(DRY, 1.0, 0.0), ValueError, "dt", r"solve: dt must be positive and finite; got 0\.0"),
    ("solve t1 neg", lambda: jaxrod.solve(DRY, -1.0, 0.1), ValueError, "t1", r"solve: t1 must be non-negative and finite; got -1\.0"),
    ("solve t1/dt", lambda: jaxrod.solve(DRY, 1.0, 0.3), ValueError, "dt", r"solve: t1/dt must be an integer number of steps; got t1 = 1\.0, dt = 0\.3"),
    ("solve save_every", lambda: jaxrod.solve(DRY, 1.0, 0.1, save_every=1.5), ValueError, "save_every", r"solve: save_every \(steps between saved frames\) must be an integer ≥ 1; got 1\.5"),
    ("solve checkpoint", lambda: jaxrod.solve(DRY, 1.0, 0.1, checkpoint_every=0), ValueError, "checkpoint_every", r"solve: checkpoint_every must be a positive integer \(steps\); got 0"),
    ("solve throw", lambda: jaxrod.solve(DRY, 0.1, 0.1, throw="yes"), TypeError, "throw", r"solve: throw must be True or False; got 'yes'"),
    ("simulate method", lambda: jaxrod.simulate(DRY, 1.0, 0.1, method="euler", progress=False), ValueError, "method", r"simulate: method \(or stepper, given as a string\) must be one of 'midpoint', 'rkc', 'adaptive'; got 'euler'"),
    ("simulate tol", lambda: jaxrod.simulate(DRY, 0.01, 0.001, method="adaptive", tol=-1, progress=False), ValueError, "tol", r"simulate: tol must be positive and finite; got -1"),
    ("simulate chunk", lambda: jaxrod.simulate(DRY, 0.01, 0.001, frames_per_chunk=0, progress=False), ValueError, "frames_per_chunk", r"simulate: frames_per_chunk must be an integer ≥ 1; got 0"),
    ("simulate attrs", lambda: jaxrod.simulate(DRY, 0.01, 0.001, attrs={"x": object()}, progress=False), TypeError, "attrs", r"simulate: attrs\['x'\] must be a number, string, boolean or numeric array .*; got object"),
    ("simulate check_dt", lambda: jaxrod.simulate(DRY, 0.01, 0.001, check_dt="maybe", progress=False), ValueError, "check_dt", r"simulate: check_dt must be one of 'warn', 'raise', 'off'; got 'maybe'"),
    ("simulate out dir", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out="/nonexistent/x.h5", progress=False), FileNotFoundError, "out", r"simulate: the folder of out = /nonexistent/x\.h5 does not exist: /nonexistent"),
    ("simulate out type", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out=3, progress=False), TypeError, "out", r"simulate: out: a file path must be a str or os\.PathLike; got 3"),
    ("simulate resume missing", lambda: jaxrod.simulate(DRY, 0.01, 0.001, resume="/nonexistent.h5", progress=False), FileNotFoundError, "resume", r"simulate: resume: no such file at path /nonexistent\.h5"),
    ("simulate NS rkc", lambda: jaxrod.simulate(jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0)), 0.1, 0.01, method="rkc", progress=False), ValueError, "stepper", r"simulate: the RKC stepper integrates the rates of a quasi-static scene \(Stokes, Dry\); a NavierStokes scene .*Midpoint"),
    ("cache path int", lambda: jaxrod.enable_compilation_cache(3), TypeError, "path", r"enable_compilation_cache: path must be a folder path \(str or os\.PathLike\); got int"),
    ("cache path empty", lambda: jaxrod.enable_compilation_cache(""), ValueError, "path", r"enable_compilation_cache: path must be a folder path; got an empty string"),
    ("cache path file", lambda: jaxrod.enable_compilation_cache(__file__), NotADirectoryError, "path", r"enable_compilation_cache: path must be a folder; got .*test_bad_inputs\.py, which is a file"),
    ("cache path under file", lambda: jaxrod.enable_compilation_cache(__file__ + "/x"), NotADirectoryError, "path", r"enable_compilation_cache: path: cannot make the folder .*test_bad_inputs\.py/x: a parent is a file"),
    ("cache time str", lambda: jaxrod.enable_compilation_cache(min_compile_time_secs="1"), TypeError, "min_compile_time_secs", r"enable_compilation_cache: min_compile_time_secs must be a real number of seconds ≥ 0; got str '1'"),
    ("cache time negative", lambda: jaxrod.enable_compilation_cache(min_compile_time_secs=-0.5), ValueError, "min_compile_time_secs", r"enable_compilation_cache: min_compile_time_secs must be a finite number of seconds ≥ 0; got -0\.5"),
    ("cache time nan", lambda: jaxrod.enable_compilation_cache(min_compile_time_secs=nan), ValueError, "min_compile_time_secs", r"enable_compilation_cache: min_compile_time_secs must be a finite number of seconds ≥ 0; got nan"),
    ("stepper type", lambda: jaxrod.solve(DRY, 0.01, 0.001, stepper=object()), TypeError, "stepper", r"solve: stepper must be a jaxrod\.AbstractStepper .*; got object"),
    ("stepper string", lambda: jaxrod.solve(DRY, 0.01, 0.001, stepper="euler"), ValueError, "stepper", r"solve: method \(or stepper, given as a string\) must be one of .*; got 'euler'"),
    ("stepper and method", lambda: jaxrod.simulate(DRY, 0.01, 0.001, method="adaptive", stepper=jaxrod.RKC(), progress=False), ValueError, "stepper", r"simulate: pass stepper= or method=, not both; got stepper = RKC\(.*\), method = 'adaptive'"),
    ("ensemble NS rkc", lambda: jaxrod.ensemble(jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0)), {"mu": jnp.ones(2)}, 0.02, 0.01, stepper=jaxrod.Adaptive()), ValueError, "stepper", r"ensemble: the Adaptive stepper integrates the rates of a quasi-static scene"),
    ("fit NS rkc", lambda: jaxrod.fit(jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0)), OBS, ("a1",), steps=1, dt=0.01, stepper=jaxrod.RKC()), ValueError, "stepper", r"fit: the RKC stepper integrates the rates of a quasi-static scene"),
    ("fit rkc stages", lambda: jaxrod.fit(DRY, OBS, ("a1",), steps=1, dt=0.01, stepper=jaxrod.RKC(max_stages=3)), ValueError, "max_stages", r"RKC: a step dt = 0\.01 needs \d+ stages .*, more than max_stages = 3; reduce dt or raise max_stages"),
    ("simulate rkc stages", lambda: jaxrod.simulate(DRY, 0.2, 0.1, stepper=jaxrod.RKC(max_stages=3), progress=False), jaxrod.StabilityError, "max_stages", r"simulate: RKC: a step needed \d+ stages, more than max_stages = 3 \(the spectral radius reached .*\); the run stopped there"),
    ("RKC safety", lambda: jaxrod.RKC(safety=0.0), ValueError, "safety", r"RKC: safety must be positive and finite; got 0\.0"),
    ("RKC damping", lambda: jaxrod.RKC(damping=-0.1), ValueError, "damping", r"RKC: damping must be non-negative and finite; got -0\.1"),
    ("RKC stages", lambda: jaxrod.RKC(stages=1), ValueError, "stages", r"RKC: stages must be an integer in \[2, 400\]; got 1"),
    ("RKC stages type", lambda: jaxrod.RKC(stages="4"), TypeError, "stages", r"RKC: stages must be an integer in \[2, 400\]; got '4'"),
    ("RKC max_stages", lambda: jaxrod.RKC(max_stages=1), ValueError, "max_stages", r"RKC: max_stages must be an integer ≥ 2; got 1"),
    ("Adaptive rtol", lambda: jaxrod.Adaptive(rtol=-1.0), ValueError, "rtol", r"Adaptive: rtol must be positive and finite; got -1\.0"),
    ("Adaptive atol", lambda: jaxrod.Adaptive(atol=float("nan")), ValueError, "atol", r"Adaptive: atol must be positive and finite; got nan"),
    ("Adaptive max_steps", lambda: jaxrod.Adaptive(max_steps=0), ValueError, "max_steps", r"Adaptive: max_steps must be an integer ≥ 1; got 0"),
    ("ensemble negative", lambda: jaxrod.ensemble(DRY, {"a1": jnp.array([1.0, -1.0])}, 0.01, 0.001), ValueError, "batch", r"ensemble: batch\['a1'\] member 1 is -1\.0; parameter 'a1' must be a positive, finite scalar"),
    ("ensemble nan", lambda: jaxrod.ensemble(DRY, {"mu": jnp.array([1.0])}, 0.01, 0.001), ValueError, "mu", r"ensemble: parameter 'mu' belongs to Stokes or NavierStokes scenes; this scene's fluid is Dry"),
    ("ensemble comps", lambda: jaxrod.ensemble(DRY, {"a": jnp.ones((2, 2))}, 0.01, 0.001), ValueError, "a", r"ensemble: parameter 'a' takes a positive, finite vector .*; each member's value has shape \(2,\)"),
    ("ensemble empty", lambda: jaxrod.ensemble(DRY, {"a1": jnp.array([])}, 0.01, 0.001), ValueError, "batch", r"ensemble: the batch has 0 members"),
    ("ensemble scalar", lambda: jaxrod.ensemble(DRY, {"a1": 1.0}, 0.01, 0.001), ValueError, "batch", r"ensemble: batch\['a1'\] needs a leading batch axis; got a scalar"),
    ("ensemble sizes", lambda: jaxrod.ensemble(DRY, {"a1": jnp.ones(2), "a3": jnp.ones(3)}, 0.01, 0.001), ValueError, "batch", r"ensemble: every batch entry needs the same leading size; got \{'a1': 2, 'a3': 3\}"),
    ("ensemble batch type", lambda: jaxrod.ensemble(DRY, 3, 0.01, 0.001), TypeError, "batch", r"ensemble: batch must be a mapping of parameter name -> values .*; got int 3"),
    ("ensemble devices", lambda: jaxrod.ensemble(DRY, {"a1": jnp.ones(2)}, 0.01, 0.001, devices=[]), ValueError, "devices", r"ensemble: devices must be a non-empty list of jax devices; got \[\]"),
    ("ensemble batch_size", lambda: jaxrod.ensemble(DRY, {"a1": jnp.ones(2)}, 0.01, 0.001, batch_size=0), ValueError, "batch_size", r"ensemble: batch_size must be a positive integer; got 0"),
    ("stack mixed", lambda: jaxrod.stack([DRY, STOKES]), ValueError, "scenes", r"stack: the scenes differ in structure"),
    ("fit params", lambda: jaxrod.fit(DRY, OBS, ["zz"]), ValueError, "parameter 'zz'", r"fit: unknown parameter 'zz'; accepted names: a, b, kappa, "),
    ("fit steps", lambda: jaxrod.fit(DRY, OBS, ["a1"], steps=-1), ValueError, "steps", r"fit: steps must be an integer ≥ 0; got -1"),
    ("fit optimizer", lambda: jaxrod.fit(DRY, OBS, ["a1"], optimizer=3, dt=0.001), TypeError, "optimizer", r"fit: optimizer must be an optax\.GradientTransformation .*; got int 3"),
    ("fit triad_weight", lambda: jaxrod.fit(DRY, OBS, ["a1"], triad_weight=-1.0, dt=0.001), ValueError, "triad_weight", r"fit: triad_weight must be non-negative and finite; got -1\.0"),
    ("fit observed nan", lambda: jaxrod.fit(DRY, {"t": [0, 0.01], "X": np.full((2, 16, 3), nan)}, ["a1"], dt=0.001), ValueError, "observed", r"fit: observed 'X' must be finite; frame 0 holds NaN or Inf"),
    ("fit observed type", lambda: jaxrod.fit(DRY, [1, 2], ["a1"]), TypeError, "observed", r"fit: observed must be a jaxrod\.Trajectory or a mapping with 't' and 'X'; got list"),
    ("fit rod", lambda: jaxrod.fit(DRY, OBS, ["rod"], dt=0.001), ValueError, "params", r"fit: params must not hold 'rod': the initial rod is not a fitted parameter"),
    ("fit t decreasing", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.02, 0.01], "X": np.zeros((3, 16, 3))}, ["a1"], dt=0.001), ValueError, "observed", r"fit: the observed times must be strictly increasing; got t\[1\] = 0\.02"),
    ("fit t negative", lambda: jaxrod.fit(DRY, {"t": [-0.01, 0.01], "X": np.zeros((2, 16, 3))}, ["a1"], dt=0.001), ValueError, "observed", r"fit: the observed times must be ≥ 0 .*; got t\[0\] = -0\.01"),
    ("fit t not a step", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.0105], "X": np.zeros((2, 16, 3))}, ["a1"], dt=0.001), ValueError, "observed", r"fit: every observed time must be a whole number of steps dt = 0\.001.*t\[1\] = 0\.0105"),
    ("fit step vs t", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01, 0.03], "X": np.zeros((3, 16, 3)), "step": [0, 1, 2]}, ["a1"]), ValueError, "observed", r"fit: observed step numbers are inconsistent with t.*frame 1 has step 1"),
    ("fit X ndim", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.zeros((2, 48))}, ["a1"], dt=0.001), ValueError, "observed", r"fit: observed needs .* X of shape \(T, Mo, 3\); got t \(2,\), X \(2, 48\)"),
    ("fit Mo 1", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.ones((2, 1, 3))}, ["a1"], dt=0.001), ValueError, "observed", r"fit: observed X needs at least 2 points per frame \(Mo ≥ 2\); got Mo = 1"),
    ("fit coincident points", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.asarray(ROD.X)[[0, 1, 1, 2, 3]][None].repeat(2, 0)}, ["a1"], dt=0.001), ValueError, "observed", r"fit: observed frame 0 has coincident consecutive points 1 and 2"),
    ("fit match", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, match="closest"), ValueError, "match", r"fit: match must be one of 'points', 'arclength'; got 'closest'"),
    ("fit match points Mo", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.asarray(ROD.X)[::2][None].repeat(2, 0)}, ["a1"], dt=0.001, match="points"), ValueError, "match", r"fit: match='points' needs observed X frames of the rod's shape: .*\(8, 3\); the scene's rod has \(16, 3\)"),
    ("fit triads arclength", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.asarray(ROD.X)[::2][None].repeat(2, 0)}, ["a1"], dt=0.001, triads=True), ValueError, "triads", r"fit: triads=True compares triads point by point.*Mo = 8"),
    ("fit noise", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, noise=0.0), ValueError, "noise", r"fit: noise must be positive and finite; got 0\.0"),
    ("fit noise pair", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, triads=True, noise=0.1), ValueError, "noise", r"fit: with triads=True, noise must be a pair \(σ_X, σ_D\) .*; got 0\.1"),
    ("fit uncertainty", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, uncertainty="yes"), TypeError, "uncertainty", r"fit: uncertainty must be True or False; got 'yes'"),
    ("fit degenerate Dry", lambda: jaxrod.fit(DRY, OBS, ["a", "b", "drag", "rotational_drag"], dt=0.001), ValueError, "params", r"fit: params \('a', 'b', 'drag', 'rotational_drag'\) cannot all be fitted together: in a Dry scene .*fix one of them"),
    ("fit degenerate Stokes", lambda: jaxrod.fit(STOKES, OBS, ["a12", "a3", "b", "mu"], dt=0.001), ValueError, "params", r"fit: params \('a12', 'a3', 'b', 'mu'\) cannot all be fitted together: in a Stokes scene .*'mu'"),
    ("relax rod", lambda: jaxrod.relax(DRY, M), TypeError, "rod", r"relax: rod must be a jaxrod\.Rod; got a Scene"),
    ("relax moduli", lambda: jaxrod.relax(ROD, 1.0), TypeError, "moduli", r"relax: moduli must be a jaxrod\.Moduli; got float 1\.0"),
    ("relax tol", lambda: jaxrod.relax(ROD, M, tol=-1), ValueError, "tol", r"relax: tol must be positive and finite; got -1"),
    ("relax max_steps", lambda: jaxrod.relax(ROD, M, max_steps=0.5), ValueError, "max_steps", r"relax: max_steps must be an integer ≥ 1; got 0\.5"),
    ("stability rod", lambda: jaxrod.stability("x", M), TypeError, "rod", r"stability: rod must be a jaxrod\.Rod; got str 'x'"),
    ("stability spin", lambda: jaxrod.stability(ROD, M, spin="yes"), TypeError, "spin", r"stability: spin must be True or False; got 'yes'"),
    ("stable_dt scene", lambda: jaxrod.stable_dt(ROD), TypeError, "scene", r"stable_dt: scene must be a jaxrod\.Scene; got a Rod"),
    ("michell n", lambda: jaxrod.michell_threshold(2.5, 1.0, 0.3, 0.2, 54.0), ValueError, "n", r"michell_threshold: n \(triads\) must be an integer ≥ 3; got 2\.5"),
    ("michell a", lambda: jaxrod.michell_threshold(16, 1.0, -0.3, 0.2, 54.0), ValueError, "a", r"michell_threshold: a must be positive and finite; got -0\.3"),
    ("michell width", lambda: jaxrod.michell_threshold(16, 1.0, 0.3, 0.2, 54.0, width=2.0), ValueError, "width", r"michell_threshold: width \(relative half-width of the first window\) must be in \(0, 1\); got 2\.0"),
    # the building blocks
    ("stokes_solve shape", lambda: jaxrod.stokes_solve(GRID, jnp.zeros((3, 4, 4, 4)), 1.0), ValueError, "f", r"stokes_solve: f must have shape \(3, 8, 8, 8\) on this grid; got \(3, 4, 4, 4\)"),
    ("stokes_solve grid", lambda: jaxrod.stokes_solve(8, jnp.zeros((3, 8, 8, 8)), 1.0), TypeError, "grid", r"stokes_solve: grid must be a jaxrod\.Grid; got int 8"),
    ("stokes_solve mu", lambda: jaxrod.stokes_solve(GRID, jnp.zeros((3, 8, 8, 8)), -1.0), ValueError, "mu", r"stokes_solve: every component of mu must be positive and finite, in \(0, inf\); got -1\.0"),
    ("ns_step u shape", lambda: jaxrod.navier_stokes_step(GRID, jnp.zeros((3, 4, 4, 4)), 1.0, 1.0, 0.1), ValueError, "u", r"navier_stokes_step: u must have shape \(3, 8, 8, 8\) on this grid; got \(3, 4, 4, 4\)"),
    ("ns_step dt", lambda: jaxrod.navier_stokes_step(GRID, jnp.zeros((3, 8, 8, 8)), 1.0, 1.0, 0.0), ValueError, "dt", r"navier_stokes_step: every component of dt must be positive and finite, in \(0, inf\); got 0\.0"),
    ("ns_solve steps", lambda: jaxrod.navier_stokes_solve(GRID, jnp.zeros((3, 8, 8, 8)), 1.0, 1.0, 0.1, -1), ValueError, "steps", r"navier_stokes_solve: steps must be an integer ≥ 1; got -1"),
    ("spread points", lambda: jaxrod.spread(GRID, jaxrod.Delta(GRID.h), jnp.zeros((5, 2)), jnp.zeros((5, 3))), ValueError, "points", r"spread: points must have shape \(P, 3\); got \(5, 2\)"),
    ("spread values", lambda: jaxrod.spread(GRID, jaxrod.Delta(GRID.h), jnp.ones((5, 3)), jnp.zeros((4, 3))), ValueError, "values", r"spread: values must have shape \(5, 3\); got \(4, 3\)"),
    ("interpolate u", lambda: jaxrod.interpolate(GRID, jaxrod.Delta(GRID.h), jnp.zeros((3, 4, 4, 4)), jnp.ones((5, 3))), ValueError, "u", r"interpolate: u must have shape \(3, 8, 8, 8\) on this grid; got \(3, 4, 4, 4\)"),
    ("support delta", lambda: jaxrod.support(GRID, 0.5, jnp.ones((5, 3))), TypeError, "delta", r"support: delta must be a jaxrod\.Delta; got float 0\.5"),
    ("curl shape", lambda: jaxrod.curl(GRID, jnp.zeros((2, 8, 8, 8))), ValueError, "u", r"curl: u must have shape \(3, 8, 8, 8\) on this grid; got \(2, 8, 8, 8\)"),
    ("energy moduli", lambda: jaxrod.energy(ROD, 1.0), TypeError, "moduli", r"energy: moduli must be a jaxrod\.Moduli; got float 1\.0"),
    ("rod_loads rod", lambda: jaxrod.rod_loads("x", M), TypeError, "rod", r"rod_loads: rod must be a jaxrod\.Rod; got str 'x'"),
    ("rotate_triads", lambda: jaxrod.rotate_triads(ROD.D, jnp.zeros((3, 3))), ValueError, "theta", r"rotate_triads: needs D of shape \(M, 3, 3\) and theta of shape \(M, 3\); got \(16, 3, 3\) and \(3, 3\)"),
    ("writhe shape", lambda: jaxrod.topology.writhe(jnp.zeros(2)), ValueError, "X", r"writhe: X must have shape \(P, 3\); got \(2,\)"),
    ("fourier_mode", lambda: jaxrod.fourier_mode(ROD, jnp.zeros((3, 3))), ValueError, "dX", r"fourier_mode: dX must have shape \(16, 3\); got \(3, 3\)"),
    ("step scene", lambda: jaxrod.step(ROD, None, 0.1), TypeError, "scene", r"step: scene must be a jaxrod\.Scene; got a Rod"),
    ("step state", lambda: jaxrod.step(DRY, jaxrod.State(jaxrod.ring(12, 1.0, 1)), 0.1), ValueError, "state", r"step: state\.rod must have the layout of scene\.rod \(X \(16, 3\), D \(16, 3, 3\)\); got X \(12, 3\)"),
    ("michell_scan kappa3", lambda: jaxrod.michell_scan(ROD, M, "x", spin=True), TypeError, "kappa3", r"michell_scan: kappa3 must be an array of real numbers; got 'x'"),
    ("frame index", lambda: TR.rod(10), IndexError, "i", r"Trajectory\.rod: frame index i must be in \[-3, 2\]; got 10"),
    # files and diagnostics
    ("load missing", lambda: jaxrod.load("/nonexistent.h5"), FileNotFoundError, "path", r"load: no such file at path /nonexistent\.h5"),
    ("load text file", lambda: jaxrod.load(__file__), FileFormatError, "path", r"load: the file at path .*test_bad_inputs\.py is not a readable HDF5 file"),
    ("growth_rate short", lambda: jaxrod.diagnostics.growth_rate([0, 1], [1, 2]), ValueError, "amplitude", r"growth_rate: t and amplitude have fewer than 3 frames in the fitting window \(frames 0 to 2\)"),
    ("growth_rate negative", lambda: jaxrod.diagnostics.growth_rate(np.arange(10.0), -np.ones(10)), ValueError, "amplitude", r"growth_rate: amplitude must be positive and finite in the fitting window .*; got -1\.0 at index 2"),
    ("growth_rate lengths", lambda: jaxrod.diagnostics.growth_rate(np.arange(10.0), np.ones(9)), ValueError, "amplitude", r"growth_rate: t and amplitude must be 1-D of one length; got \(10,\) and \(9,\)"),
    ("growth_rate skip", lambda: jaxrod.diagnostics.growth_rate(np.arange(10.0), np.ones(10), skip=1.0), ValueError, "skip", r"growth_rate: skip \(the fraction of frames left out first\) must be in \[0, 1\); got 1\.0"),
    ("mode_series mode 0", lambda: jaxrod.diagnostics.mode_series(np.zeros((2, 16, 3)), (0,)), ValueError, "modes", r"mode_series: modes \(Fourier modes; .*\) must be an integer ≥ 2; got 0"),
    ("mode_series too high", lambda: jaxrod.diagnostics.mode_series(np.zeros((2, 16, 3)), (9,)), ValueError, "modes", r"mode_series: modes must be < M/2 = 8 for M = 16 points; got 9"),
    ("writhe open", lambda: jaxrod.diagnostics.writhe_series(TR), ValueError, "tr", r"writhe_series: tr must be a closed rod's trajectory"),
    ("twist type", lambda: jaxrod.diagnostics.twist_series(ROD), TypeError, "tr", r"twist_series: tr must be a jaxrod\.Trajectory; got a Rod"),
    ("writhe several", lambda: jaxrod.diagnostics.writhe_series(TR2), ValueError, "tr", r"writhe_series: tr is the trajectory of 2 rods; pass one rod's trajectory, tr\.part\(j\)"),
    ("mode_series several", lambda: jaxrod.diagnostics.mode_series(TR2), ValueError, "tr", r"mode_series: tr is the trajectory of 2 rods; pass one rod's trajectory, tr\.part\(j\)"),
    ("mutual linking one rod", lambda: jaxrod.diagnostics.mutual_linking_series(TR, 0, 1), ValueError, "tr", r"mutual_linking_series: needs the trajectory of several rods .*; tr holds one rod"),
    ("mutual linking i = j", lambda: jaxrod.diagnostics.mutual_linking_series(TR2, 0, 0), ValueError, "i", r"mutual_linking_series: i and j must be two different rods; got i = j = 0"),
    ("mutual linking open", lambda: jaxrod.diagnostics.mutual_linking_series(TR2, 0, 1), ValueError, "j", r"mutual_linking_series: rod 1 \(of i = 0, j = 1\) is open; the linking number is defined for closed rods"),
    ("mutual linking range", lambda: jaxrod.diagnostics.mutual_linking_series(TR2, 0, 2), IndexError, "j", r"mutual_linking_series: j must be a rod index in \[-2, 1\]; got 2"),
    ("mutual linking type", lambda: jaxrod.diagnostics.mutual_linking_series(TR2, "0", 1), TypeError, "i", r"mutual_linking_series: i must be a rod index \(an integer\); got '0'"),
    ("save_ensemble several", lambda: jaxrod.io.save_ensemble("/tmp/unused.h5", TR2, {}), ValueError, "trajectory", r"save_ensemble: trajectory holds 2 rods; an ensemble file holds one rod's frames"),
    ("plot_rod empty", lambda: __import__("jaxrod.output.plot").output.plot.plot_rod(()), ValueError, "rod", r"plot_rod: rod must be a jaxrod\.Rod or a non-empty tuple of rods; got an empty tuple"),
]  # fmt: skip

# Issue 28's rows, by kind: constructors and terms; files; fits and observations; runs and steps.

# constructors, terms and conveniences
API_CONSTRUCTORS = [
]  # fmt: skip


# files: io, load, save_ensemble, attributes, plots
API_FILES = [
]  # fmt: skip


# fit, observations, parameters, ensemble
API_FITS = [
]  # fmt: skip


# simulate, solve, step, stable_dt: the run's arguments
_STATE = jaxrod.State(ROD)
API_RUNS = [
    ("simulate save_fluid Dry", lambda: jaxrod.simulate(DRY, 0.01, 0.001, save_fluid=True, progress=False), ValueError, "save_fluid", r"simulate: save_fluid=True saves the fluid velocity, but a Dry scene has none \(only NavierStokes does\); got save_fluid=True"),
    ("simulate save_fluid Stokes", lambda: jaxrod.simulate(STOKES, 0.01, 0.001, save_fluid=True, progress=False), ValueError, "save_fluid", r"simulate: save_fluid=True saves the fluid velocity, but a Stokes scene has none"),
    ("step dt negative", lambda: jaxrod.step(DRY, _STATE, -0.1), ValueError, "dt", r"step: dt must be positive and finite; got -0\.1"),
    ("step dt zero", lambda: jaxrod.step(DRY, _STATE, 0.0), ValueError, "dt", r"step: dt must be positive and finite; got 0\.0"),
    ("step dt nan", lambda: jaxrod.step(DRY, _STATE, nan), ValueError, "dt", r"step: dt must be positive and finite; got nan"),
    ("step dt inf", lambda: jaxrod.step(DRY, _STATE, inf), ValueError, "dt", r"step: dt must be positive and finite; got inf"),
    ("step dt array", lambda: jaxrod.step(DRY, _STATE, np.array([0.1, 0.2])), TypeError, "dt", r"step: dt must be a real number; got ndarray \[0\.1, 0\.2\]"),
    ("simulate dt array", lambda: jaxrod.simulate(DRY, 0.01, np.array([0.001, 0.002]), progress=False), TypeError, "dt", r"simulate: dt must be a real number; got ndarray \[0\.001, 0\.002\]"),
    ("simulate t1 str", lambda: jaxrod.simulate(DRY, "1", 0.001, progress=False), TypeError, "t1", r"simulate: t1 must be a real number; got str '1'"),
    ("simulate dt bool", lambda: jaxrod.simulate(DRY, 0.01, True, progress=False), TypeError, "dt", r"simulate: dt must be a real number; got bool True"),
    ("simulate t1 nan", lambda: jaxrod.simulate(DRY, nan, 0.001, progress=False), ValueError, "t1", r"simulate: t1 must be non-negative and finite; got nan"),
    ("solve t1 bool", lambda: jaxrod.solve(DRY, True, 0.1), TypeError, "t1", r"solve: t1 must be a real number; got bool True"),
    ("solve t1 array", lambda: jaxrod.solve(DRY, jnp.array([1.0, 2.0]), 0.1), TypeError, "t1", r"solve: t1 must be a real number; got ArrayImpl \[1\.0, 2\.0\]"),
    ("simulate frames_per_chunk str", lambda: jaxrod.simulate(DRY, 0.01, 0.001, frames_per_chunk="4", progress=False), TypeError, "frames_per_chunk", r"simulate: frames_per_chunk must be an integer ≥ 1; got '4'"),
    ("simulate frames_per_chunk bool", lambda: jaxrod.simulate(DRY, 0.01, 0.001, frames_per_chunk=True, progress=False), TypeError, "frames_per_chunk", r"simulate: frames_per_chunk must be an integer ≥ 1; got True"),
    ("simulate frames_per_chunk 2.5", lambda: jaxrod.simulate(DRY, 0.01, 0.001, frames_per_chunk=2.5, progress=False), ValueError, "frames_per_chunk", r"simulate: frames_per_chunk must be an integer ≥ 1; got 2\.5"),
    ("simulate save_every bool", lambda: jaxrod.simulate(DRY, 0.01, 0.001, save_every=True, progress=False), TypeError, "save_every", r"simulate: save_every \(steps between saved frames\) must be an integer ≥ 1; got True"),
    ("simulate check_dt bool", lambda: jaxrod.simulate(DRY, 0.01, 0.001, check_dt=True, progress=False), ValueError, "check_dt", r"simulate: check_dt must be one of 'warn', 'raise', 'off'; got True"),
    ("simulate stepper int", lambda: jaxrod.simulate(DRY, 0.01, 0.001, stepper=3, progress=False), TypeError, "stepper", r"simulate: stepper must be a jaxrod\.AbstractStepper .*; got int 3"),
    ("simulate stepper class", lambda: jaxrod.simulate(DRY, 0.01, 0.001, stepper=jaxrod.Midpoint, progress=False), TypeError, "stepper", r"simulate: stepper must be a jaxrod\.AbstractStepper .*, an instance; got the class Midpoint \(call it: jaxrod\.Midpoint\(\)\)"),
    ("solve stepper scene", lambda: jaxrod.solve(DRY, 0.01, 0.001, stepper=DRY), TypeError, "stepper", r"solve: stepper must be a jaxrod\.AbstractStepper .*; got a Scene"),
    ("simulate tol str", lambda: jaxrod.simulate(DRY, 0.01, 0.001, method="adaptive", tol="small", progress=False), TypeError, "tol", r"simulate: tol must be a real number; got str 'small'"),
    ("simulate tol nan", lambda: jaxrod.simulate(DRY, 0.01, 0.001, method="adaptive", tol=nan, progress=False), ValueError, "tol", r"simulate: tol must be positive and finite; got nan"),
    ("simulate overwrite str", lambda: jaxrod.simulate(DRY, 0.01, 0.001, overwrite="yes", progress=False), TypeError, "overwrite", r"simulate: overwrite must be True or False; got 'yes'"),
    ("solve checkpoint_every bool", lambda: jaxrod.solve(DRY, 0.01, 0.001, checkpoint_every=True), TypeError, "checkpoint_every", r"solve: checkpoint_every must be a positive integer \(steps\); got True"),
    ("solve frames memory", lambda: jaxrod.solve(DRY, 1e12, 0.001), ValueError, "save_every", r"solve: the saved frames \(t1/dt = 1e\+15 steps, save_every = 1: 1e\+15 frames\) would need 1\.57e\+03 PB, more than "),
    ("simulate frames memory", lambda: jaxrod.simulate(DRY, 1e12, 0.001, progress=False), ValueError, "save_every", r"simulate: the saved frames \(t1/dt = 1e\+15 steps, save_every = 1: 1e\+15 frames\) would need .* PB"),
]  # fmt: skip

API += API_CONSTRUCTORS + API_FILES + API_FITS + API_RUNS


def _named(param: str, msg: str) -> bool:
    """Whether `param` occurs in `msg` as a whole name (not inside a longer identifier)."""
    return re.search(rf"(?<![\w.]){re.escape(param)}(?!\w)", msg) is not None


def _refuser(pattern: str) -> str:
    """The `name` of a pattern that starts `name: ` (`Trajectory\\.rod: ` gives `Trajectory.rod`)."""
    m = re.match(r"([A-Za-z_][\w\\.]*): ", pattern)
    assert m, f"the pattern must start with the refusing function's name and ': ': {pattern!r}"
    return m.group(1).replace("\\", "")


@pytest.mark.parametrize("call, exc, param, pattern", [r[1:] for r in API], ids=[r[0] for r in API])
def test_api_bad_input(call, exc, param, pattern):
    name = _refuser(pattern)
    source = inspect.getsource(call)
    called = re.search(rf"\b{re.escape(name.rsplit('.', 1)[-1])}\b", source)
    assert called, f"{name!r} is not called by the row: {source.strip()}"
    with pytest.raises(Exception) as info:
        call()
    e = info.value
    assert type(e) is exc, f"{type(e).__module__}.{type(e).__name__} raised, not {exc.__name__}: {e}"
    msg = str(e)
    assert re.match(pattern, msg), msg
    assert _named(param, msg), f"the message does not name {param!r}: {msg}"
    assert "\n" not in msg.strip(), msg  # one line


def _foreign_h5(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["x"] = np.zeros(3)
    return path


# (id, argv (with {tmp} for a temporary folder, {foreign} for an HDF5 file not written by jaxrod), the key,
# option or file the line must name, a pattern the one stderr line matches from its start)
CLI = [
    ("twist 1.5", ["run", "relax", "--set", "twist=1.5", "--out", "{tmp}/a.h5"], "twist", r"jaxrod run: --set twist=1\.5: twist must be an integer \(got 1\.5\)"),
    ("nodes 16.5", ["run", "relax", "--set", "nodes=16.5", "--out", "{tmp}/a.h5"], "nodes", r"jaxrod run: --set nodes=16\.5: nodes must be an integer ≥ 3 \(got 16\.5\)"),
    ("nodes abc", ["run", "relax", "--set", "nodes=abc", "--out", "{tmp}/a.h5"], "nodes", r"jaxrod run: --set nodes=abc: nodes must be an integer ≥ 3 \(got abc\)"),
    ("couples maybe", ["run", "michell", "--set", "couples=maybe", "--out", "{tmp}/a.h5"], "couples", r"jaxrod run: --set couples=maybe: couples must be true, false, yes, no, 1 or 0 \(got maybe\)"),
    ("rho in stokes", ["run", "michell-stokes", "--set", "rho=2", "--out", "{tmp}/a.h5"], "rho", r"jaxrod run: --set rho=2: rho \(fluid density ρ\) applies to inertial models only, not to model 'stokes'"),
    ("drag in NS", ["run", "michell", "--set", "drag=2", "--out", "{tmp}/a.h5"], "drag", r"jaxrod run: --set drag=2: drag \(.*\) applies to dry only, not to model 'navier-stokes'"),
    ("unknown key", ["run", "relax", "--set", "nodez=3", "--out", "{tmp}/a.h5"], "nodez", r"jaxrod run: --set nodez=3: unknown config key 'nodez' \(did you mean 'nodes'\?\); keys: model, "),
    ("mu negative", ["run", "michell", "--set", "mu=-1", "--out", "{tmp}/a.h5"], "mu", r"jaxrod run: --set mu=-1: mu must be a finite number > 0 \(got -1\)"),
    ("contact_stiffness negative", ["run", "plectoneme", "--set", "contact_stiffness=-1", "--out", "{tmp}/a.h5"], "contact_stiffness", r"jaxrod run: --set contact_stiffness=-1: contact_stiffness must be a finite number ≥ 0 \(got -1\)"),
    ("contact_distance alone", ["run", "relax", "--set", "contact_distance=0.5", "--out", "{tmp}/a.h5"], "contact_distance", r"jaxrod run: --set contact_distance=0\.5: contact_distance is used only with contact_stiffness ≠ 0 \(got contact_stiffness = 0\)"),
    ("motor_rate on a ring", ["run", "plectoneme", "--set", "motor_rate=1", "--out", "{tmp}/a.h5"], "motor_rate", r"jaxrod run: --set motor_rate=1: motor_rate \(.*\) applies to shape=straight/helix only, not to shape 'ring'"),
    ("offset unlinked", ["run", "linked-rings", "--set", "offset=4.5", "--out", "{tmp}/a.h5"], "offset", r"jaxrod run: --set offset=4\.5: offset \(.*\) must be < 2 for the rings to link \(got offset = 4\.5\)"),
    ("pitch zero", ["run", "flagellum", "--set", "pitch=0", "--out", "{tmp}/a.h5"], "pitch", r"jaxrod run: --set pitch=0: pitch must be a finite number > 0 \(got 0\)"),
    ("set no equals", ["run", "relax", "--set", "nodes", "--out", "{tmp}/a.h5"], "--set", r"jaxrod run: --set nodes: expected KEY=VALUE"),
    ("unknown preset", ["run", "nosuch", "--out", "{tmp}/a.h5"], "preset", r"jaxrod run: 'nosuch' is neither a preset \(michell, .*\) nor a \.toml file"),
    ("out folder", ["run", "relax", "--out", "{tmp}/no/a.h5"], "--out", r"jaxrod run: --out \S*/no/a\.h5: the directory \S*/no does not exist"),
    ("info missing", ["info", "{tmp}/missing.h5"], "missing.h5", r"jaxrod info: \S*/missing\.h5 does not exist"),
    ("info text", ["info", __file__], "test_bad_inputs.py", r"jaxrod info: the file at path \S*/test_bad_inputs\.py is not a readable HDF5 file"),
    ("plot foreign", ["plot", "{foreign}"], "other.h5", r"jaxrod plot: \S*/other\.h5 is an HDF5 file but not one written by jaxrod\.simulate"),
    ("plot frames", ["plot", "{foreign}", "--frames", "0"], "--frames", r"jaxrod plot: error: argument --frames: must be a positive integer \(got '0'\)"),
    ("resume foreign", ["resume", "{foreign}"], "other.h5", r"jaxrod resume: \S*/other\.h5 has no 'config' attribute: `jaxrod resume` needs a file written by `jaxrod run`"),
    ("cache-dir a file", ["run", "relax", "--out", "{tmp}/a.h5", "--cache-dir", __file__], "--cache-dir", r"jaxrod run: --cache-dir must be a folder; got \S*/test_bad_inputs\.py, which is a file \(--no-cache runs without"),
    ("cache-dir under a file", ["run", "relax", "--out", "{tmp}/a.h5", "--cache-dir", __file__ + "/c"], "--cache-dir", r"jaxrod run: --cache-dir: cannot make the folder \S*/test_bad_inputs\.py/c: a parent is a file"),
    ("cache-dir empty", ["run", "relax", "--out", "{tmp}/a.h5", "--cache-dir", ""], "--cache-dir", r"jaxrod run: --cache-dir must be a folder path; got an empty string"),
    ("cache-dir and no-cache", ["run", "relax", "--out", "{tmp}/a.h5", "--cache-dir", "{tmp}/c", "--no-cache"], "--no-cache", r"jaxrod run: error: argument --no-cache: not allowed with argument --cache-dir"),
    ("resume cache-dir and no-cache", ["resume", "{foreign}", "--cache-dir", "{tmp}/c", "--no-cache"], "--no-cache", r"jaxrod resume: error: argument --no-cache: not allowed with argument --cache-dir"),
]  # fmt: skip

# Issue 28's command-line rows
CLI_28 = [
]  # fmt: skip

CLI += CLI_28


@pytest.fixture(scope="module")
def cli_errors(tmp_path_factory):
    """`{id: (exit status, stderr)}` of every CLI row, each run once in a folder of its own."""
    from jaxrod.frontends.cli import main

    out = {}
    for rid, argv, _, _ in CLI:
        tmp = tmp_path_factory.mktemp("cli")
        argv = [a.format(tmp=tmp, foreign=_foreign_h5(tmp)) for a in argv]
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as e:  # argparse's own usage errors exit 2 as well
                rc = e.code
        out[rid] = (rc, err.getvalue().strip())
    return out


@pytest.mark.parametrize("rid, key, pattern", [(r[0], *r[2:]) for r in CLI], ids=[r[0] for r in CLI])
def test_cli_bad_input(rid, key, pattern, cli_errors):
    rc, err = cli_errors[rid]
    assert rc == 2, (rc, err)
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 or lines[0].startswith("usage:"), err  # one line (argparse adds its usage)
    assert re.match(pattern, lines[-1]), err
    assert key in lines[-1], err


def test_cli_patterns_tell_the_errors_apart(cli_errors):
    last = {rid: err.splitlines()[-1] if err else "" for rid, (_, err) in cli_errors.items()}
    shared = [
        (rid, other)
        for rid, _, _, pattern in CLI
        for other in last
        if other != rid and re.match(pattern, last[other])
    ]
    assert not shared, f"(row, another row's error its pattern matches): {shared}"
