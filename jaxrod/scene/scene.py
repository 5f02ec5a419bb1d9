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
the delta measured in `jaxrod.coupling.hydrodynamic` (the far-field vorticity of the flow no longer turns the
triads). The energy law keeps its sign: τ·Ω = −|τ|²/(8πμ a_r³) ≤ 0.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .. import _checks
from ..rod.rod import Moduli, Rod, _is_concrete
from .fluids import AbstractFluid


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
        self.u = self.fluid.initial_velocity(u, dtype)

    def __check_init__(self):
        rod = self.rod
        if not _is_concrete(rod.X, rod.D):
            return
        _checks.finite_values("Scene", "rod.X", rod.X)
        _checks.finite_values("Scene", "rod.D", rod.D)
        fluid = self.fluid
        fluid.check_rod(rod)
        if self.u is not None:
            n = fluid.grid.n
            if self.u.shape != (3, n, n, n):
                raise ValueError(f"Scene: u must have shape (3, {n}, {n}, {n}); got {self.u.shape}.")
            _checks.finite_values("Scene", "u", self.u)

    @property
    def kind(self) -> str:
        """The fluid model's name: `"stokes"`, `"navier-stokes"` (or `"unsteady-stokes"` without advection),
        `"dry"`, or that of a model of your own."""
        return self.fluid.kind


def centered(rod: Rod, length: float) -> Rod:
    """The rod translated so that its centroid is at the centre of the box [0, L)³."""
    X = rod.X - jnp.mean(rod.X, axis=-2, keepdims=True) + 0.5 * length
    return Rod(X, rod.D, rod.ds, closed=rod.closed)
