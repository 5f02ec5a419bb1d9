"""Incompressible Navier–Stokes on the periodic grid (eqs. 99–101), second order in time.

    ρ (du/dt + S_h(u) u) + ∇_h p = μ Δ_h u + f,   ∇_h·u = 0,
    (S_h(u) u)_i = ½ (u·∇_h u_i + ∇_h·(u u_i))       (skew-symmetric advection, eq. 101)

**Scheme** (`navier_stokes_step`): Crank–Nicolson for viscosity and a midpoint (two-stage) treatment of
advection and forcing, the projection onto discretely divergence-free fields done exactly in Fourier
space (the same ∇_h symbol d as `stokes_solve`). With ν = μ/ρ, λ the Δ_h symbol, P the projection
and N(u) = −S_h(u)u + f/ρ:

    u* = [(1 + νλΔt/4) uⁿ + (Δt/2) P N(uⁿ)] / (1 − νλΔt/4)            (half step)
    uⁿ⁺¹ = [(1 + νλΔt/2) uⁿ + Δt P N(u*)] / (1 − νλΔt/2)               (full step)

This is the fluid half of the second-order IB scheme of Peskin (Acta Numerica 11, 2002, §10) and Lim et
al. (2008): second order in Δt, unconditionally stable for the viscous part, divergence-free to
round-off after every step (every term is projected). The skew-symmetric form makes the semi-discrete
advection conserve kinetic energy exactly (Σ u·S_h(u)u h³ = 0 for ∇_h·u = 0).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .. import _checks
from .grid import Grid, grid_field, project_hat
from .sharding import slabs


def advection(grid: Grid, u: Float[Array, "3 n n n"]) -> Float[Array, "3 n n n"]:
    """S_h(u) u of eq. (101) with central differences: `(3, n, n, n)`.

    (S_h(u)u)_i = ½ Σ_j [u_j D_j u_i + D_j(u_j u_i)], D_j the central difference. The field is padded
    periodically by one point once, so that every shifted value is a slice of the padded array and XLA
    fuses the whole stencil into one loop (1.7× faster on CPU than `jnp.roll`, the same numbers)."""
    grid_field("advection", "u", u, grid)
    n = grid.n
    up = jnp.pad(u, ((0, 0), (1, 1), (1, 1), (1, 1)), mode="wrap")  # (3, n+2, n+2, n+2)

    def shift(a, axis, s):
        idx = [slice(1, 1 + n)] * 3
        idx[axis] = slice(1 + s, 1 + s + n)
        return a[tuple(idx)]

    diff = lambda a, j: shift(a, j, 1) - shift(a, j, -1)  # 2h D_j
    out = []
    for i in range(3):
        conv = sum(shift(up[j], 0, 0) * diff(up[i], j) for j in range(3))
        div = sum(diff(up[j] * up[i], j) for j in range(3))
        out.append((conv + div) * (0.25 / grid.h))
    return jnp.stack(out)


def navier_stokes_step(grid: Grid, u, rho, mu, dt, f=None, *, advect: bool = True, devices=None):
    """One step of the scheme in the module docstring: `uⁿ` `(3, n, n, n)` → `uⁿ⁺¹`.

    **Arguments:** `grid`; `u` (divergence-free); `rho`, `mu`, `dt` (arrays or floats, differentiable);
    `f` the force density at the midpoint tⁿ + Δt/2 (`(3, n, n, n)` or `None`); `advect` (static):
    `False` drops S_h(u)u (unsteady Stokes); `devices` (`None`, a sequence of `jax.Device` or a
    `jax.sharding.Mesh`, whose size divides n): u, f and the transforms in slabs across them
    (`jaxrod.fluid.sharding`; uⁿ⁺¹ in x-slabs). The mean of u changes by Δt⟨f⟩/ρ (periodic box).
    """
    where = "navier_stokes_step"
    grid_field(where, "u", u, grid)
    if f is not None:
        grid_field(where, "f", f, grid)
    for name, v in (("rho", rho), ("mu", mu), ("dt", dt)):
        _checks.positive_scalar(where, name, v)
    advect = _checks.boolean(where, "advect", advect)
    n = grid.n
    lay = slabs(where, devices, n)
    _, lap = grid.symbols()
    nu = mu / rho
    fft = lambda a: lay.rfftn(a)
    ifft = lambda a: lay.real(lay.irfftn(lay.spectral(a), n).astype(u.dtype))
    u = lay.real(u)
    if f is not None:
        f = lay.real(f)

    def rhs_hat(v):
        """The Fourier coefficients of f/ρ − S_h(v)v, unprojected (None when both are absent)."""
        r = None if f is None else f / rho
        if advect:
            r = -advection(grid, v) if r is None else r - advection(grid, v)
        return None if r is None else fft(r)

    def stage(uh, v, tau):
        """P[(1 + νλτ/2) ûⁿ + τ r̂(v)] / (1 − νλτ/2): the projection P commutes with the real
        multipliers and P ûⁿ = ûⁿ, so one projection (fused with the rest) serves the whole update."""
        g = uh * (1 + nu * lap * (tau / 2))
        r = rhs_hat(v)
        if r is not None:
            g = g + tau * r
        return project_hat(grid, g, 1 / (1 - nu * lap * (tau / 2)))

    uh = fft(u)
    ustar = ifft(stage(uh, u, dt / 2))
    return ifft(stage(uh, ustar, dt))


def kinetic_energy(grid: Grid, u, rho=1.0):
    """½ ρ Σ_x |u|² h³."""
    grid_field("kinetic_energy", "u", u, grid)
    return 0.5 * rho * jnp.sum(u * u) * grid.h**3


def navier_stokes_solve(
    grid: Grid, u0, rho, mu, dt, steps: int, *, forcing=None, advect: bool = True, devices=None
):
    """The standalone fluid solver: `steps` steps of `navier_stokes_step` in one `lax.scan`.

    **Arguments:** `u0` `(3, n, n, n)` divergence-free; `rho`, `mu`, `dt` (differentiable, vmappable);
    `steps` (static); `forcing`: `None` or a function t ↦ f `(3, n, n, n)`, evaluated at the midpoint
    of each step; `advect` (static); `devices` (as `navier_stokes_step`).

    **Returns:** `(u, energy)`: the final velocity and the kinetic energy ½ρΣ|u|²h³ after each step
    `(steps,)`.
    """
    steps = _checks.integer("navier_stokes_solve", "steps", steps, 1)
    grid_field("navier_stokes_solve", "u0", u0, grid)
    if forcing is not None and not callable(forcing):
        raise TypeError(
            f"navier_stokes_solve: forcing must be None or a function t -> f; got {type(forcing).__name__}."
        )

    def body(carry, k):
        u = carry
        f = None if forcing is None else forcing((k + 0.5) * dt)
        u = navier_stokes_step(grid, u, rho, mu, dt, f, advect=advect, devices=devices)
        return u, kinetic_energy(grid, u, rho)

    return jax.lax.scan(body, u0, jnp.arange(int(steps)))
