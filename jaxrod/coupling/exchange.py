"""The two halves of the rod–fluid exchange of one stage (eqs. 93–98), shared by the grid fluid models.

- `forcing`: the loads of the rod (by AD, `jaxrod.energy_gradient`) spread onto the grid, forces at the
  centerline points and couples at the triad points, in one scatter (eq. 98);
- `rod_velocities`: the centerline velocity U (eq. 93) and the triads' angular velocity Ω (eqs. 94–95)
  interpolated back from a grid velocity u, reusing the supports `forcing` built.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from ..fluid.grid import Grid
from ..loads.loads import energy_gradient
from ..rod.rod import Moduli, Rod
from .delta import Delta
from .ib import (
    CoupleSupport,
    Support,
    couple_interpolate,
    couple_support,
    couple_values,
    interpolate,
    scatter,
    spread_values,
    support,
)


def forcing(grid: Grid, delta: Delta, rod: Rod, moduli: Moduli, couples: bool):
    """The force density on the fluid, −Σ ∂E/∂X δ_c(x − X) − ½∇_h × Σ τ δ_c(x − X(s)) (eq. 98), with
    τ = Σᵢ Dⁱ × ∂E/∂Dⁱ the couple conjugate to δDⁱ = δΩ × Dⁱ (eq. 37), in one scatter.

    **Returns:** `(f, sX, sQ, tau)`: f `(3, n, n, n)`; the supports of the centerline points (`Support`)
    and of the triad points (`CoupleSupport`, `None` without couples) for the interpolation back; and
    τ `(M, 3)`."""
    gX, tau = energy_gradient(rod, moduli)
    sX = support(grid, delta, rod.X)
    idx, vals = [sX.index.ravel()], [spread_values(sX, -gX, grid.h).reshape(3, -1)]
    sQ = None
    if couples:
        sQ = couple_support(grid, delta, rod.triad_points())
        idx.append(sQ.index.ravel())
        vals.append(couple_values(sQ, -tau, grid.h).reshape(3, -1))
    f = scatter(grid, jnp.concatenate(idx), jnp.concatenate(vals, axis=1))
    return f, sX, sQ, tau


def rod_velocities(
    grid: Grid,
    delta: Delta,
    u: Float[Array, "3 n n n"],
    rod: Rod,
    sX: Support,
    sQ: CoupleSupport | None,
    tau: Float[Array, "M 3"],
    rotational_drag,
):
    """(U, Ω) of the rod in the velocity u: U = Σ u δ_c(x − X) h³ (eq. 93) `(Mx, 3)`; Ω the interpolated
    ½∇_h × u at the triad points (eqs. 94–95) `(M, 3)` when couples are exchanged (`sQ` given), else
    the local rotational drag response −τ/ζ_r of each triad's own couple."""
    U = interpolate(grid, delta, u, rod.X, supp=sX)
    W = couple_interpolate(grid, u, sQ) if sQ is not None else -tau / rotational_drag
    return U, W
