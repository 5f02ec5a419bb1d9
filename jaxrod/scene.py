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
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .delta import Delta
from .grid import Grid
from .rod import Moduli, Rod, _float, _is_concrete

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
        self.grid = grid
        self.mu = _float(mu, grid.dtype)
        self.delta = Delta(grid.h) if delta is None else delta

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
        self.grid = grid
        self.rho = _float(rho, grid.dtype)
        self.mu = _float(mu, grid.dtype)
        self.delta = Delta(grid.h) if delta is None else delta
        self.advect = bool(advect)

    def __check_init__(self):
        _check_grid_fluid(self)
        if _is_concrete(self.rho) and not np.all(np.asarray(self.rho) > 0):
            raise ValueError(
                f"NavierStokes: rho must be positive (range (0, inf)); got {np.asarray(self.rho)}."
            )


class Dry(AbstractFluid):
    """No fluid: local isotropic drag. A node moves at U = −(∂E/∂X)/(ζ Δs) and a triad turns at
    Ω = −τ/(ζ_r Δs), ζ = `drag` (force per length per velocity) and ζ_r = `rotational_drag` (torque per
    length per angular velocity). Gradient flow of the energy: for fast relaxation and fitting.
    """

    drag: Float[Array, ""]
    rotational_drag: Float[Array, ""]

    def __init__(self, drag=1.0, rotational_drag=1.0):
        self.drag = _float(drag)
        self.rotational_drag = _float(rotational_drag, self.drag.dtype)

    def __check_init__(self):
        for name in ("drag", "rotational_drag"):
            v = getattr(self, name)
            if _is_concrete(v) and not np.all(np.asarray(v) > 0):
                raise ValueError(f"Dry: {name} must be positive (range (0, inf)); got {np.asarray(v)}.")


def _check_grid_fluid(fluid):
    name = type(fluid).__name__
    if _is_concrete(fluid.mu) and not np.all(np.asarray(fluid.mu) > 0):
        raise ValueError(f"{name}: mu must be positive (range (0, inf)); got {np.asarray(fluid.mu)}.")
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

    **Raises:** `ValueError` naming the parameter for a rod outside the box [0, L)³, NaN or Inf in the
    rod or in `u`, a `u` of the wrong shape, or a fluid model that is not one of the three.
    """

    rod: Rod
    moduli: Moduli
    fluid: AbstractFluid
    u: Float[Array, "3 n n n"] | None
    couples: bool = eqx.field(static=True, default=True)

    def __init__(self, rod: Rod, moduli: Moduli, fluid: AbstractFluid, *, couples: bool = True, u=None):
        if not isinstance(fluid, AbstractFluid):
            raise ValueError(f"Scene: fluid must be Stokes, NavierStokes or Dry; got {type(fluid).__name__}.")
        self.rod, self.moduli, self.fluid = rod, moduli, fluid
        self.couples = bool(couples)
        if isinstance(fluid, NavierStokes):
            n = fluid.grid.n
            self.u = jnp.zeros((3, n, n, n), fluid.grid.dtype) if u is None else jnp.asarray(u)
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
        if not np.all(np.isfinite(np.asarray(rod.D))):
            raise ValueError("Scene: rod.D contains NaN or Inf.")
        if not np.all(np.isfinite(np.asarray(rod.X))):
            raise ValueError("Scene: rod.X contains NaN or Inf.")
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
            if _is_concrete(self.u) and not np.all(np.isfinite(np.asarray(self.u))):
                raise ValueError("Scene: u contains NaN or Inf.")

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
