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
weights (`support`), and can be shared by interpolation and spreading. Interpolation contracts the
gathered (P, s, s, s) values with the three 1D weight factors one axis at a time (an einsum), which on
CPU is cheaper than a product with the (P, s³) tensor weights; indices are int32 (n³ < 2³¹).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .. import _checks
from ..fluid.grid import Grid, curl, grid_field
from .delta import Delta


class Support(eqx.Module):
    """The grid points near each of P points: flat indices `index` (P, S) into an n³ grid and weights
    `weight` (P, S) = Π_d φ((x_d − X_d)/c)·h/c, so that interpolation is Σ u[index]·weight and spreading
    adds v·weight/h³. S = s³, s = 4c/h. `axes` (P, 3, s) holds the three 1D factors φ((x_d − X_d)/c)·h/c
    of `weight` (their outer product, in (x, y, z) order): `interpolate` contracts the gathered values
    with them one axis at a time, which is cheaper than a product with the (P, S) weights."""

    index: Int[Array, "P S"]
    weight: Float[Array, "P S"]
    axes: Float[Array, "P 3 s"]


def _index_dtype(n: int):
    """int32 flat indices (cheaper gathers and scatters on CPU) unless n³ does not fit."""
    return jnp.int32 if n**3 < 2**31 else jnp.int64


def _stencil(grid: Grid, delta: Delta, points, first: int, s: int):
    """For the s grid points per axis from `floor(X/h − 2c/h) + first` on (wrapped into [0, n)): the
    flat indices (P, s³) of their tensor product and the 1D delta weights φ(·/c)·h/c, (P, 3, s)."""
    r = delta.cells(grid)
    n, h = grid.n, grid.h
    it = _index_dtype(n)
    xi = points / h  # (P, 3) in grid units
    idx = (jnp.floor(xi - 2 * r).astype(it) + first)[:, :, None] + jnp.arange(s, dtype=it)  # (P, 3, s)
    w = delta.phi((idx.astype(xi.dtype) - xi[:, :, None]) / r) / r  # φ(dist/c)·h/c
    # Σ_j φ((x_j − X)/c)·h/c = 1 for both kernels and every integer c/h (the partition of unity), so
    # this division changes the weights by round-off only; it makes that identity hold to round-off by
    # construction and, being a floating-point division, keeps XLA from re-evaluating φ inside every
    # consumer of the weights (it would otherwise, for each of the P·s³ tensor-product entries):
    # spread + interpolate of 200 points at n = 64 costs about a third less (README, fluid kernels).
    w = w / jnp.sum(w, axis=-1, keepdims=True)
    # Flat indices: the per-axis offsets ((j mod n)·n², (j mod n)·n, j mod n) read from small tables,
    # then summed over the tensor product. A table read is a gather, which XLA evaluates once, where the
    # equivalent integer arithmetic would be re-evaluated for every one of the P·s³ entries by every
    # consumer of the indices (the gathers, and the scatter with its concatenated indices).
    local = idx - (idx[:, :, :1] - jnp.mod(idx[:, :, :1], jnp.asarray(n, it)))  # in [0, n + s)
    j = np.arange(n + s) % n
    tx, ty, tz = (jnp.asarray(j * stride, dtype=it) for stride in (n * n, n, 1))
    lin = tx[local[:, 0, :, None, None]] + ty[local[:, 1, None, :, None]] + tz[local[:, 2, None, None, :]]
    return lin.reshape(points.shape[0], -1), w.astype(points.dtype)


def _outer(a, b, c):
    """(P, s) × (P, s) × (P, s) → (P, s³), the tensor product in (x, y, z) order."""
    return (a[:, :, None, None] * b[:, None, :, None] * c[:, None, None, :]).reshape(a.shape[0], -1)


def _contract(vals, a, b, c):
    """Σ_ijk vals[..., p, ijk] a[p, i] b[p, j] c[p, k] for gathered values `vals` (..., P, s³)."""
    s = a.shape[-1]
    v = vals.reshape(vals.shape[:-1] + (s, s, s))
    return jnp.einsum("...pijk,pi,pj,pk->...p", v, a, b, c)


def _grid_delta(where: str, grid, delta):
    _checks.instance(where, "grid", grid, Grid, "jaxrod.Grid")
    _checks.instance(where, "delta", delta, Delta, "jaxrod.Delta")


def support(grid: Grid, delta: Delta, points: Float[Array, "P 3"]) -> Support:
    """Indices and weights of δ_c(x − X_p) h³ for every point (the c/h check happens here)."""
    _grid_delta("support", grid, delta)
    _checks.point_array("support", "points", points)
    s = 4 * delta.cells(grid)
    lin, w = _stencil(grid, delta, points, 1, s)  # sums to 1 per direction
    return Support(index=lin, weight=_outer(w[:, 0], w[:, 1], w[:, 2]), axes=w)


def interpolate(grid: Grid, delta: Delta, u, points, *, supp: Support | None = None):
    """U_p = Σ_x u(x) δ_c(x − X_p) h³ (eq. 93). `u`: `(3, n, n, n)` (or `(n, n, n)`); returns
    `(P, 3)` (or `(P,)`)."""
    grid_field("interpolate", "u", u, grid, vector=getattr(u, "ndim", 0) == 4)
    supp = support(grid, delta, points) if supp is None else supp
    flat = u.reshape(u.shape[:-3] + (-1,))
    vals = flat[..., supp.index]  # (3, P, S)
    a = supp.axes
    out = _contract(vals, a[:, 0], a[:, 1], a[:, 2])
    return jnp.moveaxis(out, 0, -1) if u.ndim == 4 else out


def spread(grid: Grid, delta: Delta, points, values, *, supp: Support | None = None):
    """f(x) = Σ_p v_p δ_c(x − X_p): point values `(P, 3)` onto a `(3, n, n, n)` field (the adjoint of
    `interpolate` under the h³-weighted sum)."""
    supp = support(grid, delta, _checks.point_array("spread", "points", points)) if supp is None else supp
    _checks.point_array("spread", "values", values, supp.index.shape[0])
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
    S′ = s′³, s′ = 4c/h + 2 (the central difference widens the support by one point on each side).
    `axes` (P, 3, s′) and `daxes` (P, 3, s′) are the 1D factors: the delta weights φ(·/c)·h/c on the
    widened stencil and their central differences, so that G_x = daxes_x ⊗ axes_y ⊗ axes_z and so on.

    Summation by parts (eq. 97 and the remark after eq. 98 of the notes) turns the couple terms into
    gathers and scatters with these weights, with no curl on the grid:

        Ω_p = Σ_x ½(∇_h × u) δ_c(x − X_p) h³ = ½ Σ_x u(x) × G_p(x),
        ½ ∇_h × (N_p δ_c(x − X_p)) = ½ G_p(x) × N_p / h³,       G_p = h³ ∇_h δ_c(· − X_p),

    identities of the discrete operators, so `couple_interpolate` equals `angular_velocity` and
    `couple_spread` equals `spread_couple` to round-off.
    """

    index: Int[Array, "P S"]
    grad: Float[Array, "P 3 S"]
    axes: Float[Array, "P 3 s"]
    daxes: Float[Array, "P 3 s"]


def couple_support(grid: Grid, delta: Delta, points: Float[Array, "P 3"]) -> CoupleSupport:
    """Indices and gradient weights h³ ∇_h δ_c(x − X_p) for every point (see `CoupleSupport`)."""
    _grid_delta("couple_support", grid, delta)
    _checks.point_array("couple_support", "points", points)
    s = 4 * delta.cells(grid) + 2
    # one point before the delta's support: the weights are zero at both ends of the widened stencil
    lin, w = _stencil(grid, delta, points, 0, s)
    pad = jnp.pad(w, ((0, 0), (0, 0), (1, 1)))
    dw = (pad[..., 2:] - pad[..., :-2]) / (2 * grid.h)  # central difference of the 1D weights
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    dx, dy, dz = dw[:, 0], dw[:, 1], dw[:, 2]
    G = jnp.stack([_outer(dx, wy, wz), _outer(wx, dy, wz), _outer(wx, wy, dz)], axis=1)
    return CoupleSupport(index=lin, grad=G, axes=w, daxes=dw)


def couple_interpolate(grid: Grid, u, supp: CoupleSupport) -> Float[Array, "P 3"]:
    """Ω_p = ½ Σ_x u(x) × G_p(x): the angular velocity of eq. (95) without a curl on the grid."""
    grid_field("couple_interpolate", "u", u, grid)
    vals = u.reshape(3, -1)[:, supp.index]  # (3, P, S)
    w, dw = supp.axes, supp.daxes
    # T[j][c, p] = Σ_x u_c(x) G_p,j(x), each G_j a tensor product of 1D factors
    T = [_contract(vals, *(dw[:, k] if k == j else w[:, k] for k in range(3))) for j in range(3)]
    c = lambda i, j: T[j][i]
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
    _checks.point_array("couple_spread", "couples", couples, supp.index.shape[0])
    return scatter(grid, supp.index, couple_values(supp, couples, grid.h))
