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

import atexit
import contextlib
import inspect
import io
import re
import shutil
import tempfile
from pathlib import Path

import h5py
import jax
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
    ("set mu on Dry", lambda: jaxrod.set_parameter(DRY, "mu", 1.0), ValueError, "mu", r"set_parameter: parameter 'mu' belongs to Stokes or FreeSpace or NavierStokes scenes; this scene's fluid is Dry"),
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
    ("ensemble nan", lambda: jaxrod.ensemble(DRY, {"mu": jnp.array([1.0])}, 0.01, 0.001), ValueError, "mu", r"ensemble: parameter 'mu' belongs to Stokes or FreeSpace or NavierStokes scenes; this scene's fluid is Dry"),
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
    ("fit match", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, match="closest"), ValueError, "match", r"fit: match must be one of 'points', 'arclength', 'nearest'; got 'closest'"),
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
    # aliased modes and twists: refused, not folded onto a lower one
    ("ring mode above n/2", lambda: jaxrod.ring(16, 1.0, 1, perturbation=(9, 0.1)), ValueError, "perturbation", r"ring: perturbation mode must be an integer in \[1, 7\]; got 9\. \(n = 16 triads resolve the modes below n/2"),
    ("ring mode n/2", lambda: jaxrod.ring(16, 1.0, 1, perturbation=(8, 0.1)), ValueError, "perturbation", r"ring: perturbation mode must be an integer in \[1, 7\]; got 8\."),
    ("ring mode in a list", lambda: jaxrod.ring(12, 1.0, 0, perturbation=[(2, 0.1), (11, 0.05)]), ValueError, "perturbation", r"ring: perturbation mode must be an integer in \[1, 5\]; got 11\."),
    ("ring twist n/2", lambda: jaxrod.ring(16, 1.0, 8), ValueError, "twist", r"ring: twist must be less than n/2 = 8 turns in magnitude for n = 16 triads .*; got 8\."),
    ("ring twist negative", lambda: jaxrod.ring(16, 1.0, -9), ValueError, "twist", r"ring: twist must be less than n/2 = 8 turns in magnitude .*; got -9\."),
    ("straight twist n/2", lambda: jaxrod.straight(8, 1.0, twist=4.5), ValueError, "twist", r"straight: twist must be less than n/2 = 4 turns in magnitude for n = 8 triads .*; got 4\.5\."),
    ("helix too coarse", lambda: jaxrod.helix(2, 1.0, 1.0, 20.0), ValueError, "n", r"helix: n must resolve the helix: its triads turn by Δs√\(κ² \+ τ²\) = 9\.88 rad ≥ π .*; got n = 2\."),
    ("helix radius 0", lambda: jaxrod.helix(8, 0.0, 1.0, 2.0), ValueError, "radius", r"helix: radius must be positive and finite; got 0\.0"),
    ("helix length vector", lambda: jaxrod.helix(8, 1.0, 1.0, [1.0, 2.0]), TypeError, "length", r"helix: length must be a real number; got list \[1\.0, 2\.0\]"),
    ("helix pitch nan", lambda: jaxrod.helix(8, 1.0, nan, 2.0), ValueError, "pitch", r"helix: pitch must be finite; got nan"),
    ("helix natural str", lambda: jaxrod.helix(8, 1.0, 1.0, 2.0, natural="yes"), TypeError, "natural", r"helix: natural must be True or False; got 'yes'"),
    ("Grid n 2", lambda: jaxrod.Grid(2, 1.0), ValueError, "n", r"Grid: n must be an integer ≥ 4; got 2\."),
    ("Grid length vector", lambda: jaxrod.Grid(8, [1.0, 2.0]), TypeError, "length", r"Grid: length must be a real number; got list \[1\.0, 2\.0\]"),
    ("Grid length inf", lambda: jaxrod.Grid(8, inf), ValueError, "length", r"Grid: length must be positive and finite; got inf"),
    ("Delta width vector", lambda: jaxrod.Delta([0.5, 0.5]), TypeError, "width", r"Delta: width must be a real number; got list \[0\.5, 0\.5\]"),
    # a delta wider than the periodic box wraps onto itself
    ("Stokes delta wider than box", lambda: jaxrod.Stokes(GRID, 1.0, jaxrod.Delta(3 * GRID.h)), ValueError, "delta", r"Stokes: delta's support \(4c = 6, 12 cells of h = 0\.5\) must fit in the box \(length 4, n = 8 cells\).*; got delta width c = 1\.5\."),
    ("NS delta 2h on n = 4", lambda: jaxrod.NavierStokes(jaxrod.Grid(4, 4.0), 1.0, 1.0, jaxrod.Delta(2.0)), ValueError, "delta", r"NavierStokes: delta's support \(4c = 8, 8 cells of h = 1\) must fit in the box .*; got delta width c = 2\."),
    # memory, before allocating
    ("Stokes n 4096", lambda: jaxrod.Stokes(jaxrod.Grid(4096, 1.0), 1.0), ValueError, "n", r"Stokes: the fluid on the grid n = 4096 \(2 velocity-sized fields \(3, n, n, n\) and one transform, float64\) would need 4\.95 TB, more than "),
    ("NS n 4096", lambda: jaxrod.NavierStokes(jaxrod.Grid(4096, 1.0), 1.0, 1.0), ValueError, "n", r"NavierStokes: the fluid on the grid n = 4096 \(3 velocity-sized fields .*\) would need 6\.6 TB, more than "),
    # vectors where scalars belong, arrays of the wrong length
    ("NS mu vector", lambda: jaxrod.NavierStokes(GRID, 1.0, [1.0, 2.0]), ValueError, "mu", r"NavierStokes: mu must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Dry rotational_drag vector", lambda: jaxrod.Dry(1.0, [1.0, 1.0, 1.0]), ValueError, "rotational_drag", r"Dry: rotational_drag must be a positive scalar; got \[1\.0, 1\.0, 1\.0\] \(shape \(3,\)\)"),
    ("Moduli zero twist modulus", lambda: jaxrod.Moduli([1.0, 1.0, 0.0], 1.0), ValueError, "a", r"Moduli: every component of a must be positive and finite, in \(0, inf\); got \[1\.0, 1\.0, 0\.0\] \(first at index \(2,\)\)"),
    ("Moduli kappa 2 comps", lambda: jaxrod.Moduli(1.0, 1.0, [0.0, 1.0]), ValueError, "kappa", r"Moduli: kappa must have 3 components; got shape \(2,\)"),
    ("Rod ds vector", lambda: jaxrod.Rod(ROD.X, ROD.D, [0.1, 0.2]), ValueError, "ds", r"Rod: ds must be a positive scalar .*; got \[0\.1, 0\.2\] \(shape \(2,\)\)"),
    ("Motor stiffness vector", lambda: jaxrod.Motor(0, 1.0, [1.0, 2.0], initial=np.eye(3)), ValueError, "stiffness", r"Motor: stiffness must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Contact stiffness vector", lambda: jaxrod.Contact(0.3, [1.0, 2.0]), ValueError, "stiffness", r"Contact: stiffness must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("BodyForce scalar", lambda: jaxrod.BodyForce(1.0), ValueError, "force", r"BodyForce: force must have shape \(3,\); got \(\)"),
    ("Tether targets 2 comps", lambda: jaxrod.Tether((0,), [[0.0, 0.0]]), ValueError, "targets", r"Tether: targets must have shape \(1, 3\); got \(1, 2\)"),
    # the conveniences
    ("Rod.translated 2 comps", lambda: ROD.translated([1.0, 2.0]), ValueError, "v", r"Rod\.translated: v must be a vector of 3 components; got \[1\.0, 2\.0\]"),
    ("Rod.translated nan", lambda: ROD.translated([1.0, nan, 0.0]), ValueError, "v", r"Rod\.translated: every component of v must be finite; got \[1\.0, nan, 0\.0\]"),
    ("Rod.rotated reflection", lambda: ROD.rotated(np.diag([1.0, 1.0, -1.0])), ValueError, "rotation", r"Rod\.rotated: rotation is a reflection \(det = -1\), not a rotation"),
    ("Rod.rotated not orthonormal", lambda: ROD.rotated(2 * np.eye(3)), ValueError, "rotation", r"Rod\.rotated: rotation must be a rotation matrix \(orthonormal\) or a rotation vector \(3,\); got .* max \|RRᵀ − I\| = 3"),
    ("Rod.rotated shape", lambda: ROD.rotated([1.0, 2.0]), ValueError, "rotation", r"Rod\.rotated: rotation must be a rotation matrix \(3, 3\) or a rotation vector \(3,\); got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Rod.rotated about", lambda: ROD.rotated([0.0, 0.0, 1.0], about=[0.0, 0.0]), ValueError, "about", r"Rod\.rotated: about must be a point \(3 components\); got \[0\.0, 0\.0\]"),
    ("Rod.replace ds", lambda: ROD.replace(ds=-1.0), ValueError, "ds", r"Rod: ds must be a positive spacing; got -1\.0"),
    # the initial velocity
    ("Scene u float32", lambda: jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0), u=jnp.zeros((3, 8, 8, 8), jnp.float32)), TypeError, "u", r"Scene: u must have the scene's dtype float64 \(the rod's\); got a float32 array"),
    ("Scene u divergence", lambda: jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0), u=jnp.sin(GRID.coordinates() * np.pi / 2)), ValueError, "u", r"Scene: u must be discretely divergence-free \(∇_h·u = 0, .*\); got max \|∇_h·u\| = 4\.24 against max \|u\|/h = 2"),
    ("Scene u shape", lambda: jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0), u=jnp.zeros((3, 4, 4, 4))), ValueError, "u", r"Scene: u must have shape \(3, 8, 8, 8\); got \(3, 4, 4, 4\)"),
    # contact: a distance that leaves no pair, a distance too large for its exclude
    ("Contact excludes every pair", lambda: jaxrod.Contact(3.0).prepare((ROD,)), ValueError, "distance", r"Contact\.prepare: Contact distance d = 3 with exclude = \d+ \(⌈r/Δs⌉ \+ 1 for the distance d = 3\) excludes every pair of rod 0 \(16 segments, closed: index distances ≤ 8\)"),
    ("Contact exclude given beyond reach", lambda: jaxrod.Contact(0.1, exclude=8).prepare((ROD,)), ValueError, "exclude", r"Contact\.prepare: Contact distance d = 0\.1 with exclude = 8 \(given\) excludes every pair of rod 0"),
    ("Contact distance too large for exclude", lambda: jaxrod.Contact(0.5, exclude=1).prepare((ROD,)), ValueError, "distance", r"Contact\.prepare: Contact exclude must exceed d/Δs = 1\.27 on rod 0 for the distance d = 0\.5 .*; got exclude = 1\."),
    ("Contact rods twice", lambda: jaxrod.Contact(0.3, rods=(0, 0)), ValueError, "rods", r"Contact: rods must be distinct indices; got \(0, 0\)"),
    # left-handed triads are named so
    ("Motor initial left-handed", lambda: jaxrod.Motor(0, 1.0, 1.0, initial=np.diag([1.0, 1.0, -1.0])), ValueError, "initial", r"Motor: initial must be orthonormal right-handed triads \(D¹ × D² = D³\); initial is left-handed \(det = -1\)"),
    ("Tether target triad left-handed", lambda: jaxrod.Tether(triads=(0, 1), target_triads=np.stack([np.eye(3), np.diag([-1.0, 1.0, 1.0])])), ValueError, "target_triads", r"Tether: target_triads must be orthonormal right-handed triads .*; triad 1 of target_triads is left-handed \(det = -1\)"),
    # indices: twice, out of range
    ("Tether points twice", lambda: jaxrod.Tether((0, 0), np.zeros((2, 3))), ValueError, "points", r"Tether: points must be distinct indices; got \(0, 0\) \(index 0 more than once"),
    ("Tether triads twice", lambda: jaxrod.Tether(triads=[3, 1, 3], target_triads=np.stack([np.eye(3)] * 3)), ValueError, "triads", r"Tether: triads must be distinct indices; got \[3, 1, 3\] \(index 3 more than once"),
    ("BodyForce rods twice", lambda: jaxrod.BodyForce([0.0, 0.0, 1.0], rods=(1, 1)), ValueError, "rods", r"BodyForce: rods must be distinct indices; got \(1, 1\)"),
    ("Tether rod_at point range", lambda: jaxrod.Tether((20,), rod_at=ROD), ValueError, "points", r"Tether: points must be in \[0, 15\] \(rod 0 has 16 centerline points\); got 20"),
    ("Tether rod in two-rod scene", lambda: jaxrod.Scene(TWO.rod, M, jaxrod.Dry(), terms=(jaxrod.Tether((0,), [[0.0, 0, 0]], rod=2),)), ValueError, "terms", r"Scene: terms must name rods in \[0, 1\] \(the scene has 2 rods\); got 2\."),
    ("Tether point range in second rod", lambda: jaxrod.Scene(TWO.rod, M, jaxrod.Dry(), terms=(jaxrod.Tether((9,), [[0.0, 0, 0]], rod=1),)), ValueError, "points", r"Scene: Tether points must be in \[0, 8\] \(rod 1 has 9 centerline points\); got 9"),
    # the new terms
    ("Clamp targets missing", lambda: __import__("jaxrod.loads.terms").loads.terms.Clamp(0), ValueError, "target", r"Clamp: target \(3,\) and target_triad \(3, 3\) are needed"),
    ("Clamp triad range", lambda: __import__("jaxrod.loads.terms").loads.terms.Clamp(20, rod_at=ROD), ValueError, "triad", r"Clamp: triad must be in \[-16, 15\] \(rod_at has 16 triads\); got 20"),
    ("Clamp target 2 comps", lambda: __import__("jaxrod.loads.terms").loads.terms.Clamp(0, target=[0.0, 0.0], target_triad=np.eye(3)), ValueError, "target", r"Clamp: target must be a finite vector \(3 components\); got \[0\.0, 0\.0\] \(shape \(2,\)\)"),
    ("Clamp stiffness vector", lambda: __import__("jaxrod.loads.terms").loads.terms.Clamp(0, [1.0, 2.0], rod_at=ROD), ValueError, "stiffness", r"Clamp: stiffness must be a positive scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Clamp rotational_stiffness 0", lambda: __import__("jaxrod.loads.terms").loads.terms.Clamp(0, 1.0, 0.0, rod_at=ROD), ValueError, "rotational_stiffness", r"Clamp: every component of rotational_stiffness must be positive and finite, in \(0, inf\); got 0\.0"),
    ("Clamp target_triad left-handed", lambda: __import__("jaxrod.loads.terms").loads.terms.Clamp(0, target=[0.0, 0, 0], target_triad=-np.eye(3)), ValueError, "target_triad", r"Clamp: target_triad must be orthonormal right-handed triads .*; target_triad is left-handed \(det = -1\)"),
    ("Clamp triad in scene", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(__import__("jaxrod.loads.terms").loads.terms.Clamp(16, target=[0.0, 0, 0], target_triad=np.eye(3)),)), ValueError, "triad", r"Scene: Clamp triad must be in \[0, 15\] \(rod 0 has 16 triads\); got 16"),
    ("PointForce force 2 comps", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(0, [1.0, 2.0]), ValueError, "force", r"PointForce: force must be a finite vector \(3 components\); got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("PointForce force nan", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(0, [1.0, nan, 0.0]), ValueError, "force", r"PointForce: every component of force must be finite; got \[1\.0, nan, 0\.0\]"),
    ("PointForce profile", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(0, [0.0, 0, 1], profile=2.0), TypeError, "profile", r"PointForce: profile must be a callable of t .* or None; got float 2\.0"),
    ("PointForce point range", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(17, [0.0, 0, 1], rod_at=ROD), ValueError, "point", r"PointForce: point must be in \[-16, 15\] \(rod_at has 16 centerline points\); got 17"),
    ("PointForce negative point", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(-1, [0.0, 0, 1]), ValueError, "point", r"PointForce: a negative point \(-1\) counts from the end: give rod_at=the rod"),
    ("PointForce point in scene", lambda: jaxrod.Scene(ROD, M, jaxrod.Dry(), terms=(__import__("jaxrod.loads.point").loads.point.PointForce(16, [0.0, 0, 1]),)), ValueError, "point", r"Scene: PointForce point must be in \[0, 15\] \(rod 0 has 16 centerline points\); got 16"),
    ("PointCouple reference missing", lambda: __import__("jaxrod.loads.point").loads.point.PointCouple(0, [0.0, 0, 1]), ValueError, "reference", r"PointCouple: reference \(3, 3\), the triad's reference orientation, is needed"),
    ("PointCouple couple scalar", lambda: __import__("jaxrod.loads.point").loads.point.PointCouple(0, 1.0, reference=np.eye(3)), ValueError, "couple", r"PointCouple: couple must be a finite vector \(3 components\); got 1\.0 \(shape \(\)\)"),
    ("PointCouple reference left-handed", lambda: __import__("jaxrod.loads.point").loads.point.PointCouple(0, [0.0, 0, 1], reference=np.diag([1.0, -1.0, 1.0])), ValueError, "reference", r"PointCouple: reference must be orthonormal right-handed triads .*; reference is left-handed \(det = -1\)"),
    ("BodyForce rods empty", lambda: jaxrod.BodyForce([0.0, 0.0, 1.0], rods=()), ValueError, "rods", r"BodyForce: rods must name at least one rod \(or be None, for all rods\); got \(\)"),
    ("PointForce profile shape", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(0, [0.0, 0, 1], profile=lambda t: jnp.ones(2) * t), ValueError, "profile", r"PointForce: profile must return a scalar or a \(3,\) vector \(it scales the load\); got a value of shape \(2,\)"),
    ("PointCouple profile arity", lambda: __import__("jaxrod.loads.point").loads.point.PointCouple(0, [0.0, 0, 1], reference=np.eye(3), profile=lambda: 1.0), TypeError, "profile", r"PointCouple: profile must be a callable of one argument t, written in jax\.numpy .*raised TypeError"),
    ("PointForce profile numpy", lambda: __import__("jaxrod.loads.point").loads.point.PointForce(0, [0.0, 0, 1], profile=lambda t: float(t)), TypeError, "profile", r"PointForce: profile must be a callable of one argument t, written in jax\.numpy"),
    ("PointCouple triad in two-rod scene", lambda: jaxrod.Scene(TWO.rod, M, jaxrod.Dry(), terms=(__import__("jaxrod.loads.point").loads.point.PointCouple(8, [0.0, 0, 1], reference=np.eye(3), rod=1),)), ValueError, "triad", r"Scene: PointCouple triad must be in \[0, 7\] \(rod 1 has 8 triads\); got 8"),
]  # fmt: skip


# files: io, load, save_ensemble, attributes, plots
# The files of these rows, written once at import with jaxrod's own writers (no run) in a folder of their own,
# removed at exit: a run's file and its XDMF sidecar, an ensemble file, an empty file, a copy cut short, a text
# file named .xdmf, and a plain file `afile` (a parent that is a file).
FILES = Path(tempfile.mkdtemp(prefix="jaxrod-bad-inputs-"))
atexit.register(shutil.rmtree, FILES, True)
RUN_FILE, ENS_FILE, EMPTY_FILE, CUT_FILE, NOTES_FILE, AFILE = (
    FILES / n for n in ("run.h5", "ens.h5", "empty.h5", "cut.h5", "notes.xdmf", "afile")
)
_FRAME = {"t": np.zeros(1), "step": np.zeros(1, np.int64), "X": (np.asarray(ROD.X)[None],), "D": (np.asarray(ROD.D)[None],), "energy": np.zeros(1), "kinetic_energy": np.zeros(1)}  # fmt: skip
with jaxrod.io.Writer(RUN_FILE, DRY) as _w:
    _w.append(_FRAME)
XDMF_FILE = jaxrod.io.write_xdmf(RUN_FILE)
NS_FILE = FILES / "ns.h5"  # a Navier–Stokes run's file with one velocity snapshot
with jaxrod.io.Writer(NS_FILE, jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0)), fluid_snapshots=True) as _w:  # fmt: skip
    _w.append(_FRAME)
    _w.snapshot(0.0, np.zeros((3, 8, 8, 8)))
ENS = jax.tree.map(lambda x: np.stack([np.asarray(x)] * 2), TR)  # an ensemble of 2 members
jaxrod.io.save_ensemble(ENS_FILE, ENS, {"a1": [1.0, 2.0]})
EMPTY_FILE.write_bytes(b"")
CUT_FILE.write_bytes(RUN_FILE.read_bytes()[:1000])
NOTES_FILE.write_text("my notes")
AFILE.write_text("a file")
_plot = __import__("jaxrod.output.plot").output.plot

API_FILES = [
    # files of another kind
    ("load ensemble file", lambda: jaxrod.load(ENS_FILE), FileFormatError, "path", r"load: the file at path \S*/ens\.h5 is an ensemble file \(jaxrod\.io\.save_ensemble\); read it with jaxrod\.io\.load_ensemble\.$"),
    ("load_ensemble run file", lambda: jaxrod.io.load_ensemble(RUN_FILE), FileFormatError, "path", r"load_ensemble: the file at path \S*/run\.h5 is the file of one run \(jaxrod\.simulate\), not an ensemble file; read it with jaxrod\.load\.$"),
    ("load_ensemble empty", lambda: jaxrod.io.load_ensemble(EMPTY_FILE), FileFormatError, "path", r"load_ensemble: the file at path \S*/empty\.h5 is empty \(0 bytes\), not an HDF5 file"),
    ("load_ensemble xdmf", lambda: jaxrod.io.load_ensemble(XDMF_FILE), FileFormatError, "path", r"load_ensemble: the file at path \S*/run\.xdmf is an XDMF file .*not HDF5; read the HDF5 file it points to, \S*/run\.h5\.$"),
    ("load empty", lambda: jaxrod.load(EMPTY_FILE), FileFormatError, "path", r"load: the file at path \S*/empty\.h5 is empty \(0 bytes\), not an HDF5 file"),
    ("load cut short", lambda: jaxrod.load(CUT_FILE), FileFormatError, "path", r"load: the file at path \S*/cut\.h5 is damaged: it was cut short \(1000 of its \d+ bytes are there\)"),
    ("load directory", lambda: jaxrod.load(FILES), IsADirectoryError, "path", r"load: path = \S+ is a directory, not an HDF5 file"),
    ("attributes xdmf", lambda: jaxrod.io.attributes(XDMF_FILE), FileFormatError, "path", r"attributes: the file at path \S*/run\.xdmf is an XDMF file \(the ParaView sidecar of jaxrod\.io\.write_xdmf\)"),
    ("attributes text file", lambda: jaxrod.io.attributes(NOTES_FILE), FileFormatError, "path", r"attributes: the file at path \S*/notes\.xdmf is not a readable HDF5 file"),
    ("datasets directory", lambda: jaxrod.io.datasets(FILES), IsADirectoryError, "path", r"datasets: path = \S+ is a directory, not an HDF5 file"),
    ("datasets cut short", lambda: jaxrod.io.datasets(CUT_FILE), FileFormatError, "path", r"datasets: the file at path \S*/cut\.h5 is damaged: it was cut short"),
    ("velocity ensemble file", lambda: jaxrod.io.velocity(ENS_FILE), FileFormatError, "path", r"velocity: the file at path \S*/ens\.h5 is an ensemble file"),
    ("velocity index", lambda: jaxrod.io.velocity(NS_FILE, 1), ValueError, "i", r"velocity: i must be an integer in \[-1, 0\]; got 1"),
    ("velocity index str", lambda: jaxrod.io.velocity(NS_FILE, "last"), TypeError, "i", r"velocity: i must be an integer in \[-1, 0\]; got 'last'"),
    ("attributes path int", lambda: jaxrod.io.attributes(3), TypeError, "path", r"attributes: a file path must be a str or os\.PathLike; got 3"),
    ("write_xdmf path int", lambda: jaxrod.io.write_xdmf(3), TypeError, "path", r"write_xdmf: path: a file path must be a str or os\.PathLike; got 3"),
    ("velocity no snapshots", lambda: jaxrod.io.velocity(RUN_FILE), ValueError, "save_fluid", r"velocity: \S*/run\.h5 holds no velocity snapshots \(simulate\(\.\.\., save_fluid=True\)\)"),
    ("resume ensemble file", lambda: jaxrod.simulate(DRY, 0.01, 0.001, resume=ENS_FILE, progress=False), FileFormatError, "resume", r"simulate: resume: the file at path \S*/ens\.h5 is an ensemble file \(jaxrod\.io\.save_ensemble\)"),
    ("resume empty file", lambda: jaxrod.simulate(DRY, 0.01, 0.001, resume=EMPTY_FILE, progress=False), FileFormatError, "resume", r"simulate: resume: the file at path \S*/empty\.h5 is empty"),
    ("resume xdmf", lambda: jaxrod.simulate(DRY, 0.01, 0.001, resume=XDMF_FILE, progress=False), FileFormatError, "resume", r"simulate: resume: the file at path \S*/run\.xdmf is an XDMF file"),
    ("write_xdmf ensemble file", lambda: jaxrod.io.write_xdmf(ENS_FILE), FileFormatError, "path", r"write_xdmf: the file at path \S*/ens\.h5 is an ensemble file"),
    # never overwritten without overwrite=True; never a data file replaced by a sidecar or a figure
    ("save_ensemble existing", lambda: jaxrod.io.save_ensemble(ENS_FILE, ENS, {}), FileExistsError, "overwrite=True", r"save_ensemble: path = \S*/ens\.h5 exists; pass overwrite=True to replace it\.$"),
    ("save_ensemble over a run", lambda: jaxrod.io.save_ensemble(RUN_FILE, ENS, {}), FileExistsError, "path", r"save_ensemble: path = \S*/run\.h5 exists; pass overwrite=True"),
    ("save_ensemble overwrite str", lambda: jaxrod.io.save_ensemble(ENS_FILE, ENS, {}, overwrite="yes"), TypeError, "overwrite", r"save_ensemble: overwrite must be True or False; got 'yes'"),
    ("save_ensemble suffix", lambda: jaxrod.io.save_ensemble(FILES / "ens.npz", ENS, {}), ValueError, "path", r"save_ensemble: path = \S*/ens\.npz must end in \.h5 or \.hdf5 .*; got the suffix '\.npz'"),
    ("save_ensemble under a file", lambda: jaxrod.io.save_ensemble(AFILE / "ens.h5", ENS, {}), NotADirectoryError, "path", r"save_ensemble: the folder of path = \S*/afile/ens\.h5 cannot exist: \S*/afile is a file, not a folder"),
    ("save_ensemble one run", lambda: jaxrod.io.save_ensemble(FILES / "new.h5", TR, {}), ValueError, "trajectory", r"save_ensemble: trajectory must be an ensemble's \(jaxrod\.ensemble: t of shape \(B, T\)\); got t of shape \(3,\)"),
    ("save_ensemble values size", lambda: jaxrod.io.save_ensemble(FILES / "new.h5", ENS, {"a1": [1.0, 2.0, 3.0]}), ValueError, "values", r"save_ensemble: values\['a1'\] must have one entry per member, a leading size of 2 .*; got shape \(3,\)"),
    ("save_ensemble values name", lambda: jaxrod.io.save_ensemble(FILES / "new.h5", ENS, {"a/1": [1.0, 2.0]}), ValueError, "values", r"save_ensemble: values keys must be non-empty names without '/' .*; got 'a/1'"),
    ("save_ensemble values str", lambda: jaxrod.io.save_ensemble(FILES / "new.h5", ENS, {"tag": ["x", "y"]}), TypeError, "values", r"save_ensemble: values\['tag'\] must be a numeric array with one entry per member; got list \['x', 'y'\]"),
    ("save_ensemble attrs reserved", lambda: jaxrod.io.save_ensemble(FILES / "new.h5", ENS, {}, {"rod.ds": 1.0}), ValueError, "attrs", r"save_ensemble: attrs\['rod\.ds'\] would replace an attribute that jaxrod writes itself"),
    ("write_xdmf onto the data", lambda: jaxrod.io.write_xdmf(RUN_FILE, RUN_FILE), ValueError, "xdmf_path", r"write_xdmf: xdmf_path = \S*/run\.h5 must end in \.xdmf or \.xmf; got the suffix '\.h5'"),
    ("write_xdmf onto notes", lambda: jaxrod.io.write_xdmf(RUN_FILE, NOTES_FILE), FileExistsError, "xdmf_path", r"write_xdmf: xdmf_path = \S*/notes\.xdmf exists and is not an XDMF file"),
    ("write_xdmf folder", lambda: jaxrod.io.write_xdmf(RUN_FILE, FILES / "no" / "run.xdmf"), FileNotFoundError, "xdmf_path", r"write_xdmf: the folder of xdmf_path = \S*/no/run\.xdmf does not exist"),
    # simulate's attrs and out
    ("simulate attrs run.dt", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out=FILES / "new.h5", attrs={"run.dt": 0.5}, progress=False), ValueError, "attrs", r"simulate: attrs\['run\.dt'\] would replace an attribute that jaxrod writes itself .*; give it another name\.$"),
    ("simulate attrs dtype", lambda: jaxrod.simulate(DRY, 0.01, 0.001, attrs={"dtype": "float32"}, progress=False), ValueError, "attrs", r"simulate: attrs\['dtype'\] would replace an attribute that jaxrod writes itself"),
    ("simulate attrs strings", lambda: jaxrod.simulate(DRY, 0.01, 0.001, attrs={"tags": ["a", "b"]}, progress=False), TypeError, "attrs", r"simulate: attrs\['tags'\] must be a number, string, boolean or numeric array .*; got list \['a', 'b'\]"),
    ("simulate attrs huge", lambda: jaxrod.simulate(DRY, 0.01, 0.001, attrs={"big": np.zeros(10_000)}, progress=False), ValueError, "attrs", r"simulate: attrs\['big'\] cannot be stored as an HDF5 attribute \(80000 bytes; .*up to 64 KiB\)"),
    ("simulate attrs int overflow", lambda: jaxrod.simulate(DRY, 0.01, 0.001, attrs={"n": 2**70}, progress=False), ValueError, "attrs", r"simulate: attrs\['n'\] cannot be stored as an HDF5 attribute \(a scalar;"),
    ("simulate out under a file", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out=AFILE / "x.h5", progress=False), NotADirectoryError, "out", r"simulate: the folder of out = \S*/afile/x\.h5 cannot exist: \S*/afile is a file, not a folder"),
    ("simulate out suffix", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out=FILES / "ring.xdmf", progress=False), ValueError, "out", r"simulate: out = \S*/ring\.xdmf must end in \.h5 or \.hdf5 .*; got the suffix '\.xdmf'"),
    ("simulate out no suffix", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out=FILES / "ring", progress=False), ValueError, "out", r"simulate: out = \S*/ring must end in \.h5 or \.hdf5 .*; got no suffix"),
    ("simulate out directory", lambda: jaxrod.simulate(DRY, 0.01, 0.001, out=FILES, progress=False), IsADirectoryError, "out", r"simulate: out = \S+ is a directory; give a file name such as run\.h5"),
    # Trajectory
    ("Trajectory energy frames", lambda: jaxrod.Trajectory(t=np.arange(3.0), X=np.zeros((3, 4, 3)), D=np.zeros((3, 3, 3, 3)), energy=np.zeros(2), kinetic_energy=np.zeros(3), step=np.arange(3), ds=0.1, closed=False), ValueError, "energy", r"Trajectory: energy must have the shape of t, \(3,\); got \(2,\)"),
    ("Trajectory X frames", lambda: jaxrod.Trajectory(t=np.arange(3.0), X=np.zeros((2, 4, 3)), D=np.zeros((3, 3, 3, 3)), energy=np.zeros(3), kinetic_energy=np.zeros(3), step=np.arange(3), ds=0.1, closed=False), ValueError, "X", r"Trajectory: X must have the frames of t, \(3,\), as its leading axes; got shape \(2, 4, 3\)"),
    ("Trajectory rods count", lambda: jaxrod.Trajectory(t=np.arange(3.0), X=(np.zeros((3, 4, 3)),) * 2, D=(np.zeros((3, 3, 3, 3)),), energy=np.zeros(3), kinetic_energy=np.zeros(3), step=np.arange(3), ds=(0.1, 0.1), closed=(False, False)), ValueError, "D", r"Trajectory: X is a tuple of 2 rods, so D must be a tuple of 2 too; got a tuple of 1"),
    ("Trajectory t 3-D", lambda: jaxrod.Trajectory(t=np.zeros((1, 1, 3)), X=np.zeros((1, 1, 3, 4, 3)), D=np.zeros((1, 1, 3, 3, 3, 3)), energy=np.zeros((1, 1, 3)), kinetic_energy=np.zeros((1, 1, 3)), step=np.zeros((1, 1, 3)), ds=0.1), ValueError, "t", r"Trajectory: t must have shape \(T,\) \(or \(B, T\) for an ensemble\); got shape \(1, 1, 3\)"),
    ("Trajectory part range", lambda: TR2.part(2), IndexError, "j", r"Trajectory\.part: rod index j must be in \[-2, 1\]; got 2"),
    ("Trajectory member of one run", lambda: TR.member(0), ValueError, "t", r"Trajectory\.member: this is one run's trajectory \(t of shape \(3,\)\), not an ensemble's"),
    ("Trajectory rod of an ensemble", lambda: ENS.rod(0), ValueError, "t", r"Trajectory\.rod: an ensemble trajectory \(t of shape \(2, 3\)\); take a member first, tr\.member\(i\)"),
    ("Trajectory member range", lambda: ENS.member(2), IndexError, "i", r"Trajectory\.member: member index i must be in \[-2, 1\]; got 2"),
    # plots
    ("plot_rod path suffix", lambda: _plot.plot_rod(ROD, FILES / "rod.h5"), ValueError, "path", r"plot_rod: path = \S*/rod\.h5 must end in an image format's suffix \(\.png, .*; got the suffix '\.h5'"),
    ("plot_rod path folder", lambda: _plot.plot_rod(ROD, FILES / "no" / "rod.png"), FileNotFoundError, "path", r"plot_rod: the folder of path = \S*/no/rod\.png does not exist"),
    ("plot_rod radius str", lambda: _plot.plot_rod(ROD, radius="thin"), TypeError, "radius", r"plot_rod: radius must be a real number; got str 'thin'"),
    ("plot_rod radius negative", lambda: _plot.plot_rod(ROD, radius=-0.1), ValueError, "radius", r"plot_rod: radius must be positive and finite; got -0\.1"),
    ("plot_rod ax", lambda: _plot.plot_rod(ROD, ax=3), TypeError, "ax", r"plot_rod: ax must be a matplotlib 3D axes .*; got int 3"),
    ("plot_rod colorbar", lambda: _plot.plot_rod(ROD, colorbar="no"), TypeError, "colorbar", r"plot_rod: colorbar must be True or False; got 'no'"),
    ("plot_rod batched", lambda: _plot.plot_rod(jax.tree.map(lambda x: np.stack([x, x]), ROD)), ValueError, "rod", r"plot_rod: rod must be a single rod, with D of shape \(M, 3, 3\); got D of shape \(2, 16, 3, 3\)"),
    ("plot_rod not a rod", lambda: _plot.plot_rod((ROD, "x")), TypeError, "rod", r"plot_rod: rod must be a jaxrod\.Rod; got str"),
    ("twist_angle batched", lambda: _plot.twist_angle(jax.tree.map(lambda x: np.stack([x, x]), ROD)), ValueError, "rod", r"twist_angle: rod must be a single rod"),
    ("plot_series type", lambda: _plot.plot_series(ROD), TypeError, "tr", r"plot_series: tr must be a jaxrod\.Trajectory; got a Rod"),
    ("plot_series ensemble", lambda: _plot.plot_series(ENS), ValueError, "tr", r"plot_series: tr must be one run's trajectory \(t of shape \(T,\)\); got t of shape \(2, 3\)"),
    ("plot_series terms", lambda: _plot.plot_series(TR, terms=-1), ValueError, "terms", r"plot_series: terms must be an integer ≥ 0; got -1"),
    ("plot_series path", lambda: _plot.plot_series(TR, FILES / "series.h5"), ValueError, "path", r"plot_series: path = \S*/series\.h5 must end in an image format's suffix"),
]  # fmt: skip


# fit, observations, parameters, ensemble
OBS_DT = 0.01  # the step of OBS's times
API_FITS = [
    ("fit params None", lambda: jaxrod.fit(DRY, OBS, None, dt=OBS_DT), TypeError, "params", r"fit: params must be a parameter name or a tuple of names \(e\.g\. \('a12', 'a3', 'b'\)\); got NoneType None"),
    ("fit params set", lambda: jaxrod.fit(DRY, OBS, {"a3"}, dt=OBS_DT), TypeError, "params", r"fit: params must be a parameter name or a tuple of names .*; got set \{'a3'\}"),
    ("fit params empty", lambda: jaxrod.fit(DRY, OBS, (), dt=OBS_DT), ValueError, "params", r"fit: params must name at least one parameter; got \(\)"),
    ("fit params twice", lambda: jaxrod.fit(DRY, OBS, ("a12", "a12"), dt=OBS_DT), ValueError, "params", r"fit: params names 'a12' twice; each parameter is fitted once; got params = \('a12', 'a12'\)"),
    ("fit params a and a1", lambda: jaxrod.fit(DRY, OBS, ("a", "a1"), dt=OBS_DT), ValueError, "params", r"fit: params 'a' and 'a1' overlap: both set a1; fit each value through one name; got params = \('a', 'a1'\)"),
    ("fit params a12 and a2", lambda: jaxrod.fit(DRY, OBS, ("a2", "b", "a12"), dt=OBS_DT), ValueError, "params", r"fit: params 'a2' and 'a12' overlap: both set a2;"),
    ("fit params moduli[0] alias", lambda: jaxrod.fit(DRY, OBS, ("moduli[0].a3", "a3"), dt=OBS_DT), ValueError, "params", r"fit: params 'moduli\[0\]\.a3' and 'a3' overlap: both set a3;"),
    ("fit params bare and indexed", lambda: jaxrod.fit(TWO, {"t": [0.0, 0.01], "X": (np.zeros((2, 8, 3)), np.zeros((2, 8, 3)))}, ("kappa", "moduli[1].kappa3"), dt=OBS_DT), ValueError, "params", r"fit: params 'kappa' and 'moduli\[1\]\.kappa3' overlap: both set rod 1's kappa3;"),
    ("fit params terms twice", lambda: jaxrod.fit(TWO, {"t": [0.0, 0.01], "X": (np.zeros((2, 8, 3)), np.zeros((2, 8, 3)))}, ("terms[1].stiffness", "terms[1].stiffness"), dt=OBS_DT), ValueError, "params", r"fit: params names 'terms\[1\]\.stiffness' twice"),
    ("fit params rod", lambda: jaxrod.fit(DRY, OBS, ("a3", "rod"), dt=OBS_DT), ValueError, "params", r"fit: params must not hold 'rod': the initial rod is not a fitted parameter .*; got params = \('a3', 'rod'\)"),
    ("fit params unknown", lambda: jaxrod.fit(DRY, OBS, ("a3", "kapa3"), dt=OBS_DT), ValueError, "params", r"fit: unknown parameter 'kapa3'; accepted names: a, b, .*; params = \('a3', 'kapa3'\): did you mean 'kappa3'"),
    ("fit params not a string", lambda: jaxrod.fit(DRY, OBS, ("a3", 3), dt=OBS_DT), TypeError, "params", r"fit: a parameter name must be a string; got 3 \(in params = \('a3', 3\)\)"),
    ("fit steps float", lambda: jaxrod.fit(DRY, OBS, "a3", dt=OBS_DT, steps=2.5), ValueError, "steps", r"fit: steps must be an integer ≥ 0; got 2\.5"),
    ("fit steps str", lambda: jaxrod.fit(DRY, OBS, "a3", dt=OBS_DT, steps="30"), TypeError, "steps", r"fit: steps must be an integer ≥ 0; got '30'"),
    ("fit noise nan", lambda: jaxrod.fit(DRY, OBS, "a3", dt=OBS_DT, noise=nan), ValueError, "noise", r"fit: noise must be positive and finite; got nan"),
    ("fit noise triads", lambda: jaxrod.fit(DRY, {**OBS, "D": np.tile(np.eye(3), (2, 16, 1, 1))}, "a3", dt=OBS_DT, triads=True, noise=(0.1, -1.0)), ValueError, "noise[1]", r"fit: noise\[1\] must be positive and finite; got -1\.0"),
    ("fit dt", lambda: jaxrod.fit(DRY, OBS, "a3", dt=-0.01), ValueError, "dt", r"fit: dt must be positive and finite; got -0\.01"),
    ("fit checkpoint_every", lambda: jaxrod.fit(DRY, OBS, "a3", dt=OBS_DT, checkpoint_every=0), ValueError, "checkpoint_every", r"fit: checkpoint_every must be an integer ≥ 1; got 0"),
    ("fit optimizer class", lambda: jaxrod.fit(DRY, OBS, "a3", dt=OBS_DT, optimizer=__import__("optax").adam), TypeError, "optimizer", r"fit: optimizer must be an optax\.GradientTransformation .*; got function"),
    ("fit observed X nan", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.where(np.arange(16)[:, None] == 3, nan, np.ones((2, 16, 3)))}, "a3", dt=OBS_DT), ValueError, "X", r"fit: observed 'X' must be finite; frame 0 holds NaN or Inf: nan at index \(0, 3, 0\)"),
    ("fit observed X shape", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.zeros((2, 16, 2))}, "a3", dt=OBS_DT), ValueError, "X", r"fit: observed needs T ≥ 1 times t \(T,\) and centerline points X of shape \(T, Mo, 3\); got t \(2,\), X \(2, 16, 2\)"),
    # observed times in another unit than the scene's: a billion steps, refused before allocating
    ("fit times in ms, frames", lambda: jaxrod.fit(DRY, {"t": [0.0, 1e-3, 1e6], "X": np.ones((3, 16, 3))}, "a3", dt=1e-3), ValueError, "t", r"fit: the run to the last observed time t = 1e\+06 \(1e\+09 steps of dt = 0\.001, 1e\+09 frames; .*\) would need [\d.]+ TB, more than .* memory .*observed 't'"),
    ("fit times in ms, steps", lambda: jaxrod.fit(DRY, {"t": [0.0, 1e6], "X": np.ones((2, 16, 3))}, "a3", dt=1e-3), ValueError, "t", r"fit: the last observed time t = 1e\+06 is 1e\+09 steps of dt = 0\.001: every iteration would run them .*observed 't'"),
    ("fit times in ms, reverse mode", lambda: jaxrod.fit(DRY, {"t": [0.0, 1e6], "X": np.ones((2, 16, 3))}, ("a", "b", "kappa"), dt=1e-3), ValueError, "t", r"fit: the run to the last observed time t = 1e\+06 \(1e\+09 steps of dt = 0\.001, 2 frames; reverse mode, 2\.5e\+08 checkpoints\) would need [\d.]+ GB"),
    # the names of parameters
    ("get_parameter unknown", lambda: jaxrod.get_parameter(DRY, "kapa3"), ValueError, "name", r"get_parameter: unknown parameter 'kapa3'; accepted names: .*; name = 'kapa3': did you mean 'kappa3'"),
    ("set_parameter unknown", lambda: jaxrod.set_parameter(DRY, "drags", 1.0), ValueError, "name", r"set_parameter: unknown parameter 'drags'; accepted names: .*; name = 'drags': did you mean 'drag'"),
    ("set_parameter shape", lambda: jaxrod.set_parameter(DRY, "a3", [1.0, 2.0]), ValueError, "value", r"set_parameter: parameter 'a3' takes a positive, finite scalar; the value has shape \(2,\) \(got \[1\.0, 2\.0\]\)"),
    ("get_parameter name type", lambda: jaxrod.get_parameter(DRY, 3), TypeError, "name", r"get_parameter: a parameter name must be a string; got 3 \(in name = 3\)"),
    # ensemble
    ("ensemble devices str", lambda: jaxrod.ensemble(DRY, {"a3": [0.8]}, 0.01, 0.01, devices="tpu"), ValueError, "devices", r"ensemble: devices 'tpu' names no platform of this machine \('cpu'.*\); devices must be a non-empty list of jax devices \(or a platform name: 'cpu'.*; or one jax\.Device\)"),
    ("ensemble devices list of str", lambda: jaxrod.ensemble(DRY, {"a3": [0.8]}, 0.01, 0.01, devices=["cpu"]), TypeError, "devices", r"ensemble: devices must be .*; got \['cpu'\], which holds str 'cpu'"),
    ("ensemble devices twice", lambda: jaxrod.ensemble(DRY, {"a3": [0.8]}, 0.01, 0.01, devices=jax.devices()[:1] * 2), ValueError, "devices", r"ensemble: devices lists a device twice; got \[.*\]"),
    ("ensemble devices int", lambda: jaxrod.ensemble(DRY, {"a3": [0.8]}, 0.01, 0.01, devices=0), TypeError, "devices", r"ensemble: devices must be .*; got int 0"),
    ("ensemble batch empty", lambda: jaxrod.ensemble(DRY, {}, 0.01, 0.01), ValueError, "batch", r"ensemble: batch is empty \(\{\}\); give a mapping"),
    ("ensemble batch unknown", lambda: jaxrod.ensemble(DRY, {"kapa3": [0.1]}, 0.01, 0.01), ValueError, "batch", r"ensemble: unknown parameter 'kapa3'; accepted names: .*; batch keys \('kapa3',\): did you mean 'kappa3'"),
    ("ensemble batch type", lambda: jaxrod.ensemble(DRY, [1.0, 2.0], 0.01, 0.01), TypeError, "batch", r"ensemble: batch must be a mapping of parameter name -> values .*; got list \[1\.0, 2\.0\]"),
    ("ensemble memory", lambda: jaxrod.ensemble(DRY, {"a3": [0.8, 0.9]}, 1e6, 1e-3), ValueError, "t1", r"ensemble: the saved frames of 2 members \(t1/dt = 1e\+09 steps, save_every = 1: 1e\+09 frames each\) would need [\d.]+ TB, .*Are t1 and dt in the scene's time units"),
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

# jaxrod.presets: a config's functions given something else than a config, a preset or a dtype
API_PRESETS = [
    ("presets build a preset's name", lambda: jaxrod.presets.build("michell"), TypeError, "cfg", r"build: cfg must be a config, a dict of config keys; got the string 'michell' \(a preset's name: jaxrod\.presets\.config\('michell'\) is its config\)"),
    ("presets run a preset's name", lambda: jaxrod.presets.run("relax", "/tmp/unused.h5"), TypeError, "cfg", r"run: cfg must be a config, a dict of config keys; got the string 'relax' \(a preset's name"),
    ("presets build a list", lambda: jaxrod.presets.build([("n", 16)]), TypeError, "cfg", r"build: cfg must be a config, a dict of config keys; got list \[\('n', 16\)\]$"),
    ("presets as_toml a name", lambda: jaxrod.presets.as_toml("relax"), TypeError, "cfg", r"as_toml: cfg must be a config, a dict of config keys; got the string 'relax'"),
    ("presets check_keys a name", lambda: jaxrod.presets.check_keys("relax", {}), TypeError, "base", r"check_keys: base must be a config, a dict of config keys; got the string 'relax'"),
    ("presets check_run a name", lambda: jaxrod.presets.check_run("relax"), TypeError, "cfg", r"check_run: cfg must be a config, a dict of config keys; got the string 'relax'"),
    ("presets resolve overrides a name", lambda: jaxrod.presets.resolve({}, "relax"), TypeError, "overrides", r"resolve: overrides must be a config, a dict of config keys; got the string 'relax'"),
    ("presets config preset int", lambda: jaxrod.presets.config(42), TypeError, "preset", r"config: preset must be the name of a preset \(michell, .*\); got int 42"),
    ("presets config unknown preset", lambda: jaxrod.presets.config("nosuch"), ValueError, "preset", r"config: unknown preset 'nosuch'; presets: michell, "),
    ("presets build dtype nonsense", lambda: jaxrod.presets.build(jaxrod.presets.config("relax"), dtype="nonsense"), ValueError, "dtype", r"build: dtype must be float32 or float64; got 'nonsense'"),
]  # fmt: skip
API += API_PRESETS

API += API_CONSTRUCTORS + API_FILES + API_FITS + API_RUNS

# Issue 29: FreeSpace (construction, the wall, runs)
_ABOVE = jaxrod.straight(8, 1.0).translated([0.0, 0.0, 0.5])  # z from 0.5 to 1.5
API_29 = [
    ("FreeSpace epsilon 0", lambda: jaxrod.FreeSpace(1.0, 0.0), ValueError, "epsilon", r"FreeSpace: every component of epsilon must be positive and finite, in \(0, inf\); got 0\.0"),
    ("FreeSpace epsilon negative", lambda: jaxrod.FreeSpace(1.0, -0.1), ValueError, "epsilon", r"FreeSpace: every component of epsilon must be positive and finite, in \(0, inf\); got -0\.1"),
    ("FreeSpace epsilon nan", lambda: jaxrod.FreeSpace(1.0, nan), ValueError, "epsilon", r"FreeSpace: every component of epsilon must be positive and finite, in \(0, inf\); got nan"),
    ("FreeSpace epsilon inf", lambda: jaxrod.FreeSpace(1.0, inf), ValueError, "epsilon", r"FreeSpace: every component of epsilon must be positive and finite, in \(0, inf\); got inf"),
    ("FreeSpace epsilon vector", lambda: jaxrod.FreeSpace(1.0, [0.1, 0.2]), ValueError, "epsilon", r"FreeSpace: epsilon must be a positive scalar; got \[0\.1, 0\.2\] \(shape \(2,\)\)"),
    ("FreeSpace epsilon str", lambda: jaxrod.FreeSpace(1.0, "x"), TypeError, "epsilon", r"FreeSpace: epsilon must be an array of real numbers; got 'x'"),
    ("FreeSpace mu 0", lambda: jaxrod.FreeSpace(0.0, 0.1), ValueError, "mu", r"FreeSpace: every component of mu must be positive and finite, in \(0, inf\); got 0\.0"),
    ("FreeSpace mu negative", lambda: jaxrod.FreeSpace(-1.0, 0.1), ValueError, "mu", r"FreeSpace: every component of mu must be positive and finite, in \(0, inf\); got -1\.0"),
    ("FreeSpace mu nan", lambda: jaxrod.FreeSpace(nan, 0.1), ValueError, "mu", r"FreeSpace: every component of mu must be positive and finite, in \(0, inf\); got nan"),
    ("FreeSpace wall str", lambda: jaxrod.FreeSpace(1.0, 0.1, wall="0"), TypeError, "wall", r"FreeSpace: wall must be a number, the height z0 of the no-slip plane z = z0 \(or None for unbounded fluid\); got '0'"),
    ("FreeSpace wall list", lambda: jaxrod.FreeSpace(1.0, 0.1, wall=[0.0]), TypeError, "wall", r"FreeSpace: wall must be a number, the height z0 of the no-slip plane z = z0 \(or None for unbounded fluid\); got \[0\.0\]"),
    ("FreeSpace wall bool", lambda: jaxrod.FreeSpace(1.0, 0.1, wall=True), TypeError, "wall", r"FreeSpace: wall must be a number, the height z0 of the no-slip plane z = z0 \(or None for unbounded fluid\); got True"),
    ("FreeSpace wall nan", lambda: jaxrod.FreeSpace(1.0, 0.1, wall=nan), ValueError, "wall", r"FreeSpace: every component of wall must be finite; got nan"),
    ("FreeSpace tile 0", lambda: jaxrod.FreeSpace(1.0, 0.1, tile=0), ValueError, "tile", r"FreeSpace: tile must be an integer ≥ 1; got 0"),
    ("FreeSpace tile 1.5", lambda: jaxrod.FreeSpace(1.0, 0.1, tile=1.5), ValueError, "tile", r"FreeSpace: tile must be an integer ≥ 1; got 1\.5"),
    ("FreeSpace tile str", lambda: jaxrod.FreeSpace(1.0, 0.1, tile="8"), TypeError, "tile", r"FreeSpace: tile must be an integer ≥ 1; got '8'"),
    ("Scene rod below the wall", lambda: jaxrod.Scene(_ABOVE, M, jaxrod.FreeSpace(1.0, 0.1, wall=0.7)), ValueError, "wall", r"Scene: every rod point must lie above the wall of FreeSpace, at z > 0\.7 \(wall=0\.7\); centerline point 0 of the rod is at z = 0\.5, below it"),
    ("Scene rod on the wall", lambda: jaxrod.Scene(_ABOVE, M, jaxrod.FreeSpace(1.0, 0.1, wall=0.5)), ValueError, "rod", r"Scene: every rod point must lie above the wall of FreeSpace, at z > 0\.5 \(wall=0\.5\); centerline point 0 of the rod is at z = 0\.5, on it"),
    ("Scene second rod below the wall", lambda: jaxrod.Scene((_ABOVE, _ABOVE.translated([1.0, 0.0, -0.6])), M, jaxrod.FreeSpace(1.0, 0.1, wall=0.0)), ValueError, "rod", r"Scene: every rod point must lie above the wall of FreeSpace, at z > 0 \(wall=0\); centerline point 0 of the rod is at z = -0\.1, below it"),
]  # fmt: skip

# Issue 29: jaxrod.flow and the flow-field plot
API_29_FLOW = [
    ("flow scene a string", lambda: jaxrod.flow("scene.h5", np.zeros((4, 3))), TypeError, "scene", r"flow: scene must be a jaxrod\.Scene"),
    ("flow points (4, 2)", lambda: jaxrod.flow(STOKES, np.zeros((4, 2))), ValueError, "points", r"flow: points must be an array of shape \(\.\.\., 3\) \(at least one point with x, y, z\); got shape \(4, 2\)"),
    ("flow points empty", lambda: jaxrod.flow(STOKES, np.zeros((0, 3))), ValueError, "points", r"flow: points must be an array of shape \(\.\.\., 3\) \(at least one point with x, y, z\); got shape \(0, 3\)"),
    ("flow points scalar", lambda: jaxrod.flow(STOKES, 1.0), ValueError, "points", r"flow: points must be an array of shape \(\.\.\., 3\) \(at least one point with x, y, z\); got shape \(\)"),
    ("flow points (2,)", lambda: jaxrod.flow(STOKES, [1.0, 2.0]), ValueError, "points", r"flow: points must be an array of shape \(\.\.\., 3\) \(at least one point with x, y, z\); got shape \(2,\)"),
    ("flow points nan", lambda: jaxrod.flow(STOKES, [[1.0, 1.0, 1.0], [1.0, nan, 1.0]]), ValueError, "points", r"flow: every component of points must be finite; got \[\[1\.0, 1\.0, 1\.0\], \[1\.0, nan, 1\.0\]\] \(first at index \(1, 1\)\)"),
    ("flow points inf", lambda: jaxrod.flow(jaxrod.Scene(ROD.translated([0.0, 0.0, 2.0]), M, jaxrod.FreeSpace(1.0, 0.1, wall=0.0)), np.full((2, 3), inf)), ValueError, "points", r"flow: every component of points must be finite; got .*inf.* \(first at index \(0, 0\)\)"),
    ("flow points str", lambda: jaxrod.flow(STOKES, "x"), TypeError, "points", r"flow: points must be an array of real numbers; got 'x'"),
    ("plot_flow plane", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, plane="zx"), ValueError, "plane", r"plot_flow: plane must be one of 'xy', 'xz', 'yz'; got 'zx'"),
    ("plot_flow kind", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, kind="arrows"), ValueError, "kind", r"plot_flow: kind must be one of 'quiver', 'stream'; got 'arrows'"),
    ("plot_flow n 1", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, n=1), ValueError, "n", r"plot_flow: n must be an integer ≥ 2; got 1"),
    ("plot_flow at nan", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, at=nan), ValueError, "at", r"plot_flow: at must be finite; got nan"),
    ("plot_flow extent shape", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, extent=(0.0, 1.0)), ValueError, "extent", r"plot_flow: extent must be \(\(lo, hi\), \(lo, hi\)\) with finite lo < hi along the plane 'xz''s two axes; got \(0\.0, 1\.0\)"),
    ("plot_flow extent reversed", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, extent=((1.0, 0.0), (0.0, 1.0))), ValueError, "extent", r"plot_flow: extent must be \(\(lo, hi\), \(lo, hi\)\) with finite lo < hi"),
    ("plot_flow scene", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(ROD), TypeError, "scene", r"plot_flow: scene must be a jaxrod\.Scene; got a Rod"),
    ("plot_flow path suffix", lambda: __import__("jaxrod.output.plot").output.plot.plot_flow(STOKES, path="flow.h5"), ValueError, "path", r"plot_flow: path = flow\.h5 must end in an image format's suffix"),
]  # fmt: skip

API += API_29 + API_29_FLOW

# Issue 30: temperature (kT, keys, steppers), its diagnostics
_HOT = jaxrod.Scene(ROD, M, jaxrod.Dry(kT=0.01))  # a thermal Dry scene (kT > 0: runs need a key)
_HOT_STOKES = jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.Stokes(GRID, 1.0, kT=0.01))
_NS = jaxrod.Scene(centered(ROD, 4.0), M, jaxrod.NavierStokes(GRID, 1.0, 1.0))
_KEY = jax.random.key(0)
_KEYS = jax.random.split(_KEY, 2)
_KEY_HINT = r"key must be a JAX random key, jax\.random\.key\(seed\)"
API_30 = [
    # kT of the fluid models: a non-negative, finite real scalar (FreeSpace has no kT yet)
    ("FreeSpace kT negative", lambda: jaxrod.FreeSpace(1.0, 0.1, kT=-1.0), ValueError, "kT", r"FreeSpace: every component of kT must be non-negative and finite, in \[0, inf\); got -1\.0"),
    ("FreeSpace kT nan", lambda: jaxrod.FreeSpace(1.0, 0.1, kT=nan), ValueError, "kT", r"FreeSpace: every component of kT must be non-negative and finite, in \[0, inf\); got nan"),
    ("FreeSpace kT complex", lambda: jaxrod.FreeSpace(1.0, 0.1, kT=1j), TypeError, "kT", r"FreeSpace: kT must be real; got the complex value 1j"),
    ("FreeSpace kT vector", lambda: jaxrod.FreeSpace(1.0, 0.1, kT=[0.1, 0.2]), ValueError, "kT", r"FreeSpace: kT must be a non-negative scalar; got \[0\.1, 0\.2\] \(shape \(2,\)\)"),
    ("FreeSpace kT with a wall", lambda: jaxrod.FreeSpace(1.0, 0.1, wall=0.0, kT=1.0), ValueError, "kT", r"FreeSpace: kT must be 0 above a wall \(wall=0\.0\): the regularized image system's mobility is not positive definite near the wall"),
    ("FreeSpace kT negative with a wall", lambda: jaxrod.FreeSpace(1.0, 0.1, wall=0.0, kT=-1.0), ValueError, "kT", r"FreeSpace: every component of kT must be non-negative and finite, in \[0, inf\); got -1\.0"),
    ("Dry kT negative", lambda: jaxrod.Dry(kT=-1.0), ValueError, "kT", r"Dry: every component of kT must be non-negative and finite, in \[0, inf\); got -1\.0"),
    ("Dry kT nan", lambda: jaxrod.Dry(kT=nan), ValueError, "kT", r"Dry: every component of kT must be non-negative and finite, in \[0, inf\); got nan"),
    ("Dry kT inf", lambda: jaxrod.Dry(kT=inf), ValueError, "kT", r"Dry: every component of kT must be non-negative and finite, in \[0, inf\); got inf"),
    ("Dry kT complex", lambda: jaxrod.Dry(kT=1j), TypeError, "kT", r"Dry: kT must be real; got the complex value 1j"),
    ("Dry kT str", lambda: jaxrod.Dry(kT="x"), TypeError, "kT", r"Dry: kT must be an array of real numbers; got 'x'"),
    ("Dry kT vector", lambda: jaxrod.Dry(kT=[1.0, 2.0]), ValueError, "kT", r"Dry: kT must be a non-negative scalar; got \[1\.0, 2\.0\] \(shape \(2,\)\)"),
    ("Stokes kT negative", lambda: jaxrod.Stokes(GRID, 1.0, kT=-1.0), ValueError, "kT", r"Stokes: every component of kT must be non-negative and finite, in \[0, inf\); got -1\.0"),
    ("Stokes kT nan", lambda: jaxrod.Stokes(GRID, 1.0, kT=nan), ValueError, "kT", r"Stokes: every component of kT must be non-negative and finite, in \[0, inf\); got nan"),
    ("Stokes kT inf", lambda: jaxrod.Stokes(GRID, 1.0, kT=inf), ValueError, "kT", r"Stokes: every component of kT must be non-negative and finite, in \[0, inf\); got inf"),
    ("Stokes kT complex", lambda: jaxrod.Stokes(GRID, 1.0, kT=1j), TypeError, "kT", r"Stokes: kT must be real; got the complex value 1j"),
    ("Stokes kT str", lambda: jaxrod.Stokes(GRID, 1.0, kT="x"), TypeError, "kT", r"Stokes: kT must be an array of real numbers; got 'x'"),
    ("NavierStokes kT 1", lambda: jaxrod.NavierStokes(GRID, 1.0, 1.0, kT=1.0), ValueError, "kT", r"NavierStokes: kT must be 0: fluctuating hydrodynamics with inertia is not implemented; got kT = 1\.0\. Thermal rods run in Stokes\(grid, mu, kT=\.\.\.\)"),
    ("NavierStokes kT negative", lambda: jaxrod.NavierStokes(GRID, 1.0, 1.0, kT=-1.0), ValueError, "kT", r"NavierStokes: every component of kT must be non-negative and finite, in \[0, inf\); got -1\.0"),
    # the random key: a typed JAX key (or a legacy uint32 PRNGKey of shape (2,))
    ("solve key int seed", lambda: jaxrod.solve(_HOT, 0.01, 0.001, key=0), TypeError, "key", rf"solve: {_KEY_HINT} \(the noise of a thermal run; the same key gives the same run\); got 0 \(an integer seed: pass key=jax\.random\.key\(0\)\)\.$"),
    ("solve key float array", lambda: jaxrod.solve(_HOT, 0.01, 0.001, key=np.zeros(2)), TypeError, "key", rf"solve: {_KEY_HINT} .*; got \[0\.0, 0\.0\]\.$"),
    ("solve key uint32 (3,)", lambda: jaxrod.solve(_HOT, 0.01, 0.001, key=np.zeros(3, np.uint32)), TypeError, "key", rf"solve: {_KEY_HINT} .*; got \[0, 0, 0\], a uint32 array of shape \(3,\) \(a legacy PRNGKey has shape \(\.\.\., 2\)\)\.$"),
    ("simulate key int seed", lambda: jaxrod.simulate(_HOT, 0.01, 0.001, key=0, progress=False), TypeError, "key", rf"simulate: {_KEY_HINT} .*; got 0 \(an integer seed: pass key=jax\.random\.key\(0\)\)\.$"),
    ("ensemble key int seed", lambda: jaxrod.ensemble(_HOT, {"a3": [0.8, 0.9]}, 0.01, 0.001, key=0), TypeError, "key", rf"ensemble: {_KEY_HINT} .*, or 2 keys jax\.random\.split\(key, 2\), one per member; got 0 \(an integer seed: pass key=jax\.random\.key\(0\)\)\.$"),
    # kT > 0 without a key
    ("solve kT > 0 no key", lambda: jaxrod.solve(_HOT, 0.01, 0.001), ValueError, "key", r"solve: the scene's fluid Dry is at temperature kT = 0\.01 > 0: pass key=jax\.random\.key\(seed\)"),
    ("solve Stokes kT > 0 no key", lambda: jaxrod.solve(_HOT_STOKES, 0.01, 0.001), ValueError, "key", r"solve: the scene's fluid Stokes is at temperature kT = 0\.01 > 0: pass key=jax\.random\.key\(seed\)"),
    ("simulate kT > 0 no key", lambda: jaxrod.simulate(_HOT, 0.01, 0.001, progress=False), ValueError, "key", r"simulate: the scene's fluid Dry is at temperature kT = 0\.01 > 0: pass key=jax\.random\.key\(seed\)"),
    ("ensemble kT > 0 no key", lambda: jaxrod.ensemble(_HOT, {"a3": [0.8, 0.9]}, 0.01, 0.001), ValueError, "key", r"ensemble: the scene's fluid Dry is at temperature kT = \[0\.01, 0\.01\] > 0: pass key=jax\.random\.key\(seed\)"),
    ("ensemble batch kT > 0 no key", lambda: jaxrod.ensemble(DRY, {"kT": [0.0, 0.01]}, 0.01, 0.001), ValueError, "key", r"ensemble: the scene's fluid Dry is at temperature kT = \[0\.0, 0\.01\] > 0: pass key=jax\.random\.key\(seed\)"),
    # steppers that take no noise
    ("solve kT > 0 RKC", lambda: jaxrod.solve(_HOT, 0.01, 0.001, stepper=jaxrod.RKC(), key=_KEY), ValueError, "stepper", r"solve: the stepper RKC takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    ("solve kT > 0 Adaptive", lambda: jaxrod.solve(_HOT, 0.01, 0.001, stepper=jaxrod.Adaptive(), key=_KEY), ValueError, "stepper", r"solve: the stepper Adaptive takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    ("simulate kT > 0 RKC", lambda: jaxrod.simulate(_HOT, 0.01, 0.001, stepper=jaxrod.RKC(), key=_KEY, progress=False), ValueError, "stepper", r"simulate: the stepper RKC takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    ("simulate kT > 0 Adaptive", lambda: jaxrod.simulate(_HOT, 0.01, 0.001, stepper=jaxrod.Adaptive(), key=_KEY, progress=False), ValueError, "stepper", r"simulate: the stepper Adaptive takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    ("simulate kT > 0 method rkc", lambda: jaxrod.simulate(_HOT, 0.01, 0.001, method="rkc", key=_KEY, progress=False), ValueError, "stepper", r"simulate: the stepper RKC takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    ("ensemble kT > 0 RKC", lambda: jaxrod.ensemble(_HOT, {"key": _KEYS}, 0.01, 0.001, stepper=jaxrod.RKC()), ValueError, "stepper", r"ensemble: the stepper RKC takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    ("ensemble kT > 0 Adaptive", lambda: jaxrod.ensemble(_HOT, {"key": _KEYS}, 0.01, 0.001, stepper=jaxrod.Adaptive()), ValueError, "stepper", r"ensemble: the stepper Adaptive takes no thermal noise; a scene at kT > 0 needs stepper=jaxrod\.Midpoint\(\)"),
    # ensemble's keys
    ("ensemble batch key and key=", lambda: jaxrod.ensemble(_HOT, {"key": _KEYS}, 0.01, 0.001, key=_KEY), ValueError, "key", r"ensemble: pass the members' keys as batch\['key'\] or as key=, not both; got both\."),
    ("ensemble batch key length", lambda: jaxrod.ensemble(_HOT, {"a3": [0.8, 0.9], "key": jax.random.split(_KEY, 3)}, 0.01, 0.001), ValueError, "key", r"ensemble: batch\['key'\] must be a JAX random key.*, or 2 keys jax\.random\.split\(key, 2\), one per member; got keys of shape \(3,\)\."),
    ("ensemble key= length", lambda: jaxrod.ensemble(_HOT, {"a3": [0.8, 0.9]}, 0.01, 0.001, key=jax.random.split(_KEY, 3)), ValueError, "key", rf"ensemble: {_KEY_HINT} .*, or 2 keys jax\.random\.split\(key, 2\), one per member; got keys of shape \(3,\)\."),
    ("ensemble batch key one key", lambda: jaxrod.ensemble(_HOT, {"key": _KEY}, 0.01, 0.001), ValueError, "key", r"ensemble: batch\['key'\] needs a leading batch axis, jax\.random\.split\(key, B\); got one key\."),
    # fit fits deterministic runs; NavierStokes has no temperature
    ("fit kT > 0", lambda: jaxrod.fit(_HOT, OBS, ["a3"], dt=0.01), ValueError, "kT", r"fit: the scene's kT must be 0 \(fit fits deterministic runs\); got kT = 0\.01\."),
    ("solve NavierStokes key", lambda: jaxrod.solve(_NS, 0.01, 0.001, key=_KEY), ValueError, "key", r"solve: key draws the thermal noise of a scene at temperature kT > 0, but the fluid model NavierStokes has no temperature .*; got a key\. Leave key=None\."),
    ("simulate NavierStokes key", lambda: jaxrod.simulate(_NS, 0.01, 0.001, key=_KEY, progress=False), ValueError, "key", r"simulate: key draws the thermal noise of a scene at temperature kT > 0, but the fluid model NavierStokes has no temperature .*; got a key\."),
    ("ensemble NavierStokes key", lambda: jaxrod.ensemble(_NS, {"mu": [1.0, 2.0]}, 0.01, 0.001, key=_KEY), ValueError, "key", r"ensemble: key draws the thermal noise of a scene at temperature kT > 0, but the fluid model NavierStokes has no temperature .*; got a key\."),
]  # fmt: skip
API_30_DIAG = [
    ("tangent_correlation tr a Rod", lambda: jaxrod.diagnostics.tangent_correlation(ROD), TypeError, "tr", r"tangent_correlation: tr must be a jaxrod\.Trajectory; got a Rod"),
    ("tangent_correlation several rods", lambda: jaxrod.diagnostics.tangent_correlation(TR2), ValueError, "tr", r"tangent_correlation: tr is the trajectory of 2 rods; pass one rod's trajectory, tr\.part\(j\)"),
    ("tangent_correlation max_lag open", lambda: jaxrod.diagnostics.tangent_correlation(_OPEN30, max_lag=8), ValueError, "max_lag", r"tangent_correlation: max_lag \(the largest lag, in links; N = 8 tangents: up to N − 1\) must be an integer in \[0, 7\]; got 8"),
    ("tangent_correlation max_lag ring", lambda: jaxrod.diagnostics.tangent_correlation(_RING30, max_lag=9), ValueError, "max_lag", r"tangent_correlation: max_lag \(the largest lag, in links; a closed rod of N = 16 tangents: up to N // 2\) must be an integer in \[0, 8\]; got 9"),
    ("tangent_correlation max_lag 1.5", lambda: jaxrod.diagnostics.tangent_correlation(_OPEN30, max_lag=1.5), ValueError, "max_lag", r"tangent_correlation: max_lag \(.*\) must be an integer in \[0, 7\]; got 1\.5"),
    ("tangent_correlation skip all", lambda: jaxrod.diagnostics.tangent_correlation(_OPEN30, skip=10), ValueError, "skip", r"tangent_correlation: skip \(the number of initial frames dropped as equilibration\) must be an integer in \[0, 9\]; got 10"),
    ("tangent_correlation use", lambda: jaxrod.diagnostics.tangent_correlation(_OPEN30, use="edges"), ValueError, "use", r"tangent_correlation: use must be one of 'centerline', 'directors'; got 'edges'"),
    ("tangent_correlation few frames", lambda: jaxrod.diagnostics.tangent_correlation(_OPEN30, skip=7), ValueError, "skip", r"tangent_correlation: the standard error needs at least 8 frames after skip \(blocking\) or an ensemble of at least 8 members; tr has 3 frames after skip and 1 member"),
    ("tangent_correlation few members", lambda: jaxrod.diagnostics.tangent_correlation(_ENS30), ValueError, "tr", r"tangent_correlation: the standard error needs at least 8 frames after skip \(blocking\) or an ensemble of at least 8 members; tr has 3 frames after skip and 2 members"),
    ("tangent_correlation zero edge", lambda: jaxrod.diagnostics.tangent_correlation(TR), ValueError, "tr", r"tangent_correlation: tr has an edge of zero length \(or not finite\), edge 0 of frame 0 of member 0"),
    ("persistence_length no lag", lambda: jaxrod.diagnostics.persistence_length(_NOISE30), ValueError, "tr", r"persistence_length: C\(Δs\) = \S+ is not above 5 standard errors \(\S+\): no lag to fit; tr needs more frames or members"),
    ("persistence_length max_lag 0", lambda: jaxrod.diagnostics.persistence_length(_OPEN30, max_lag=0), ValueError, "max_lag", r"persistence_length: max_lag must be ≥ 1 to fit \(lag 0 is C = 1\); got 0"),
    ("writhe_distribution open rod", lambda: jaxrod.diagnostics.writhe_distribution(_OPEN30), ValueError, "tr", r"writhe_distribution: tr must be a closed rod's trajectory \(writhe and twist of a ring\); got an open rod"),
    ("twist_distribution bins 0", lambda: jaxrod.diagnostics.twist_distribution(_RING30, bins=0), ValueError, "bins", r"twist_distribution: bins must be an integer ≥ 1; got 0"),
    ("writhe_distribution bins str", lambda: jaxrod.diagnostics.writhe_distribution(_RING30, bins="8"), TypeError, "bins", r"writhe_distribution: bins must be an integer ≥ 1; got '8'"),
    ("mean_square_displacement lags too long", lambda: jaxrod.diagnostics.mean_square_displacement(_RING30, lags=[1, 5]), ValueError, "lags", r"mean_square_displacement: lags must be distinct integers in \[1, 2\] \(frame lags, leaving 8 time origins for blocking, of 10 frames after skip\); got \[1, 5\]"),
    ("mean_square_displacement lags 1.5", lambda: jaxrod.diagnostics.mean_square_displacement(_RING30, lags=[1.5]), ValueError, "lags", r"mean_square_displacement: lags must be distinct integers in \[1, 2\] .*; got \[1\.5\]"),
    ("mean_square_displacement lags repeated", lambda: jaxrod.diagnostics.mean_square_displacement(_RING30, lags=[1, 1]), ValueError, "lags", r"mean_square_displacement: lags must be distinct integers in \[1, 2\] .*; got \[1, 1\]"),
    ("mean_square_displacement lags str", lambda: jaxrod.diagnostics.mean_square_displacement(_RING30, lags=["1"]), TypeError, "lags", r"mean_square_displacement: lags must be distinct integers in \[1, 2\] .*; got \['1'\]"),
    ("mean_square_displacement of", lambda: jaxrod.diagnostics.mean_square_displacement(_RING30, of="center"), ValueError, "of", r"mean_square_displacement: of must be one of 'centroid', 'points'; got 'center'"),
    ("mean_square_displacement uneven frames", lambda: jaxrod.diagnostics.mean_square_displacement(_UNEVEN30), ValueError, "tr", r"mean_square_displacement: tr's frames must be equally spaced in time \(t\[k\+1\] − t\[k\] the same for every k\); got spacings from 1 to 2"),
    ("mean_square_displacement few frames", lambda: jaxrod.diagnostics.mean_square_displacement(_RING30, skip=2), ValueError, "skip", r"mean_square_displacement: a time lag with a standard error needs at least 9 frames after skip \(8 time origins for blocking\) or an ensemble of at least 8 members of 2 frames; tr has 8 frames after skip and 1 member"),
    ("diffusion_coefficient skip negative", lambda: jaxrod.diagnostics.diffusion_coefficient(_RING30, skip=-1), ValueError, "skip", r"diffusion_coefficient: skip \(the number of initial frames dropped as equilibration\) must be an integer in \[0, 9\]; got -1"),
    ("rotation_angle_series axis zero", lambda: jaxrod.diagnostics.rotation_angle_series(_RING30, [0, 0, 0]), ValueError, "axis", r"rotation_angle_series: axis must be a finite 3-vector of nonzero length \(the fixed axis of rotation\); got \[0, 0, 0\]"),
    ("rotation_angle_series axis 2-vector", lambda: jaxrod.diagnostics.rotation_angle_series(_RING30, [0, 1]), ValueError, "axis", r"rotation_angle_series: axis must be a finite 3-vector of nonzero length \(the fixed axis of rotation\); got \[0, 1\]"),
    ("rotation_angle_series axis nan", lambda: jaxrod.diagnostics.rotation_angle_series(_RING30, [0, nan, 1]), ValueError, "axis", r"rotation_angle_series: axis must be a finite 3-vector of nonzero length \(the fixed axis of rotation\); got \[0, nan, 1\]"),
    ("rotation_angle_series axis str", lambda: jaxrod.diagnostics.rotation_angle_series(_RING30, "z"), TypeError, "axis", r"rotation_angle_series: axis must be an array of real numbers; got 'z'"),
    ("rotational_msd axis along the rod", lambda: jaxrod.diagnostics.rotational_msd(_OPEN30, [0, 0, 1.0]), ValueError, "axis", r"rotational_msd: at frame 0 of member 0, the direction from the centroid to point 0 is parallel to axis = \[0\.0, 0\.0, 1\.0\]: its angle about axis is undefined"),
    ("rotational_diffusion_coefficient few frames", lambda: jaxrod.diagnostics.rotational_diffusion_coefficient(_ENS30, [1.0, 0.0, 0.0]), ValueError, "tr", r"rotational_diffusion_coefficient: a time lag with a standard error needs at least 9 frames after skip .*; tr has 3 frames after skip and 2 members"),
    ("twist_angle_variance measure", lambda: jaxrod.diagnostics.twist_angle_variance(_OPEN30, measure="geometric"), ValueError, "measure", r"twist_angle_variance: measure must be one of 'transport', 'strain'; got 'geometric'"),
    ("twist_angle_variance max_lag ring", lambda: jaxrod.diagnostics.twist_angle_variance(_RING30, max_lag=9), ValueError, "max_lag", r"twist_angle_variance: max_lag \(the largest lag, in links; a closed rod of N = 16 triads: up to N // 2\) must be an integer in \[0, 8\]; got 9"),
    ("twist_angle_variance max_lag open", lambda: jaxrod.diagnostics.twist_angle_variance(_OPEN30, max_lag=8), ValueError, "max_lag", r"twist_angle_variance: max_lag \(the largest lag, in links; N = 8 triads: up to N − 1\) must be an integer in \[0, 7\]; got 8"),
    ("standard_error few samples", lambda: jaxrod.diagnostics.standard_error(np.ones(5)), ValueError, "series", r"standard_error: series must have at least 8 samples along axis 0; got 5"),
    ("standard_error nan", lambda: jaxrod.diagnostics.standard_error([1.0] * 8 + [nan]), ValueError, "series", r"standard_error: every component of series must be finite; got .* \(first at index \(8,\)\)"),
    ("standard_error str", lambda: jaxrod.diagnostics.standard_error("abc"), TypeError, "series", r"standard_error: series must be an array of real numbers; got 'abc'"),
    ("standard_error scalar", lambda: jaxrod.diagnostics.standard_error(1.0), ValueError, "series", r"standard_error: series must have at least one axis of samples; got a scalar"),
    ("standard_error axis", lambda: jaxrod.diagnostics.standard_error(np.ones((8, 2)), axis=2), ValueError, "axis", r"standard_error: axis must be an integer in \[-2, 1\]; got 2"),
]  # fmt: skip


def _frames30(rod, T=10, t=None):
    """A trajectory of T copies of `rod` (frames 0.1 apart, or at the times `t`)."""
    z = np.zeros(T)
    X, D = (np.repeat(np.asarray(a)[None], T, 0) for a in (rod.X, rod.D))
    t = np.arange(T) * 0.1 if t is None else np.asarray(t, float)
    return jaxrod.Trajectory(t=t, X=X, D=D, energy=z, kinetic_energy=z, step=np.arange(T), ds=rod.ds, closed=rod.closed)  # fmt: skip


_OPEN30 = _frames30(jaxrod.straight(8, 0.8))  # 10 frames of an open rod of 8 triads
_RING30 = _frames30(ROD)  # 10 frames of a ring of 16 triads
_UNEVEN30 = _frames30(ROD, 10, [0, 1, 2, 3, 4, 5, 6, 7, 8, 10])
_ENS30 = jax.tree.map(lambda x: np.stack([np.asarray(x)] * 2), _frames30(jaxrod.straight(8, 0.8), 3))
_NOISE30 = jaxrod.Trajectory(  # 10 random walks of 8 steps: C(Δs) ≈ 0 within its noise
    t=np.arange(10.0), X=np.cumsum(np.random.default_rng(0).standard_normal((10, 9, 3)), 1), D=np.broadcast_to(np.eye(3), (10, 8, 3, 3)),
    energy=np.zeros(10), kinetic_energy=np.zeros(10), step=np.arange(10), ds=1.0, closed=False,
)  # fmt: skip

API += API_30 + API_30_DIAG

# issue 31: performance at scale (contact lists, devices, adaptive)
API_31 = [
    ("Stokes devices int", lambda: jaxrod.Stokes(GRID, 1.0, devices=2), TypeError, "devices", r"Stokes: devices must be None, a sequence of jax\.Device \(e\.g\. jax\.devices\(\)\) or a jax\.sharding\.Mesh; got int 2"),
    ("NavierStokes devices one device", lambda: jaxrod.NavierStokes(GRID, 1.0, 1.0, devices=jax.devices()[0]), TypeError, "devices", r"NavierStokes: devices must be None, a sequence of jax\.Device .*; got \w+ .* Pass a list: devices=\[device\]"),
    ("Stokes devices not a device", lambda: jaxrod.Stokes(GRID, 1.0, devices=["cpu"]), TypeError, "devices", r"Stokes: devices must be a sequence of jax\.Device \(e\.g\. jax\.devices\(\)\); got an element 'cpu' of type str"),
    ("Stokes devices empty", lambda: jaxrod.Stokes(GRID, 1.0, devices=[]), ValueError, "devices", r"Stokes: devices must hold at least one jax\.Device; got an empty list"),
    ("NavierStokes devices twice", lambda: jaxrod.NavierStokes(GRID, 1.0, 1.0, devices=jax.devices()[:1] * 2), ValueError, "devices", r"NavierStokes: devices must be distinct; got .* \(a device given twice\)"),
    ("stokes_solve devices str", lambda: jaxrod.stokes_solve(GRID, jnp.zeros((3, 8, 8, 8)), 1.0, devices="gpu"), TypeError, "devices", r"stokes_solve: devices must be None, a sequence of jax\.Device \(e\.g\. jax\.devices\(\)\) or a jax\.sharding\.Mesh; got str 'gpu'"),
    ("navier_stokes_step devices int", lambda: jaxrod.navier_stokes_step(GRID, jnp.zeros((3, 8, 8, 8)), 1.0, 1.0, 0.1, devices=8), TypeError, "devices", r"navier_stokes_step: devices must be None, a sequence of jax\.Device .*; got int 8"),
    ("Contact skin negative", lambda: jaxrod.Contact(0.3, skin=-0.1), ValueError, "skin", r"Contact: skin must be a finite length ≥ 0; got -0\.1"),
    ("Contact skin nan", lambda: jaxrod.Contact(0.3, skin=nan), ValueError, "skin", r"Contact: skin must be a finite length ≥ 0; got nan"),
    ("Contact skin str", lambda: jaxrod.Contact(0.3, skin="0.1"), TypeError, "skin", r"Contact: skin must be an array of real numbers; got '0\.1'"),
    ("Contact skin vector", lambda: jaxrod.Contact(0.3, skin=[0.1, 0.2]), ValueError, "skin", r"Contact: skin must be a scalar length ≥ 0; got shape \(2,\)"),
    ("Contact quadrature zero", lambda: jaxrod.Contact(0.3, quadrature=0), ValueError, "quadrature", r"Contact: quadrature must be an integer in \[1, 16\]; got 0"),
    ("Contact quadrature beyond the largest", lambda: jaxrod.Contact(0.3, quadrature=17), ValueError, "quadrature", r"Contact: quadrature must be an integer in \[1, 16\]; got 17"),
    ("Contact quadrature fractional", lambda: jaxrod.Contact(0.3, quadrature=2.5), ValueError, "quadrature", r"Contact: quadrature must be an integer in \[1, 16\]; got 2\.5"),
    ("Contact quadrature a string", lambda: jaxrod.Contact(0.3, quadrature="2"), TypeError, "quadrature", r"Contact: quadrature must be an integer in \[1, 16\]; got '2'"),
]  # fmt: skip

API += API_31

TRACKS_FILE = FILES / "tracks.csv"  # one frame of two tracked points (jaxrod.io.load_observations)
TRACKS_FILE.write_text("t,point,x,y\n0.0,0,0.0,0.0\n0.0,1,1.0,0.0\n")
(FILES / "folder.csv").mkdir()
_OBS32 = jaxrod.Observations([0.0], np.zeros((1, 2, 2)), project="xy")
_TR32 = jaxrod.Trajectory(
    t=np.array([0.0, 0.1]),
    X=np.zeros((2, 4, 3)),
    D=np.tile(np.eye(3), (2, 4, 1, 1)),
    energy=np.zeros(2),
    kinetic_energy=np.zeros(2),
    step=np.array([0, 1]),
    ds=np.asarray(1.0),
)

API_32 = [
    # tracked centerlines in files: jaxrod.io.load_observations, save_observations
    ("load_observations path int", lambda: jaxrod.io.load_observations(3), TypeError, "path", r"load_observations: path must be a str or os\.PathLike; got 3\.$"),
    ("load_observations path suffix", lambda: jaxrod.io.load_observations("tracks.txt"), ValueError, "path", r"load_observations: path tracks\.txt must end in \.csv or \.npz \(the formats of tracked centerlines\); got '\.txt'\.$"),
    ("load_observations missing file", lambda: jaxrod.io.load_observations("/nonexistent.csv"), FileNotFoundError, "path", r"load_observations: no such file at path /nonexistent\.csv\.$"),
    ("load_observations a folder", lambda: jaxrod.io.load_observations(FILES / "folder.csv"), IsADirectoryError, "path", r"load_observations: path \S*folder\.csv is a directory, not a CSV or NPZ file\.$"),
    ("load_observations project name", lambda: jaxrod.io.load_observations(TRACKS_FILE, project="xz"), ValueError, "project", r"load_observations: project must be None \(3-D points\), one of \['xy'\] or a \(2, 3\) projection matrix; got 'xz'\.$"),
    ("load_observations project shape", lambda: jaxrod.io.load_observations(TRACKS_FILE, project=np.eye(3)), ValueError, "project", r"load_observations: project must be None, 'xy' or a \(2, 3\) projection matrix of rank 2 \(its rows the image axes in lab coordinates\); got \[\[1\.0"),
    ("load_observations frame", lambda: jaxrod.io.load_observations(TRACKS_FILE, frame="lab"), ValueError, "frame", r"load_observations: frame must be one of 'box', 'rigid'; got 'lab'\.$"),
    ("load_observations t0 str", lambda: jaxrod.io.load_observations(TRACKS_FILE, t0="0"), TypeError, "t0", r"load_observations: t0 must be a real number; got str '0'\.$"),
    ("load_observations t0 nan", lambda: jaxrod.io.load_observations(TRACKS_FILE, t0=nan), ValueError, "t0", r"load_observations: t0 must be finite; got nan\.$"),
    ("load_observations t0 after the first frame", lambda: jaxrod.io.load_observations(TRACKS_FILE, t0=1.0), ValueError, "t0", r"load_observations: path \S*tracks\.csv: t0 \(the lab time of the simulation's t = 0\) must be ≤ the first observation t\[0\] = 0; got t0 = 1\.$"),
    ("load_observations match", lambda: jaxrod.io.load_observations(TRACKS_FILE, match="nearest"), ValueError, "match", r"load_observations: match must be None, 'points' or 'arclength'; got 'nearest'\.$"),
    ("load_observations points 1", lambda: jaxrod.io.load_observations(TRACKS_FILE, match="arclength", points=1), ValueError, "points", r"load_observations: points must be an integer ≥ 2; got 1\.$"),
    ("load_observations points str", lambda: jaxrod.io.load_observations(TRACKS_FILE, match="arclength", points="30"), TypeError, "points", r"load_observations: points must be an integer ≥ 2; got '30'\.$"),
    ("load_observations points without match", lambda: jaxrod.io.load_observations(TRACKS_FILE, points=30), ValueError, "points", r"load_observations: points \(the count to resample to\) needs match='arclength'; got points=30 with match=None\.$"),
    ("load_observations rod negative", lambda: jaxrod.io.load_observations(TRACKS_FILE, rod=-1), ValueError, "rod", r"load_observations: rod must be an integer ≥ 0; got -1\.$"),
    ("load_observations rod not in the file", lambda: jaxrod.io.load_observations(TRACKS_FILE, rod=1), ValueError, "rod", r"load_observations: path \S*tracks\.csv: rod 1 is not in the file: it holds one rod \(no rod ids\); give rod=None or 0\.$"),
    ("load_observations closed str", lambda: jaxrod.io.load_observations(TRACKS_FILE, closed="yes"), TypeError, "closed", r"load_observations: closed must be True or False, or a tuple of them \(one per rod\); got 'yes'\.$"),
    ("load_observations closed per rod", lambda: jaxrod.io.load_observations(TRACKS_FILE, closed=(True, False)), ValueError, "closed", r"load_observations: closed must be a bool or one per rod \(path \S*tracks\.csv holds 1 rod\); got 2 values\.$"),
    ("save_observations a dict", lambda: jaxrod.io.save_observations(FILES / "obs.csv", {"t": [0.0]}), TypeError, "observations", r"save_observations: observations must be a jaxrod\.Observations or a jaxrod\.Trajectory; got dict \{'t': \[0\.0\]\}\.$"),
    ("save_observations path suffix", lambda: jaxrod.io.save_observations(FILES / "obs.txt", _OBS32), ValueError, "path", r"save_observations: path \S*obs\.txt must end in \.csv or \.npz"),
    ("save_observations overwrite str", lambda: jaxrod.io.save_observations(FILES / "obs.csv", _OBS32, overwrite="yes"), TypeError, "overwrite", r"save_observations: overwrite must be True or False; got 'yes'\.$"),
    ("save_observations existing file", lambda: jaxrod.io.save_observations(TRACKS_FILE, _OBS32), FileExistsError, "path", r"save_observations: a file exists at path \S*tracks\.csv; pass overwrite=True to replace it\.$"),
    ("save_observations no folder", lambda: jaxrod.io.save_observations(FILES / "nowhere" / "obs.csv", _OBS32), FileNotFoundError, "path", r"save_observations: the folder of path \S*obs\.csv does not exist\.$"),
    # observations as a microscope gives them: jaxrod.Observations, jaxrod.observe
    ("Observations project shape", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 2)), project=np.eye(3)), ValueError, "project", r"Observations: project must be None, 'xy' or a \(2, 3\) projection matrix of rank 2 \(its rows the image axes in lab coordinates\); got \[\[1\.0, 0\.0, 0\.0\]"),
    ("Observations project rank 1", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 2)), project=[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), ValueError, "project", r"Observations: project must be None, 'xy' or a \(2, 3\) projection matrix of rank 2 .*; got \[\[1\.0, 0\.0, 0\.0\], \[2\.0, 0\.0, 0\.0\]\]\.$"),
    ("Observations project name", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 2)), project="xz"), ValueError, "project", r"Observations: project must be None \(3-D points\), one of \['xy'\] or a \(2, 3\) projection matrix; got 'xz'\.$"),
    ("Observations project str matrix", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 2)), project=[["a", "b", "c"], ["d", "e", "f"]]), TypeError, "project", r"Observations: project must be an array of real numbers; got \[\['a', 'b', 'c'\]"),
    ("Observations X 2-D without project", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 2))), ValueError, "X", r"Observations: X must hold 3-D points \(T, Mo, 3\) for T = 2 times; got shape \(2, 16, 2\)\.$"),
    ("Observations X 3-D with project", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), project="xy"), ValueError, "X", r"Observations: X must hold projected points \(T, Mo, 2\) \(project='xy'\) for T = 2 times; got shape \(2, 16, 3\)\.$"),
    ("Observations X frames vs t", lambda: jaxrod.Observations([0.0, 0.01, 0.02], np.zeros((2, 16, 3))), ValueError, "X", r"Observations: X must hold 3-D points \(T, Mo, 3\) for T = 3 times; got shape \(2, 16, 3\)\.$"),
    ("Observations X nan", lambda: jaxrod.Observations([0.0, 0.01], np.full((2, 16, 3), nan)), ValueError, "X", r"Observations: X must be finite; frame 0 point 0 holds NaN or Inf\.$"),
    ("Observations t not increasing", lambda: jaxrod.Observations([0.0, 0.02, 0.01], np.zeros((3, 16, 3))), ValueError, "t", r"Observations: t must be strictly increasing; got t\[1\] = 0\.02 and t\[2\] = 0\.01\.$"),
    ("Observations t repeated", lambda: jaxrod.Observations([0.0, 0.0], np.zeros((2, 16, 3))), ValueError, "t", r"Observations: t must be strictly increasing; got t\[0\] = 0\.0 and t\[1\] = 0\.0\.$"),
    ("Observations t 2-D", lambda: jaxrod.Observations([[0.0, 0.01]], np.zeros((2, 16, 3))), ValueError, "t", r"Observations: t must be a \(T,\) array of T ≥ 1 times; got shape \(1, 2\)\.$"),
    ("Observations t0 after the first observation", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), t0=0.005), ValueError, "t0", r"Observations: t0 \(the lab time of the simulation's t = 0\) must be ≤ the first observation t\[0\] = 0; got t0 = 0\.005\.$"),
    ("Observations t0 str", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), t0="0"), TypeError, "t0", r"Observations: t0 must be a real number; got str '0'\.$"),
    ("Observations t0_range not holding t0", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), t0=-0.1, t0_range=(-0.05, 0.0)), ValueError, "t0_range", r"Observations: t0_range = \(-0\.05, 0\) must hold t0 = -0\.1 and end at or before the first observation t\[0\] = 0 \(lo ≤ t0 ≤ hi ≤ t\[0\]\)\.$"),
    ("Observations t0_range past the first observation", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), t0=-0.1, t0_range=(-0.2, 0.005)), ValueError, "t0_range", r"Observations: t0_range = \(-0\.2, 0\.005\) must hold t0 = -0\.1 and end at or before the first observation t\[0\] = 0 "),
    ("Observations t0_range not a pair", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), t0=-0.1, t0_range=0.1), ValueError, "t0_range", r"Observations: t0_range must be a pair \(lo, hi\); got 0\.1\.$"),
    ("Observations D with a projection", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 2)), D=np.zeros((2, 16, 3, 3)), project="xy"), ValueError, "D", r"Observations: D \(observed triads\) is accepted only for 3-D points in the box frame \(project=None, frame='box'\); got project='xy', frame='box'\.$"),
    ("Observations D in a lab frame", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), D=np.zeros((2, 16, 3, 3)), frame="rigid"), ValueError, "D", r"Observations: D \(observed triads\) is accepted only for 3-D points in the box frame .*; got project=None, frame='rigid'\.$"),
    ("Observations frame unknown", lambda: jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3)), frame="lab"), ValueError, "frame", r"Observations: frame must be one of 'box', 'rigid'; got 'lab'\.$"),
    ("observe project name", lambda: jaxrod.observe(TR, project="xz"), ValueError, "project", r"observe: project must be None \(3-D points\), one of \['xy'\] or a \(2, 3\) projection matrix; got 'xz'\.$"),
    ("observe noise negative", lambda: jaxrod.observe(TR, noise=-1.0), ValueError, "noise", r"observe: noise must be non-negative and finite; got -1\.0\.$"),
    ("observe points 1", lambda: jaxrod.observe(TR, points=1), ValueError, "points", r"observe: points must be an integer ≥ 2; got 1\.$"),
    # fit of Observations: the lab frame, t0, the initial state, the robust loss
    ("fit lab frame of box-frame data", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3))), ["a1", "frame.rotation"], dt=0.001), ValueError, "frame", r"fit: params names 'frame\.rotation', the lab frame, which needs observed frame='rigid' \(jaxrod\.Observations\(\.\.\., frame='rigid'\)\); got frame='box'\.$"),
    ("fit lab frame of a plain mapping", lambda: jaxrod.fit(DRY, OBS, ["a1", "frame.rotation"], dt=0.001), ValueError, "frame", r"fit: params names 'frame\.rotation', the lab frame, which needs observed frame='rigid'"),
    ("fit initial depth of a plain mapping", lambda: jaxrod.fit(DRY, OBS, ["a1", "initial.depth"], dt=0.001), ValueError, "initial", r"fit: params names 'initial\.depth', which needs initial=jaxrod\.InitialState\(\.\.\.\)\.$"),
    ("InitialState lk float", lambda: jaxrod.InitialState(lk=1.5), TypeError, "lk", r"InitialState: lk must be an integer \(the linking number\), 'scan' or 'fit'; got 1\.5\.$"),
    ("observe t0 str", lambda: jaxrod.observe(_TR32, t0="1"), TypeError, "t0", r"observe: t0 must be a real number; got str '1'\.$"),
    ("observe rotation shape", lambda: jaxrod.observe(_TR32, rotation=[1.0, 2.0]), ValueError, "rotation", r"observe: rotation must be a finite rotation vector \(3,\) or a rotation matrix \(3, 3\)"),
    ("observe rotation scaled", lambda: jaxrod.observe(_TR32, rotation=2 * np.eye(3)), ValueError, "rotation", r"observe: rotation must be a finite rotation vector \(3,\) or a rotation matrix \(3, 3\) \(orthonormal, det \+1\)"),
    ("observe translation shape", lambda: jaxrod.observe(_TR32, translation=[1.0, 2.0]), ValueError, "translation", r"observe: translation must be a finite vector \(3,\); got \[1\.0, 2\.0\]\.$"),
    ("observe frames out of range", lambda: jaxrod.observe(_TR32, frames=[99]), ValueError, "frames", r"observe: frames must pick frames of the 2 saved"),
    ("observe trajectory dict", lambda: jaxrod.observe({"t": [0.0]}), TypeError, "trajectory", r"observe: trajectory must be a jaxrod\.Trajectory; got dict"),
    ("fit t0 with initial", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3))), ["a1", "t0"], dt=0.001, initial=jaxrod.InitialState()), ValueError, "t0", r"fit: params must not hold 't0' with initial=: the first observed frame is the initial state, at the simulation's t = 0\.$"),
    ("fit initial.depth without initial", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3))), ["a1", "initial.depth"], dt=0.001), ValueError, "initial.depth", r"fit: params names 'initial\.depth', which needs initial=jaxrod\.InitialState\(\.\.\.\)\.$"),
    ("fit initial.twist without initial", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3))), ["a1", "initial.twist"], dt=0.001), ValueError, "initial.twist", r"fit: params names 'initial\.twist', which needs initial=jaxrod\.InitialState\(\.\.\.\)\.$"),
    ("fit initial not an InitialState", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3))), ["a1"], dt=0.001, initial=3), TypeError, "initial", r"fit: initial must be a jaxrod\.InitialState; got int 3\.$"),
    ("fit depth of 3-D data", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01], np.zeros((2, 16, 3))), ["a1"], dt=0.001, initial=jaxrod.InitialState(depth=2)), ValueError, "depth", r"fit: InitialState\(depth=2\) lifts projected data out of the imaging plane; the observed points are 3-D \(project=None\): use depth=0\.$"),
    ("fit observed unknown key", lambda: jaxrod.fit(DRY, {"t": [0.0, 0.01], "X": np.zeros((2, 16, 3)), "t0": 0.0, "proj": "xy"}, ["a1"], dt=0.001), ValueError, "observed", r"fit: observed has unknown keys \['proj'\]; accepted: \['t', 'X', 'D', 'step', 'project', 'frame', 't0', 't0_range'\]\.$"),
    ("fit loss l1", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, loss="l1"), ValueError, "loss", r"fit: loss must be one of 'squares', 'huber'; got 'l1'\.$"),
    ("fit huber_scale negative", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, loss="huber", huber_scale=-1), ValueError, "huber_scale", r"fit: huber_scale must be positive and finite; got -1\.$"),
    ("fit huber_scale nan", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, loss="huber", huber_scale=nan), ValueError, "huber_scale", r"fit: huber_scale must be positive and finite; got nan\.$"),
    ("fit huber_scale str", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, loss="huber", huber_scale="0.1"), TypeError, "huber_scale", r"fit: huber_scale must be a real number; got str '0\.1'\.$"),
    ("fit huber_scale without huber", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, huber_scale=0.1), ValueError, "huber_scale", r"fit: huber_scale is the scale of loss='huber'; got huber_scale = 0\.1 with loss='squares'\.$"),
    ("fit huber without huber_scale", lambda: jaxrod.fit(DRY, OBS, ["a1"], dt=0.001, loss="huber"), ValueError, "huber_scale", r"fit: loss='huber' needs huber_scale, the distance \(length units\) beyond which a point's residual counts linearly, .*; got None\.$"),
    ("InitialState depth negative", lambda: jaxrod.InitialState(depth=-1), ValueError, "depth", r"InitialState: depth must be an integer ≥ 0; got -1\.$"),
    ("InitialState lk unknown", lambda: jaxrod.InitialState(lk="guess"), ValueError, "lk", r"InitialState: lk must be one of 'scan', 'fit'; got 'guess'\.$"),
    ("build_rod lk missing", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.eye(3), True, 8), ValueError, "lk", r"build_rod: lk \(the linking number\) is needed for a closed rod; got None"),
    ("build_rod lk open", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.eye(3), False, 8, lk=1.0), ValueError, "lk", r"build_rod: lk applies to closed rods only"),
    ("build_rod dense shape", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.zeros((8, 2)), True, 8, lk=1.0), ValueError, "dense", r"build_rod: dense must be \(N, 3\) points \(3-D data, P=None\), N ≥ 3; got shape \(8, 2\)"),
    ("build_rod depth no P", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.eye(3), True, 8, depth=[0.1], lk=1.0), ValueError, "depth", r"build_rod: depth applies to projected data only \(give P\); got P=None"),
    ("build_rod P shape", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.zeros((8, 2)), True, 8, P=np.eye(3), lk=1.0), ValueError, "P", r"build_rod: P must be a \(2, 3\) projection matrix of rank 2"),
    ("build_rod nodes", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.eye(3), True, 2, lk=1.0), ValueError, "nodes", r"build_rod: nodes must be an integer ≥ 3; got 2"),
    ("build_rod twist matrix", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).build_rod(np.eye(3), True, 8, twist=np.zeros((2, 2)), lk=1.0), ValueError, "twist", r"build_rod: twist must be a vector of coefficients \(k,\); got shape \(2, 2\)"),
    ("smooth_frame modes", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).smooth_frame(np.random.default_rng(0).normal(size=(6, 3)), True, modes=3), ValueError, "modes", r"smooth_frame: modes = 3 is too many for Mo = 6 points \(3 harmonics need 1 \+ 2·modes = 7\)"),
    ("smooth_frame x shape", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).smooth_frame(np.zeros((6, 4)), True), ValueError, "x", r"smooth_frame: x must be one frame of points \(Mo, 2\) or \(Mo, 3\); got shape \(6, 4\)"),
    ("depth_guess length", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).depth_guess(np.zeros((8, 2)), "xy", True, -1.0, 2), ValueError, "length", r"depth_guess: length must be positive and finite; got -1\.0"),
    ("triads lk missing", lambda: __import__("jaxrod.inverse.initial", fromlist=["x"]).triads(np.eye(3), True), ValueError, "lk", r"triads: lk \(the linking number\) is needed for a closed rod; got None"),
    # multiple shooting: InitialState(segments=, warmup=)
    ("InitialState segments 0", lambda: jaxrod.InitialState(segments=0), ValueError, "segments", r"InitialState: segments must be an integer ≥ 1; got 0\.$"),
    ("InitialState segments float", lambda: jaxrod.InitialState(segments=1.5), ValueError, "segments", r"InitialState: segments must be an integer ≥ 1; got 1\.5\.$"),
    ("InitialState warmup negative", lambda: jaxrod.InitialState(warmup=-1), ValueError, "warmup", r"InitialState: warmup must be an integer ≥ 0; got -1\.$"),
    ("fit segments not dividing", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01, 0.02, 0.03], np.tile(np.asarray(ROD.X), (4, 1, 1))), ["a1"], dt=0.001, initial=jaxrod.InitialState(lk=1, segments=2)), ValueError, "segments", r"fit: InitialState\(segments=2\) cuts the 3 observed frames after the first into 2 segments of equally many frames; 3 is not a multiple of 2\. Choose segments among the divisors of 3, or drop frames\.$"),
    ("fit segments uneven times", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01, 0.02, 0.04, 0.05], np.tile(np.asarray(ROD.X), (5, 1, 1))), ["a1"], dt=0.001, initial=jaxrod.InitialState(lk=1, segments=2)), ValueError, "segments", r"fit: InitialState\(segments=2\) runs its segments side by side, so their frames must lie at the same times after each segment's start; segment 1 \(from t = 0\.02\) has \[0\.02, 0\.03\] against the first's \[0\.01, 0\.02\]\. Use evenly spaced frames\.$"),
    ("fit segments match", lambda: jaxrod.fit(DRY, jaxrod.Observations([0.0, 0.01, 0.02], np.tile(np.asarray(ROD.X), (3, 1, 1))), ["a1"], dt=0.001, match="points", initial=jaxrod.InitialState(lk=1, segments=2)), ValueError, "match", r"fit: InitialState\(segments=2\) compares each segment's points with the nearest points of its own simulated centerline; match must be 'nearest' \(or None\); got match='points'\.$"),
]  # fmt: skip
API += API_32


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
    ("out under a file", ["run", "relax", "--out", __file__ + "/a.h5"], "--out", r"jaxrod run: --out \S*/test_bad_inputs\.py/a\.h5: \S*/test_bad_inputs\.py is a file, not a directory"),
    ("out empty", ["run", "relax", "--out", ""], "--out", r"jaxrod run: --out must be a file name such as run\.h5; got an empty string"),
    ("n too large for memory", ["run", "michell", "--set", "n=4096", "--out", "{tmp}/a.h5"], "n=4096", r"jaxrod run: --set n=4096: the grid of n = 4096: its force density and velocity \(2 × 3n³ numbers of 4 bytes or more\), with the rod, would need 1\.65 TB, more than .* memory \(.*\)\. Take a smaller n\."),
    ("nodes too many for memory", ["run", "relax", "--set", "nodes=100000000000", "--out", "{tmp}/a.h5"], "nodes", r"jaxrod run: --set nodes=100000000000: the rod of nodes = 100000000000: its positions and triads .* would need 9\.6 TB, more than .* memory \(.*\)\. Take fewer nodes\."),
    ("set twice", ["run", "relax", "--set", "nodes=16", "--set", "nodes=17", "--out", "{tmp}/a.h5"], "nodes", r"jaxrod run: --set nodes=17: nodes is set twice \(--set nodes=16 and --set nodes=17\); set it once"),
    ("set empty value", ["run", "relax", "--set", "nodes=", "--out", "{tmp}/a.h5"], "nodes", r"jaxrod run: --set nodes=: no value for nodes; it must be an integer ≥ 3$"),
    ("mode aliases", ["run", "relax", "--set", "mode=40", "--out", "{tmp}/a.h5"], "mode", r"jaxrod run: --set mode=40: mode must be < nodes/2 = 32 for the ring's nodes to resolve the perturbation cos\(mode·θ\) \(got mode = 40: on 64 nodes it is mode 24\)"),
    ("nodes alias the mode", ["run", "relax", "--set", "nodes=4", "--out", "{tmp}/a.h5"], "nodes", r"jaxrod run: --set nodes=4: nodes must be > 2·mode = 4 for the ring's nodes to resolve the perturbation cos\(mode·θ\) \(got nodes = 4: it alternates from node to node\)"),
    ("model in capitals", ["run", "relax", "--set", "model=Stokes", "--out", "{tmp}/a.h5"], "model", r"jaxrod run: --set model=Stokes: model must be one of 'navier-stokes', .* \(got Stokes; did you mean 'stokes'\?\)"),
    ("method in capitals", ["run", "relax", "--set", "method=RKC", "--out", "{tmp}/a.h5"], "method", r"jaxrod run: --set method=RKC: method must be one of 'midpoint', .* \(got RKC; did you mean 'rkc'\?\)"),
    ("kernel misspelt", ["run", "michell", "--set", "kernel=peskin", "--out", "{tmp}/a.h5"], "kernel", r"jaxrod run: --set kernel=peskin: kernel must be one of 'peskin4', 'cosine' \(got peskin; did you mean 'peskin4'\?\)"),
    ("source a directory", ["run", "{tmp}", "--out", "{tmp}/a.h5"], "preset", r"jaxrod run: \S+ is a directory, neither a preset \(michell, .*\) nor a \.toml file"),
    ("toml with a table", ["run", __file__.replace("tests/test_bad_inputs.py", "pyproject.toml"), "--out", "{tmp}/a.h5"], "pyproject.toml", r"jaxrod run: \S*/pyproject\.toml: \[\S+\] is a table; a config is one flat table of keys"),
    ("info a directory", ["info", "{tmp}"], "is a directory", r"jaxrod info: \S+ is a directory, not an HDF5 file"),
    ("plot a directory", ["plot", "{tmp}"], "is a directory", r"jaxrod plot: \S+ is a directory, not an HDF5 file"),
    ("resume missing", ["resume", "{tmp}/missing.h5"], "missing.h5", r"jaxrod resume: \S*/missing\.h5 does not exist"),
]  # fmt: skip

CLI += CLI_28

# Issue 29's command-line rows (the free-space presets)
CLI_29 = [
    ("epsilon 0", ["run", "helix-swimmer", "--set", "epsilon=0", "--out", "{tmp}/a.h5"], "epsilon", r"jaxrod run: --set epsilon=0: epsilon must be a finite number > 0 \(got 0\)"),
    ("epsilon nan", ["run", "helix-swimmer", "--set", "epsilon=nan", "--out", "{tmp}/a.h5"], "epsilon", r"jaxrod run: --set epsilon=nan: epsilon must be a finite number > 0 \(got nan\)"),
    ("epsilon inf", ["run", "cilium", "--set", "epsilon=inf", "--out", "{tmp}/a.h5"], "epsilon", r"jaxrod run: --set epsilon=inf: epsilon must be a finite number > 0 \(got inf\)"),
    ("epsilon abc", ["run", "cilium", "--set", "epsilon=abc", "--out", "{tmp}/a.h5"], "epsilon", r"jaxrod run: --set epsilon=abc: epsilon must be a finite number > 0 \(got abc\)"),
    ("mu 0 free-space", ["run", "cilium", "--set", "mu=0", "--out", "{tmp}/a.h5"], "mu", r"jaxrod run: --set mu=0: mu must be a finite number > 0 \(got 0\)"),
    ("wall maybe", ["run", "cilium", "--set", "wall=maybe", "--out", "{tmp}/a.h5"], "wall", r"jaxrod run: --set wall=maybe: wall must be true, false, yes, no, 1 or 0 \(got maybe\)"),
    ("wall 0.5", ["run", "helix-swimmer", "--set", "wall=0.5", "--out", "{tmp}/a.h5"], "wall", r"jaxrod run: --set wall=0\.5: wall must be true, false, yes, no, 1 or 0 \(got 0\.5\)"),
    ("wall_gap 0", ["run", "cilium", "--set", "wall_gap=0", "--out", "{tmp}/a.h5"], "wall_gap", r"jaxrod run: --set wall_gap=0: wall_gap must be a finite number > 0 \(got 0\)"),
    ("wall_gap without a wall", ["run", "helix-swimmer", "--set", "wall_gap=0.5", "--out", "{tmp}/a.h5"], "wall_gap", r"jaxrod run: --set wall_gap=0\.5: wall_gap is used only with wall ≠ 0 \(got wall = false\); set wall too"),
    ("epsilon in stokes", ["run", "michell-stokes", "--set", "epsilon=0.1", "--out", "{tmp}/a.h5"], "epsilon", r"jaxrod run: --set epsilon=0\.1: epsilon \(.*\) applies to free-space only, not to model 'stokes'"),
    ("wall in dry", ["run", "relax", "--set", "wall=true", "--out", "{tmp}/a.h5"], "wall", r"jaxrod run: --set wall=true: wall \(.*\) applies to free-space only, not to model 'dry'"),
    ("n in free-space", ["run", "cilium", "--set", "n=32", "--out", "{tmp}/a.h5"], "n=32", r"jaxrod run: --set n=32: n \(.*\) applies to grid models only, not to model 'free-space'"),
    ("free-space with rho", ["run", "michell", "--set", "model=free-space", "--set", "rho=2", "--out", "{tmp}/a.h5"], "rho", r"jaxrod run: --set rho=2: rho \(fluid density ρ\) applies to inertial models only, not to model 'free-space'"),
]  # fmt: skip

CLI += CLI_29

# Issue 30's command-line rows (--seed, the thermal presets)
CLI_30 = [
    ("seed 1.5", ["run", "thermal-filament", "--seed", "1.5", "--out", "{tmp}/a.h5"], "--seed", r"jaxrod run: --seed 1\.5: seed must be an integer ≥ 0 and ≤ 4294967295 \(got 1\.5\)"),
    ("seed negative", ["run", "thermal-filament", "--seed", "-1", "--out", "{tmp}/a.h5"], "--seed", r"jaxrod run: --seed -1: seed must be an integer ≥ 0 and ≤ 4294967295 \(got -1\)"),
    ("seed abc", ["run", "dna-minicircle", "--seed", "abc", "--out", "{tmp}/a.h5"], "--seed", r"jaxrod run: --seed abc: seed must be an integer ≥ 0 and ≤ 4294967295 \(got abc\)"),
    ("seed 2**32", ["run", "thermal-filament", "--seed", "4294967296", "--out", "{tmp}/a.h5"], "--seed", r"jaxrod run: --seed 4294967296: seed must be an integer ≥ 0 and ≤ 4294967295 \(got 4294967296\)"),
    ("seed empty", ["run", "thermal-filament", "--seed", "", "--out", "{tmp}/a.h5"], "--seed", r"jaxrod run: --seed: no value; it must be an integer ≥ 0 and ≤ 4294967295$"),
    ("seed at kT 0", ["run", "relax", "--seed", "1", "--out", "{tmp}/a.h5"], "--seed", r"jaxrod run: --seed 1: seed is used only with kT ≠ 0 \(got kT = 0\); set kT too"),
    ("seed twice", ["run", "thermal-filament", "--set", "seed=2", "--seed", "3", "--out", "{tmp}/a.h5"], "seed", r"jaxrod run: --seed 3: seed is set twice \(--set seed=2 and --seed 3\); set it once"),
    ("kT negative", ["run", "relax", "--set", "kT=-1", "--out", "{tmp}/a.h5"], "kT", r"jaxrod run: --set kT=-1: kT must be a finite number ≥ 0 \(got -1\)"),
    ("kT nan", ["run", "thermal-filament", "--set", "kT=nan", "--out", "{tmp}/a.h5"], "kT", r"jaxrod run: --set kT=nan: kT must be a finite number ≥ 0 \(got nan\)"),
    ("kT in navier-stokes", ["run", "michell", "--set", "kT=0.1", "--out", "{tmp}/a.h5"], "kT", r"jaxrod run: --set kT=0\.1: kT \(.*\) applies to stokes, free-space and dry only, not to model 'navier-stokes'"),
    ("kT with rkc", ["run", "michell-stokes", "--set", "kT=0.1", "--out", "{tmp}/a.h5"], "kT", r"jaxrod run: --set kT=0\.1: kT = 0\.1 > 0 \(thermal noise\) needs method 'midpoint', the one stepper that takes noise"),
]  # fmt: skip

CLI += CLI_30

CLI_31 = [
]  # fmt: skip

CLI += CLI_31

# Files of tracked centerlines for the `jaxrod fit` rows: TRACKS_FILE (above) is a valid one.
for _name, _text in {
    "tracks_no_y.csv": "t,point,x\n0.0,0,1.0\n",
    "tracks_nan.csv": "t,point,x,y\n0.0,0,nan,0.0\n0.0,1,1.0,0.0\n",
    "tracks_decreasing.csv": "t,point,x,y\n0.1,0,0.0,0.0\n0.1,1,1.0,0.0\n0.0,0,0.0,0.0\n0.0,1,1.0,0.0\n",
    "tracks_mixed.csv": "t,point,x,y\n0.0,0,0.0,0.0\n0.0,1,1.0,0.0\n0.1,0,0.0,0.0\n0.1,1,1.0,0.0\n0.1,2,2.0,0.0\n",
    "tracks_3d.csv": "t,point,x,y,z\n0.0,0,0.0,0.0,0.0\n0.0,1,1.0,0.0,0.0\n",
    "tracks_off_steps.csv": "t,point,x,y\n0.00013,0,0.0,0.0\n0.00013,1,1.0,0.0\n",
    "tracks_later.csv": "t,point,x,y\n0.0004,0,0.0,0.0\n0.0004,1,1.0,0.0\n",  # one step of relax
}.items():
    (FILES / _name).write_text(_text)
_FIT = ["fit", "relax", "--data", str(TRACKS_FILE), "--out", "{tmp}/fit.json"]  # valid up to the row's change


def _fit_data(name):
    return ["fit", "relax", "--data", str(FILES / name), "--out", "{tmp}/fit.json"]


# Issue 32's command-line rows: `jaxrod fit`
CLI_32 = [
    ("fit data missing", ["fit", "relax", "--data", "{tmp}/missing.csv", "--out", "{tmp}/fit.json"], "--data", r"jaxrod fit: --data \S*/missing\.csv does not exist$"),
    ("fit data a folder", ["fit", "relax", "--data", "{tmp}", "--out", "{tmp}/fit.json"], "--data", r"jaxrod fit: --data \S+ is a directory, not a CSV or NPZ file$"),
    ("fit data suffix", ["fit", "relax", "--data", __file__, "--out", "{tmp}/fit.json"], "--data", r"jaxrod fit: --data \S*/test_bad_inputs\.py: the file of tracked centerlines must end in \.csv or \.npz \(got '\.py'\)"),
    ("fit data without y", _fit_data("tracks_no_y.csv"), "--data", r"jaxrod fit: --data \S*/tracks_no_y\.csv, line 1: lacks the column\(s\) y; its header names \['t', 'point', 'x'\]"),
    ("fit data nan", _fit_data("tracks_nan.csv"), "--data", r"jaxrod fit: --data \S*/tracks_nan\.csv, line 2: column x holds 'nan': the cells must be finite numbers"),
    ("fit data decreasing times", _fit_data("tracks_decreasing.csv"), "--data", r"jaxrod fit: --data \S*/tracks_decreasing\.csv, line 4: the times must not decrease"),
    ("fit data mixed point counts", _fit_data("tracks_mixed.csv"), "--match arclength", r"jaxrod fit: --data \S*/tracks_mixed\.csv: frames of different point counts: frame 0 \(t = 0\.0\) has 2 points, frame 1 \(t = 0\.1\) has 3; give --match arclength"),
    ("fit data 3-D with --project", _fit_data("tracks_3d.csv") + ["--project", "xy"], "--project", r"jaxrod fit: --data \S*/tracks_3d\.csv: the points are 3-D \(a z column or \(T, Mo, 3\) arrays\), and --project is 'xy'"),
    ("fit data off the steps", _fit_data("tracks_off_steps.csv"), "dt", r"jaxrod fit: every observed time must be a whole number of steps dt = 0\.0004"),
    ("fit data no frame after 0", _FIT, "frame", r"jaxrod fit: observed needs at least one frame after t = 0"),
    ("fit t0 after the first frame", _FIT + ["--t0", "1"], "t0", r"jaxrod fit: --data \S*/tracks\.csv: t0 \(the lab time of the simulation's t = 0\) must be ≤ the first observation t\[0\] = 0; got t0 = 1\.$"),
    ("fit data required", ["fit", "relax", "--out", "{tmp}/fit.json"], "--data", r"jaxrod fit: error: the following arguments are required: --data$"),
    ("fit out exists", ["fit", "relax", "--data", str(TRACKS_FILE), "--out", str(TRACKS_FILE)], "--out", r"jaxrod fit: --out \S*/tracks\.csv exists; --force overwrites it$"),
    ("fit out empty", ["fit", "relax", "--data", str(TRACKS_FILE), "--out", ""], "--out", r"jaxrod fit: --out must be a file name such as fit\.json; got an empty string$"),
    ("fit out folder missing", ["fit", "relax", "--data", str(TRACKS_FILE), "--out", "{tmp}/no/fit.json"], "--out", r"jaxrod fit: --out \S*/no/fit\.json: the directory \S*/no does not exist$"),
    ("fit unknown preset", ["fit", "nosuch", "--data", str(TRACKS_FILE), "--out", "{tmp}/fit.json"], "preset", r"jaxrod fit: 'nosuch' is neither a preset \(michell, .*\) nor a \.toml file$"),
    ("fit set nodes abc", _FIT + ["--set", "nodes=abc"], "nodes", r"jaxrod fit: --set nodes=abc: nodes must be an integer ≥ 3 \(got abc\)$"),
    ("fit params unknown", _FIT + ["--params", "a4,a3"], "--params", r"jaxrod fit: --params a4,a3: unknown parameter 'a4'; accepted names: a, b, .*did you mean 'a' or 'a3' or 'a2'\?$"),
    ("fit params empty name", _FIT + ["--params", "a12,,a3"], "--params", r"jaxrod fit: --params a12,,a3: expected parameter names separated by commas, such as a12,a3"),
    ("fit params not identifiable", _FIT + ["--params", "a,b,drag,rotational_drag"], "--params", r"jaxrod fit: --params a,b,drag,rotational_drag: params \('a', 'b', 'drag', 'rotational_drag'\) cannot all be fitted together: in a Dry scene"),
    ("fit params the rod", _FIT + ["--params", "rod"], "--params", r"jaxrod fit: --params rod: params must not hold 'rod': the initial rod is not a fitted parameter"),
    ("fit optimizer bfgs", _FIT + ["--optimizer", "bfgs"], "--optimizer", r"jaxrod fit: error: argument --optimizer: invalid choice: 'bfgs' \(choose from 'lm', 'adam'\)$"),
    ("fit loss l1", _FIT + ["--loss", "l1"], "--loss", r"jaxrod fit: error: argument --loss: invalid choice: 'l1' \(choose from 'squares', 'huber'\)$"),
    ("fit huber without scale", _FIT + ["--loss", "huber"], "--huber-scale", r"jaxrod fit: --loss huber needs --huber-scale X, the distance \(length units\)"),
    ("fit huber-scale without huber", _FIT + ["--huber-scale", "0.1"], "--loss huber", r"jaxrod fit: --huber-scale 0\.1 is the scale of --loss huber; add --loss huber$"),
    ("fit huber-scale negative", _FIT + ["--loss", "huber", "--huber-scale", "-1"], "--huber-scale", r"jaxrod fit: error: argument --huber-scale: must be a finite number > 0 \(got '-1'\)$"),
    ("fit dt 0", _FIT + ["--dt", "0"], "--dt", r"jaxrod fit: error: argument --dt: must be a finite number > 0 \(got '0'\)$"),
    ("fit dt abc", _FIT + ["--dt", "abc"], "--dt", r"jaxrod fit: error: argument --dt: must be a finite number > 0 \(got 'abc'\)$"),
    ("fit steps negative", _FIT + ["--steps", "-1"], "--steps", r"jaxrod fit: error: argument --steps: must be an integer ≥ 0 \(got '-1'\)$"),
    ("fit noise 0", _FIT + ["--noise", "0"], "--noise", r"jaxrod fit: error: argument --noise: must be a finite number > 0 \(got '0'\)$"),
    ("fit frame lab", _FIT + ["--frame", "lab"], "--frame", r"jaxrod fit: error: argument --frame: invalid choice: 'lab' \(choose from 'box', 'rigid'\)$"),
    ("fit project xz", _FIT + ["--project", "xz"], "--project", r"jaxrod fit: error: argument --project: must be xy or a JSON \(2, 3\) matrix of rank 2 such as '\[\[1,0,0\],\[0,0,1\]\]' \(got 'xz'\)$"),
    ("fit project rank 1", _FIT + ["--project", "[[1,0,0],[1,0,0]]"], "--project", r"jaxrod fit: error: argument --project: must be xy or a JSON \(2, 3\) matrix of rank 2 .* \(got '\[\[1,0,0\],\[1,0,0\]\]'\)$"),
    ("fit t0 nan", _FIT + ["--t0", "nan"], "--t0", r"jaxrod fit: error: argument --t0: must be a finite number \(got 'nan'\)$"),
    ("fit match closest", _FIT + ["--match", "closest"], "--match", r"jaxrod fit: error: argument --match: invalid choice: 'closest' \(choose from 'points', 'arclength', 'nearest'\)$"),
    ("fit lk 2.5", _FIT + ["--twist-unknown", "--lk", "2.5"], "--lk", r"jaxrod fit: error: argument --lk: must be scan, fit or an integer \(got '2\.5'\)$"),
    ("fit depth negative", _FIT + ["--twist-unknown", "--depth", "-2"], "--depth", r"jaxrod fit: error: argument --depth: must be an integer ≥ 0 \(got '-2'\)$"),
    ("fit depth without twist-unknown", _FIT + ["--depth", "2"], "--twist-unknown", r"jaxrod fit: --depth is an option of --twist-unknown \(the initial rod built from the first observed frame\); add --twist-unknown$"),
    ("fit lk without twist-unknown", _FIT + ["--lk", "scan"], "--twist-unknown", r"jaxrod fit: --lk is an option of --twist-unknown"),
    ("fit kT", _fit_data("tracks_later.csv") + ["--set", "kT=0.1"], "kT", r"jaxrod fit: the scene's kT must be 0 \(fit fits deterministic runs\); got kT = 0\.1"),
]  # fmt: skip
CLI += CLI_32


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
