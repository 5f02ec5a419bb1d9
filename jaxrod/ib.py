"""Immersed-boundary operators with force and torque (eqs. 93–98).

- `interpolate`: U_p = Σ_x u(x) δ_c(x − X_p) h³ (eq. 93);
- `spread`: f(x) = Σ_p v_p δ_c(x − X_p) for point values v_p (a force density times Δs is a point force);
- `angular_velocity`: Ω_p = interpolate(½ ∇_h × u) — the curl on the grid first, then interpolation
  (eq. 95), which keeps the identities of δ_c;
- `spread_couple`: ½ ∇_h × spread(couples) (eq. 98).

With these, Σ_x u·(spread(F) + spread_couple(N)) h³ = Σ_p (U_p·F_p + Ω_p·N_p) for every u (eq. 96),
by the exchange of sums and the summation by parts of eq. (97).

All are vectorized over points: each point's support, the 4c/h × 4c/h × 4c/h grid points with
|x − X_p| < 2c in every direction (periodic wrap), is gathered once as flat indices and tensor-product
weights (`support`), and can be shared by interpolation and spreading.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from .delta import Delta
from .grid import Grid, curl


class Support(eqx.Module):
    """The grid points near each of P points: flat indices `index` (P, S) into an n³ grid and weights
    `weight` (P, S) = Π_d φ((x_d − X_d)/c)·h/c, so that interpolation is Σ u[index]·weight and spreading
    adds v·weight/h³. S = (4c/h)³."""

    index: Int[Array, "P S"]
    weight: Float[Array, "P S"]


def support(grid: Grid, delta: Delta, points: Float[Array, "P 3"]) -> Support:
    """Indices and weights of δ_c(x − X_p) h³ for every point (the c/h check happens here)."""
    r = delta.cells(grid)
    s = 4 * r
    n, h = grid.n, grid.h
    xi = points / h  # (P, 3) in grid units
    base = jnp.floor(xi - 2 * r).astype(jnp.int32) + 1  # first grid index of the support
    j = jnp.arange(s)
    idx = base[:, :, None] + j  # (P, 3, s)
    w = delta.phi((idx - xi[:, :, None]) / r) / r  # φ(dist/c)·h/c, sums to 1 per direction
    idx = jnp.mod(idx, n)
    lin = (idx[:, 0, :, None, None] * n + idx[:, 1, None, :, None]) * n + idx[:, 2, None, None, :]
    W = w[:, 0, :, None, None] * w[:, 1, None, :, None] * w[:, 2, None, None, :]
    P = points.shape[0]
    return Support(index=lin.reshape(P, -1), weight=W.reshape(P, -1).astype(points.dtype))


def interpolate(grid: Grid, delta: Delta, u, points, *, supp: Support | None = None):
    """U_p = Σ_x u(x) δ_c(x − X_p) h³ (eq. 93). `u`: `(3, n, n, n)` (or `(n, n, n)`); returns
    `(P, 3)` (or `(P,)`)."""
    supp = support(grid, delta, points) if supp is None else supp
    flat = u.reshape(u.shape[:-3] + (-1,))
    vals = flat[..., supp.index]  # (3, P, S)
    out = jnp.sum(vals * supp.weight, axis=-1)
    return jnp.moveaxis(out, 0, -1) if u.ndim == 4 else out


def spread(grid: Grid, delta: Delta, points, values, *, supp: Support | None = None):
    """f(x) = Σ_p v_p δ_c(x − X_p): point values `(P, 3)` onto a `(3, n, n, n)` field (the adjoint of
    `interpolate` under the h³-weighted sum)."""
    supp = support(grid, delta, points) if supp is None else supp
    return scatter(grid, supp.index, spread_values(supp, values, grid.h))


def spread_values(supp: Support, values: Float[Array, "P 3"], h) -> Float[Array, "3 P S"]:
    """The values v_p δ_c(x − X_p) that `spread` adds at `supp.index`."""
    return values.T[:, :, None] * supp.weight / h**3


def scatter(grid: Grid, index, values) -> Float[Array, "3 n n n"]:
    """Σ of `values` `(3, ...)` at the flat grid indices `index` (same trailing shape), into a
    `(3, n, n, n)` field: the one scatter behind `spread`, `couple_spread` and the coupled step, which
    passes the force and couple terms concatenated."""
    n = grid.n
    f = jnp.zeros((3, n**3), values.dtype).at[:, index.ravel()].add(values.reshape(3, -1))
    return f.reshape(3, n, n, n)


def angular_velocity(grid: Grid, delta: Delta, u, points, *, supp: Support | None = None):
    """Ω_p = Σ_x ½(∇_h × u)(x) δ_c(x − X_p) h³ (eq. 95): curl on the grid, then interpolate. `(P, 3)`."""
    return interpolate(grid, delta, 0.5 * curl(grid, u), points, supp=supp)


def spread_couple(grid: Grid, delta: Delta, points, couples, *, supp: Support | None = None):
    """½ ∇_h × Σ_p N_p δ_c(x − X_p) (the couple term of eq. 98): `(3, n, n, n)`."""
    return 0.5 * curl(grid, spread(grid, delta, points, couples, supp=supp))


class CoupleSupport(eqx.Module):
    """The grid points near each of P triad points for the couple terms, with the weights of the
    *gradient* of the delta: `index` (P, S′) flat indices and `grad` (P, 3, S′) = h³ ∇_h δ_c(x − X_p),
    S′ = (4c/h + 2)³ (the central difference widens the support by one point on each side).

    Summation by parts (eq. 97 and the remark after eq. 98 of the notes) turns the couple terms into
    gathers and scatters with these weights, with no curl on the grid:

        Ω_p = Σ_x ½(∇_h × u) δ_c(x − X_p) h³ = ½ Σ_x u(x) × G_p(x),
        ½ ∇_h × (N_p δ_c(x − X_p)) = ½ G_p(x) × N_p / h³,       G_p = h³ ∇_h δ_c(· − X_p),

    identities of the discrete operators, so `couple_interpolate` equals `angular_velocity` and
    `couple_spread` equals `spread_couple` to round-off.
    """

    index: Int[Array, "P S"]
    grad: Float[Array, "P 3 S"]


def couple_support(grid: Grid, delta: Delta, points: Float[Array, "P 3"]) -> CoupleSupport:
    """Indices and gradient weights h³ ∇_h δ_c(x − X_p) for every point (see `CoupleSupport`)."""
    r = delta.cells(grid)
    s = 4 * r + 2
    n, h = grid.n, grid.h
    xi = points / h
    base = jnp.floor(xi - 2 * r).astype(jnp.int32)  # one point before the delta's support
    j = jnp.arange(s)
    idx = base[:, :, None] + j  # (P, 3, s)
    w = delta.phi((idx - xi[:, :, None]) / r) / r  # zero at both ends of the widened stencil
    pad = jnp.pad(w, ((0, 0), (0, 0), (1, 1)))
    dw = (pad[..., 2:] - pad[..., :-2]) / (2 * h)  # central difference of the 1D weights
    idx = jnp.mod(idx, n)
    lin = (idx[:, 0, :, None, None] * n + idx[:, 1, None, :, None]) * n + idx[:, 2, None, None, :]
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    dx, dy, dz = dw[:, 0], dw[:, 1], dw[:, 2]
    outer = lambda a, b, c: a[:, :, None, None] * b[:, None, :, None] * c[:, None, None, :]
    G = jnp.stack([outer(dx, wy, wz), outer(wx, dy, wz), outer(wx, wy, dz)], axis=1)
    P = points.shape[0]
    return CoupleSupport(index=lin.reshape(P, -1), grad=G.reshape(P, 3, -1).astype(points.dtype))


def couple_interpolate(grid: Grid, u, supp: CoupleSupport) -> Float[Array, "P 3"]:
    """Ω_p = ½ Σ_x u(x) × G_p(x): the angular velocity of eq. (95) without a curl on the grid."""
    vals = u.reshape(3, -1)[:, supp.index]  # (3, P, S)
    g = supp.grad  # (P, 3, S)
    c = lambda i, j: jnp.sum(vals[i] * g[:, j], axis=-1)
    return 0.5 * jnp.stack([c(1, 2) - c(2, 1), c(2, 0) - c(0, 2), c(0, 1) - c(1, 0)], axis=-1)


def couple_values(supp: CoupleSupport, couples: Float[Array, "P 3"], h) -> Float[Array, "3 P S"]:
    """The values ½ G_p(x) × N_p / h³ that `couple_spread` adds at `supp.index`."""
    g = supp.grad
    N = couples[:, :, None]
    cross = [g[:, 1] * N[:, 2] - g[:, 2] * N[:, 1], g[:, 2] * N[:, 0] - g[:, 0] * N[:, 2]]
    cross.append(g[:, 0] * N[:, 1] - g[:, 1] * N[:, 0])
    return 0.5 * jnp.stack(cross) / h**3


def couple_spread(grid: Grid, couples, supp: CoupleSupport):
    """½ ∇_h × Σ_p N_p δ_c(x − X_p) (eq. 98) as one scatter of `couple_values`: `(3, n, n, n)`."""
    return scatter(grid, supp.index, couple_values(supp, couples, grid.h))
