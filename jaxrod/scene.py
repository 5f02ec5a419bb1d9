"""Scenes: a rod, its moduli and the fluid it moves in (eqs. 93–101), and the static switches that decide
what the time step compiles.

A `Scene(rod, moduli, fluid)` is a pytree: the rod's configuration, the moduli and the fluid's physical
parameters (μ, ρ, drag coefficients) are array leaves, so `jax.grad` and `jax.vmap` act on them and
changing them does not recompile. What selects code is static:

| choice | where | what the step skips |
|---|---|---|
| `Stokes(grid, mu, delta)` | fluid model | no fluid state; one Stokes solve per stage (2 per step) |
| `NavierStokes(grid, rho, mu, delta)` | fluid model | — (the state includes u; one NS step per step) |
| `NavierStokes(..., advect=False)` | unsteady Stokes | the skew-symmetric advection S_h(u)u, both stages |
| `Dry(drag, rotational_drag)` | fluid model | every grid operation: local resistive drag only |
| `Scene(..., couples=False)` | couple exchange | the couple spreading ½∇_h×(−n δ_c) and the Ω interpolation |

With `couples=False` the fluid receives the forces only and each triad turns at the local rotational
drag response Ω = −τ/(8πμ a_r³) of its own couple τ = Σᵢ Dⁱ × ∂E/∂Dⁱ, with a_r the rotational radius of
the delta measured in `jaxrod.hydrodynamic` (the far-field vorticity of the flow no longer turns the
triads). The energy law keeps its sign: τ·Ω = −|τ|²/(8πμ a_r³) ≤ 0.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _checks
from .delta import Delta
from .grid import Grid
from .rod import Moduli, Rod, _is_concrete

# a_r / c of the Peskin 4-point kernel for c/h = 1, 2, 3 (README, measured by
# `jaxrod.hydrodynamic.rotational_radius`; sub-grid spread < 0.6%). Beyond c/h = 3 the 3h value is used.
ROTATIONAL_RADIUS = {"peskin4": (1.848, 1.704, 1.677), "cosine": (1.848, 1.704, 1.677)}


class AbstractFluid(eqx.Module):
    """The fluid model of a `Scene`: `Stokes`, `NavierStokes` or `Dry`."""


class Stokes(AbstractFluid):
    """Quasi-static Stokes flow, Re = 0 (eqs. 99–100 without inertia): the state is the rod alone and the
    velocity comes from one `jaxrod.stokes_solve` per stage.

    **Arguments:** `grid` (`jaxrod.Grid`), `mu` the viscosity (> 0; an array leaf), `delta` the
    regularized delta (`jaxrod.Delta`; its width c must be an integer multiple of h).
    """

    grid: Grid
    mu: Float[Array, ""]
    delta: Delta

    def __init__(self, grid: Grid, mu, delta: Delta | None = None):
        self.grid = _checks.instance("Stokes", "grid", grid, Grid, "jaxrod.Grid")
        self.mu = _checks.float_array("Stokes", "mu", mu, grid.dtype)
        self.delta = (
            Delta(grid.h)
            if delta is None
            else _checks.instance("Stokes", "delta", delta, Delta, "jaxrod.Delta")
        )

    def __check_init__(self):
        _check_grid_fluid(self)


class NavierStokes(AbstractFluid):
    """Incompressible Navier–Stokes flow (eqs. 99–101): the state includes the velocity u.

    **Arguments:** `grid`, `rho` the density (> 0), `mu` the viscosity (> 0), `delta`, and `advect`
    (static; `False` drops S_h(u)u: unsteady Stokes).
    """

    grid: Grid
    rho: Float[Array, ""]
    mu: Float[Array, ""]
    delta: Delta
    advect: bool = eqx.field(static=True, default=True)

    def __init__(self, grid: Grid, rho, mu, delta: Delta | None = None, *, advect: bool = True):
        where = "NavierStokes"
        self.grid = _checks.instance(where, "grid", grid, Grid, "jaxrod.Grid")
        self.rho = _checks.float_array(where, "rho", rho, grid.dtype)
        self.mu = _checks.float_array(where, "mu", mu, grid.dtype)
        self.delta = (
            Delta(grid.h) if delta is None else _checks.instance(where, "delta", delta, Delta, "jaxrod.Delta")
        )
        self.advect = _checks.boolean(where, "advect", advect)

    def __check_init__(self):
        _check_grid_fluid(self)
        _checks.finite_values("NavierStokes", "rho", self.rho, positive=True)


class Dry(AbstractFluid):
    """No fluid: local isotropic drag. A node moves at U = −(∂E/∂X)/(ζ Δs) and a triad turns at
    Ω = −τ/(ζ_r Δs), ζ = `drag` (force per length per velocity) and ζ_r = `rotational_drag` (torque per
    length per angular velocity). Gradient flow of the energy: for fast relaxation and fitting.
    """

    drag: Float[Array, ""]
    rotational_drag: Float[Array, ""]

    def __init__(self, drag=1.0, rotational_drag=1.0):
        self.drag = _checks.float_array("Dry", "drag", drag)
        self.rotational_drag = _checks.float_array("Dry", "rotational_drag", rotational_drag, self.drag.dtype)

    def __check_init__(self):
        for name in ("drag", "rotational_drag"):
            _checks.finite_values("Dry", name, getattr(self, name), positive=True)


def _check_grid_fluid(fluid):
    _checks.finite_values(type(fluid).__name__, "mu", fluid.mu, positive=True)
    fluid.delta.cells(fluid.grid)  # ValueError unless c/h is a positive integer


def rotational_drag(fluid) -> Float[Array, ""]:
    """ζ_r = 8πμ a_r³, the local rotational drag of one triad used when couples are not exchanged."""
    r = fluid.delta.cells(fluid.grid)
    table = ROTATIONAL_RADIUS[fluid.delta.kind]
    a_r = table[min(r, len(table)) - 1] * fluid.delta.width
    return 8 * jnp.pi * fluid.mu * a_r**3


class Scene(eqx.Module):
    """A rod, its moduli and its fluid: the initial state and parameters of a simulation.

    **Arguments:**

    - `rod`: the initial `jaxrod.Rod` (closed or open).
    - `moduli`: `jaxrod.Moduli`.
    - `fluid`: `Stokes`, `NavierStokes` or `Dry`.
    - `couples` (static): exchange couples with the fluid (eqs. 95 and 98). `False` skips them (see the
      module docstring).
    - `u`: the initial velocity `(3, n, n, n)` for `NavierStokes` (default: fluid at rest); must be
      discretely divergence-free (e.g. the output of `jaxrod.stokes_solve`).

    **dtype.** A scene has one floating dtype, the rod's: the moduli and the fluid's coefficients are
    converted to it. A grid of another dtype (`Grid(..., dtype=...)`) raises `TypeError` naming both.

    **Raises:** `TypeError` for a rod, moduli or fluid of the wrong type, or a grid of another dtype than
    the rod; `ValueError` naming the parameter for a rod outside the box [0, L)³, NaN or Inf in the
    rod or in `u`, or a `u` of the wrong shape.
    """

    rod: Rod
    moduli: Moduli
    fluid: AbstractFluid
    u: Float[Array, "3 n n n"] | None
    couples: bool = eqx.field(static=True, default=True)

    def __init__(self, rod: Rod, moduli: Moduli, fluid: AbstractFluid, *, couples: bool = True, u=None):
        _checks.instance("Scene", "rod", rod, Rod, "jaxrod.Rod")
        _checks.instance("Scene", "moduli", moduli, Moduli, "jaxrod.Moduli")
        _checks.instance(
            "Scene", "fluid", fluid, AbstractFluid, "fluid model (jaxrod.Stokes, NavierStokes or Dry)"
        )
        dtype = rod.X.dtype
        grid = getattr(fluid, "grid", None)
        if grid is not None and jnp.dtype(grid.dtype) != dtype:
            raise TypeError(
                f"Scene: the rod is {dtype} but the fluid's grid is {jnp.dtype(grid.dtype)}; a scene has one "
                f"dtype. Build the grid with Grid(n, length, dtype=jnp.{dtype}) (or the rod in "
                f"{jnp.dtype(grid.dtype)})."
            )
        # One dtype, the rod's: the moduli and the fluid's coefficients follow it (a float32 rod with
        # moduli from Python floats under jax_enable_x64 is a float32 scene).
        cast = lambda x: x.astype(dtype) if eqx.is_array(x) and jnp.issubdtype(x.dtype, jnp.floating) else x
        self.rod, self.moduli, self.fluid = rod, jax.tree.map(cast, moduli), jax.tree.map(cast, fluid)
        self.couples = _checks.boolean("Scene", "couples", couples)
        if isinstance(fluid, NavierStokes):
            n = fluid.grid.n
            self.u = (
                jnp.zeros((3, n, n, n), dtype) if u is None else _checks.float_array("Scene", "u", u, dtype)
            )
        else:
            if u is not None:
                raise ValueError(
                    f"Scene: u is the initial velocity of a NavierStokes scene; got {type(fluid).__name__}."
                )
            self.u = None

    def __check_init__(self):
        rod = self.rod
        if not _is_concrete(rod.X, rod.D):
            return
        _checks.finite_values("Scene", "rod.X", rod.X)
        _checks.finite_values("Scene", "rod.D", rod.D)
        fluid = self.fluid
        if isinstance(fluid, (Stokes, NavierStokes)):
            L = fluid.grid.length
            X = np.asarray(rod.X)
            if X.min() < 0 or X.max() >= L:
                raise ValueError(
                    f"Scene: the rod must lie inside the box [0, {L:g})³; its points span "
                    f"[{X.min():.4g}, {X.max():.4g}]."
                )
        if self.u is not None:
            n = fluid.grid.n
            if self.u.shape != (3, n, n, n):
                raise ValueError(f"Scene: u must have shape (3, {n}, {n}, {n}); got {self.u.shape}.")
            _checks.finite_values("Scene", "u", self.u)

    @property
    def kind(self) -> str:
        """`"stokes"`, `"navier-stokes"` (or `"unsteady-stokes"` without advection) or `"dry"`."""
        f = self.fluid
        if isinstance(f, Stokes):
            return "stokes"
        if isinstance(f, NavierStokes):
            return "navier-stokes" if f.advect else "unsteady-stokes"
        return "dry"


def centered(rod: Rod, length: float) -> Rod:
    """The rod translated so that its centroid is at the centre of the box [0, L)³."""
    X = rod.X - jnp.mean(rod.X, axis=-2, keepdims=True) + 0.5 * length
    return Rod(X, rod.D, rod.ds, closed=rod.closed)
