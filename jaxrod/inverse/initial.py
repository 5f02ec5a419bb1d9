"""The initial rod of a fit built from the first observed frame and fitted coefficients: a smooth
centerline through the observed points (3-D, or lifted from a projection with a fitted depth) and the
triads of its parallel-transport (Bishop) frame turned about the tangent by a fitted twist angle.

**Pipeline.** With x the first observed frame, `(Mo, 3)` points (or `(Mo, 2)` on the image plane):

1. `smooth_frame(x, closed)` (host, data only): a least-squares fit of x against the normalized
   arclength σ ∈ [0, 1] of the observed polyline in the basis `curve_basis` (Fourier for a closed
   curve, Chebyshev for an open one), sampled densely at uniform σ.
2. `lift(xy, P, c, closed)` (2-D data only): the 3-D curve P⁺ x(σ) + z(σ) n, with the depth
   z(σ) = Σ_m c_m b_m(σ) along the optical axis n in the basis `depth_basis` (no constant: a shift
   along n is a translation). Its projection P X(σ) is x(σ) exactly, whatever c. `depth_guess` gives a
   start for c (zero depth is a saddle of any projected loss, z → −z being a symmetry).
3. `centerline(dense, M, closed)`: the rod's points evenly spaced in 3-D arclength along the dense
   curve (M points closed, M + 1 open), and Δs = length/M.
4. `bishop_frames(X, closed, axis)` and `triads(X, closed, twist, lk)`: D³ = t_k the unit tangent of
   triad k's edge, D¹ = cos φ_k U_k + sin φ_k (t_k × U_k) with U_k the discrete parallel transport of
   a normal U_0 (minimal rotation across each vertex, `jaxrod.topology`'s transport), D² = D³ × D¹.

`build_rod` chains 2–4 and returns a `jaxrod.Rod`. Steps 2–4 are `jax.numpy` in the fitted
coefficients (depth c, twist coefficients, Lk): they run under `jit`, `grad` and `jacfwd`; what depends
on the data only (σ, bases, P⁺, the reference axis) is computed with NumPy on the host.

**The twist of a closed rod.** Parallel transport around a closed polygon does not come back to its
start: U_M is U_0 turned about t_0 by the holonomy h (`holonomy`). For the discrete minimal-rotation
transport h/2π ≡ Wr(X) (mod 1) to round-off, Wr the writhe of the polygon of the points X
(`jaxrod.topology.writhe`; the discrete form of Fuller's and Călugăreanu's theorem, Fuller, PNAS
68:815 (1971)). The twist angle

    φ_k = 2π (Lk − Wr(X)) k/M + Σ_{m≥1} (α_m cos 2πmk/M + β_m sin 2πmk/M),   k = 0..M−1,

therefore closes the frame exactly for an integer Lk, and then `rod_linking_number(rod)` = Lk (the
ribbon's Gauss linking number, exact for polygons). A real Lk (the continuous relaxation) leaves a
mismatch of 2π(Lk − round Lk) at the seam between triads M−1 and 0; φ is smooth (linear) in Lk either
way. The periodic modes change the twist density, not the total twist.

**The twist of an open rod.** φ(σ_k) = Σ_{m=1..K} c_m T_m(2σ_k − 1) with σ_k = (k + ½)/M the
normalized position of triad k and T_m the Chebyshev polynomials; there is no Lk.

**Gauges.** A constant φ, i.e. one rotation of all triads about their tangents, is not a coefficient
(neither closed nor open): for isotropic bending (a₁ = a₂) it changes no energy and no motion, so it
cannot be fitted. U_0 fixes it: U_0 is the Gram–Schmidt projection of a fixed reference axis on the
plane ⊥ t_0, the axis chosen on the host from the data (`reference_axis`). For 2-D data the axis is
n × P⁺x′(0), perpendicular both to the image normal and to the projected tangent, so it stays ⊥ t_0
whatever the depth: U_0 does not move with c. With a₁ ≠ a₂ the constant is a physical unknown that
these coefficients do not carry. Likewise the start of a closed rod (which observed point is X[0]) is
the first observed point.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks
from ..analysis.topology import _angle_about, _transport, writhe
from ..rod.rod import Rod
from .experiment import PROJECTIONS
from .observations import arclength_positions

__all__ = [
    "curve_basis",
    "smooth_frame",
    "default_modes",
    "dense_sigma",
    "depth_basis",
    "twist_basis",
    "lift",
    "centerline",
    "reference_axis",
    "bishop_frames",
    "holonomy",
    "triads",
    "build_rod",
    "depth_guess",
]

MAX_MODES = 16
"""The largest default number of modes of `smooth_frame` (harmonics closed, Chebyshev degree open)."""

DENSE_FACTOR = 16
"""`smooth_frame` samples the fitted curve at `DENSE_FACTOR · Mo` points by default."""


# ------------------------------------------------------------------------------------------------------
# Bases (NumPy, on the host: they depend on the data's σ only)


def _chebyshev(u: np.ndarray, degrees) -> np.ndarray:
    """T_m(u) for the degrees m in `degrees` (columns), by the three-term recurrence."""
    top = max(degrees, default=0)
    T = [np.ones_like(u), u]
    for _ in range(2, top + 1):
        T.append(2.0 * u * T[-1] - T[-2])
    return np.stack([T[m] for m in degrees], axis=-1) if len(degrees) else np.zeros(u.shape + (0,))


def _harmonics(sigma: np.ndarray, count: int) -> np.ndarray:
    """The first `count` columns of [cos 2πσ, sin 2πσ, cos 4πσ, sin 4πσ, ...]."""
    m = np.arange(1, count // 2 + 2)
    ang = 2.0 * np.pi * sigma[..., None] * m
    pairs = np.stack([np.cos(ang), np.sin(ang)], axis=-1).reshape(sigma.shape + (-1,))
    return pairs[..., :count]


def curve_basis(sigma, closed: bool, modes: int) -> np.ndarray:
    """The design matrix of a smooth curve in the normalized arclength σ (NumPy).

    - closed: the Fourier basis [1, cos 2πσ, sin 2πσ, ..., cos 2π·modes·σ, sin 2π·modes·σ],
      1 + 2·modes columns (σ ∈ [0, 1) periodic);
    - open: the Chebyshev polynomials T_0(u), ..., T_modes(u) of u = 2σ − 1, modes + 1 columns
      (σ ∈ [0, 1]).

    **Arguments:** `sigma` `(N,)`; `closed`; `modes` ≥ 0 (harmonics, or the polynomial degree).

    **Returns:** `(N, 1 + 2·modes)` (closed) or `(N, modes + 1)` (open), float64.
    """
    s = np.asarray(sigma, np.float64)
    if closed:
        return np.concatenate([np.ones(s.shape + (1,)), _harmonics(s, 2 * modes)], axis=-1)
    return _chebyshev(2.0 * s - 1.0, list(range(modes + 1)))


def depth_basis(sigma, closed: bool, k: int) -> np.ndarray:
    """The basis of the depth z(σ) along the optical axis, k functions, without the constant (a shift
    along the optical axis is a translation of the whole rod).

    - closed: cos 2πσ, sin 2πσ, cos 4πσ, sin 4πσ, ... (the first k; harmonic m = ⌈j/2⌉ for column j);
    - open: T_1(u), ..., T_k(u), u = 2σ − 1.

    **Arguments:** `sigma` `(N,)` (the parameter of the smooth fit, `dense_sigma`); `closed`; `k` ≥ 0.

    **Returns:** `(N, k)`, float64 (NumPy).
    """
    s = np.asarray(sigma, np.float64)
    if closed:
        return _harmonics(s, k)
    return _chebyshev(2.0 * s - 1.0, list(range(1, k + 1)))


def twist_basis(M: int, closed: bool, k: int) -> np.ndarray:
    """The basis of the fitted part of the twist angle φ_k at the M triads (see the module docstring).

    - closed: cos 2πmk/M, sin 2πmk/M, m = 1, 2, ... (the first k columns), k = 0..M−1;
    - open: T_m(2σ_k − 1), m = 1..k, σ_k = (k + ½)/M the normalized position of triad k.

    **Returns:** `(M, k)`, float64 (NumPy).
    """
    if closed:
        return _harmonics(np.arange(M) / M, k)
    return _chebyshev(2.0 * (np.arange(M) + 0.5) / M - 1.0, list(range(1, k + 1)))


def dense_sigma(N: int, closed: bool) -> np.ndarray:
    """The uniform σ grid of a dense sampling: j/N, j = 0..N−1 (closed); j/(N−1), j = 0..N−1 (open)."""
    return np.arange(N) / N if closed else np.linspace(0.0, 1.0, N)


def default_modes(Mo: int, closed: bool) -> int:
    """The default number of modes of `smooth_frame` for Mo observed points: ⌊Mo/4⌋, at least 2 and at
    most `MAX_MODES` (16). Closed: 1 + 2⌊Mo/4⌋ ≤ Mo/2 + 1 coefficients per coordinate, so each is fitted
    from about two points (noise is averaged down); open: the degree ⌊Mo/4⌋ stays ≤ 2√Mo for all Mo
    (16 ≤ 2√Mo above Mo = 64), the range in which a least-squares polynomial fit on nearly equispaced
    points is well conditioned."""
    return int(np.clip(Mo // 4, 2, MAX_MODES))


def _check_modes(where: str, modes: int, Mo: int, closed: bool) -> int:
    need = 1 + 2 * modes if closed else modes + 1
    if need > Mo:
        kind = "harmonics (1 + 2·modes coefficients)" if closed else "the degree (modes + 1 coefficients)"
        raise ValueError(
            f"{where}: modes ({kind}) needs at least {need} observed points; got modes = {modes} with "
            f"Mo = {Mo} points."
        )
    return modes


def smooth_frame(x, closed: bool, modes: int | None = None, samples: int | None = None):
    """A smooth curve through one observed frame: least squares in `curve_basis` (NumPy, on the host).

    The observed points x_j `(Mo, d)` (d = 2 or 3, ordered along the rod) get the normalized arclength
    σ_j of their polyline (`arclength_positions`: σ_0 = 0, and σ_{Mo−1} = 1 for an open curve); the
    coefficients C minimize Σ_j |B(σ_j) C − x_j|², B = `curve_basis(σ, closed, modes)`. The curve is
    then sampled at the uniform grid `dense_sigma(samples, closed)`, so its first point is the fit at
    the first observed point (and, open, its last at the last).

    **Arguments:**

    - `x`: `(Mo, d)` observed points, d = 2 (projected) or 3.
    - `closed`: whether the rod is closed (Fourier) or open (Chebyshev).
    - `modes`: harmonics (closed) or degree (open); default `default_modes(Mo, closed)`
      (⌊Mo/4⌋ clipped to [2, 16]). Needs 1 + 2·modes ≤ Mo (closed) or modes + 1 ≤ Mo (open).
    - `samples`: the number N of dense points (default `DENSE_FACTOR`·Mo = 16·Mo). The dense polyline
      is what `centerline` resamples (by C¹ cubic pieces: second order in the dense spacing
      h = length/N for the positions, fourth order for the length; h = length/(16 Mo) by default).

    **Returns:** `(coefficients, dense)`: `(n_basis, d)` coefficients and `(N, d)` dense points.

    **Raises:** `ValueError` for x not `(Mo, 2)` or `(Mo, 3)`, non-finite x, coincident consecutive
    points, or too few points for `modes`.
    """
    w = "smooth_frame"
    x = np.asarray(_checks.float_array(w, "x", x, np.float64))
    if x.ndim != 2 or x.shape[1] not in (2, 3):
        raise ValueError(f"{w}: x must be one frame of points (Mo, 2) or (Mo, 3); got shape {x.shape}.")
    _checks.finite_values(w, "x", x)
    closed = _checks.boolean(w, "closed", closed)
    Mo = x.shape[0]
    if modes is None:
        modes = default_modes(Mo, closed)
    modes = _check_modes(w, _checks.integer(w, "modes", modes, 0), Mo, closed)
    N = DENSE_FACTOR * Mo if samples is None else _checks.integer(w, "samples", samples, 3)
    Y = np.concatenate([x, x[:1]]) if closed else x
    L = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    if np.any(L <= 1e-12 * np.mean(L)):
        j = int(np.flatnonzero(L <= 1e-12 * np.mean(L))[0])
        raise ValueError(
            f"{w}: x has coincident consecutive points {j} and {(j + 1) % Mo}: their arclength position "
            "is undefined."
        )
    sigma = arclength_positions(x, closed)
    C, *_ = np.linalg.lstsq(curve_basis(sigma, closed, modes), x, rcond=None)
    dense = curve_basis(dense_sigma(N, closed), closed, modes) @ C
    return C, dense


# ------------------------------------------------------------------------------------------------------
# The centerline (jax.numpy in the fitted depth)


def _host_array(where: str, name: str, value) -> np.ndarray:
    """A data array as float64 NumPy (host): `ValueError` for a traced value, `TypeError` for one that is
    not an array of real numbers (`_checks.float_array`'s message)."""
    if _checks.is_traced(value):
        raise ValueError(
            f"{where}: {name} must be data (NumPy, not traced inside jit/grad); got {_checks.show(value)}."
        )
    if isinstance(value, np.ndarray) and np.issubdtype(value.dtype, np.floating):
        return value.astype(np.float64, copy=False)
    return np.asarray(_checks.float_array(where, name, value, np.float64))


def _projection(P) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, P⁺ = Pᵀ(PPᵀ)⁻¹, n = p₁ × p₂/|p₁ × p₂|) of a `(2, 3)` projection (NumPy)."""
    P = np.asarray(P, np.float64)
    pinv = P.T @ np.linalg.inv(P @ P.T)
    n = np.cross(P[0], P[1])
    return P, pinv, n / np.linalg.norm(n)


def lift(
    xy: Float[Array, "N 2"], P, depth: Float[Array, " k"] | None, closed: bool, sigma=None
) -> Float[Array, "N 3"]:
    """A 3-D curve from its projection: X(σ) = P⁺ x(σ) + z(σ) n, z = `depth_basis(σ, closed, k)` · c.

    P `(2, 3)` maps lab points to the image plane (rows: the image axes in lab coordinates; `"xy"` is
    [[1, 0, 0], [0, 1, 0]]), P⁺ = Pᵀ(PPᵀ)⁻¹ its pseudo-inverse and n = p₁ × p₂/|p₁ × p₂| the unit normal
    of the image plane (P n = 0), so P X(σ) = x(σ) exactly for every c: the depth is what a projection
    does not see. `jax.numpy` in `xy` and `depth` (differentiable; P and σ are host data).

    **Arguments:** `xy` `(N, 2)` dense projected points (`smooth_frame`'s); `P` `(2, 3)`; `depth`
    `(k,)` coefficients c (or `None`: z = 0); `closed`; `sigma` `(N,)` the parameter of the points
    (default `dense_sigma(N, closed)`, the grid of `smooth_frame`).

    **Returns:** `(N, 3)` points.
    """
    _, pinv, n = _projection(P)
    xy = jnp.asarray(xy)
    base = xy @ jnp.asarray(pinv.T, xy.dtype)
    if depth is None or np.shape(depth)[0] == 0:
        return base
    depth = jnp.asarray(depth)
    N = xy.shape[0]
    s = dense_sigma(N, closed) if sigma is None else np.asarray(sigma, np.float64)
    B = jnp.asarray(depth_basis(s, closed, depth.shape[0]), depth.dtype)
    return base + (B @ depth)[:, None] * jnp.asarray(n, depth.dtype)


def _hermite(Y, closed: bool):
    """The C¹ piecewise-cubic curve through the dense points: `(Z, T, L)` with Z the `(n + 1, 3)` vertices
    (closed: Y and Y[0] again), L `(n,)` the chords and T `(n + 1, 3)` the vertex tangents dX/du, u the
    cumulative chord length (the derivative of the parabola through each vertex and its neighbours,
    one-sided at the ends of an open curve: second order in the chord)."""
    Z = jnp.concatenate([Y, Y[:1]]) if closed else Y
    seg = Z[1:] - Z[:-1]
    L = jnp.sqrt(jnp.sum(seg**2, axis=-1))
    Dq = seg / L[:, None]  # the divided differences on each chord
    if closed:
        Lp, Dp = jnp.roll(L, 1), jnp.roll(Dq, 1, axis=0)  # the chord before each vertex
        T = (L[:, None] * Dp + Lp[:, None] * Dq) / (L + Lp)[:, None]
        T = jnp.concatenate([T, T[:1]])
    else:
        inner = (L[1:, None] * Dq[:-1] + L[:-1, None] * Dq[1:]) / (L[1:] + L[:-1])[:, None]
        first = Dq[0] + L[0] * (Dq[0] - Dq[1]) / (L[0] + L[1])
        last = Dq[-1] + L[-1] * (Dq[-1] - Dq[-2]) / (L[-2] + L[-1])
        T = jnp.concatenate([first[None], inner, last[None]])
    return Z, T, L


# 3-point Gauss–Legendre nodes and weights on [0, 1] (exact for polynomials of degree 5).
_GAUSS_W = np.array([0.5 - np.sqrt(0.15), 0.5, 0.5 + np.sqrt(0.15)])
_GAUSS_A = np.array([5.0, 8.0, 5.0]) / 18.0


def _hermite_length(Z, T, L):
    """The length of the C¹ cubic curve of `_hermite` (3-point Gauss–Legendre on each piece)."""
    w = jnp.asarray(_GAUSS_W, Z.dtype)[:, None, None]
    # d/dw of the Hermite cubic on each piece, at the 3 nodes: (3, n, 3).
    d = (
        (6 * w**2 - 6 * w) * Z[None, :-1]
        + (3 * w**2 - 4 * w + 1) * (L[:, None] * T[:-1])[None]
        + (6 * w - 6 * w**2) * Z[None, 1:]
        + (3 * w**2 - 2 * w) * (L[:, None] * T[1:])[None]
    )
    speed = jnp.sqrt(jnp.sum(d**2, axis=-1))
    return jnp.sum(jnp.asarray(_GAUSS_A, Z.dtype) @ speed)


def _resample_c1(Y, sigma, closed: bool):
    """`(points, length)`: the points at the fractions `sigma` of the cumulative chord length along the
    C¹ cubic of `_hermite`, and that cubic's length. This is `resample` with the straight pieces
    replaced by cubic Hermite pieces with the vertex tangents T: a point moves with a continuous
    derivative when it crosses a vertex, so the map from Y to the points is C¹."""
    Z, T, L = _hermite(Y, closed)
    c = jnp.concatenate([jnp.zeros((1,), Y.dtype), jnp.cumsum(L)])
    s = sigma * c[-1]
    k = jnp.searchsorted(jax.lax.stop_gradient(c), jax.lax.stop_gradient(s), side="right") - 1
    k = jnp.clip(k, 0, L.shape[0] - 1)
    w = ((s - c[k]) / L[k])[:, None]
    h00, h10 = 2 * w**3 - 3 * w**2 + 1, w**3 - 2 * w**2 + w
    h01, h11 = -2 * w**3 + 3 * w**2, w**3 - w**2
    Lk = L[k][:, None]
    X = h00 * Z[k] + h10 * Lk * T[k] + h01 * Z[k + 1] + h11 * Lk * T[k + 1]
    return X, _hermite_length(Z, T, L)


def centerline(dense: Float[Array, "N 3"], nodes: int, closed: bool):
    """A rod's centerline points evenly spaced along a dense curve in 3-D, and its Δs.

    The dense points Y_j (closed: and back to Y_0) are joined by the C¹ piecewise-cubic Hermite curve
    whose tangent at each point is that of the parabola through it and its neighbours, parametrized by
    the cumulative chord length u (total S). The rod's points sit at u = S·σ with σ = k/M, k = 0..M−1
    (closed: M points, the first at dense[0]) or σ = j/M, j = 0..M (open: M + 1 points from dense[0]
    to dense[−1]). This is `jaxrod.inverse.observations.resample` with cubic pieces in place of
    straight ones: with straight pieces the points lie up to κh²/8 off the curve (h the dense spacing)
    and the map has kinks (its derivative jumps by a relative κh whenever a point crosses a dense
    vertex, which central differences see, systematically so when M divides N); with the cubic pieces
    the points lie on a curve O(h³) from the smooth one and the map is continuously differentiable.

    Δs = S_c/M, S_c the length of the cubic curve (3-point Gauss–Legendre on each piece), as in
    `jaxrod.ring` (Δs = 2πR/M) and `jaxrod.straight` (M + 1 points spanning the length, Δs = length/M;
    `Rod.length` = MΔs): the rod is unstretched along the curve. The points are evenly spaced in the
    chord length u, which differs from the arclength by relative O(κ²h²) variations; the rod's edges
    (chords of the curve) are shorter than Δs by the relative O(κ²Δs²/24).

    **Arguments:** `dense` `(N, 3)`; `nodes` M, the number of triads; `closed`. `jax.numpy` in `dense`.

    **Returns:** `(X, ds)`: `(M, 3)` (closed) or `(M + 1, 3)` (open) points and the scalar Δs.
    """
    dense = jnp.asarray(dense)
    M = int(nodes)
    sigma = np.arange(M) / M if closed else np.arange(M + 1) / M
    X, S = _resample_c1(dense, jnp.asarray(sigma, dense.dtype), closed)
    return X, S / M


# ------------------------------------------------------------------------------------------------------
# The frames (jax.numpy in the points and the twist coefficients)


def _tangents(X, closed: bool):
    e = X - jnp.roll(X, 1, axis=0) if closed else X[1:] - X[:-1]
    return e / jnp.linalg.norm(e, axis=-1, keepdims=True)


def reference_axis(tangent, normal=None) -> np.ndarray:
    """The reference axis a of U_0 (NumPy, on the host; a gauge, see the module docstring).

    With the image normal n (2-D data, `normal`): a = n × t/|n × t|, t the projected tangent at the
    first triad, so a ⊥ n and a ⊥ t, hence a ⊥ every lift t + z′n of t: U_0 = a whatever the depth.
    Without (3-D data): a = e × t/|e × t|, e the coordinate axis least aligned with t.

    **Arguments:** `tangent` `(3,)` (need not be unit); `normal` `(3,)` or `None`.

    **Returns:** `(3,)` unit vector ⊥ `tangent`.
    """
    t = np.asarray(tangent, np.float64)
    t = t / np.linalg.norm(t)
    e = np.eye(3)[np.argmin(np.abs(t))] if normal is None else np.asarray(normal, np.float64)
    a = np.cross(e, t)
    return a / np.linalg.norm(a)


def _default_axis(t0):
    """`reference_axis(t0)` in `jax.numpy` (works on traced tangents; piecewise constant in the axis e)."""
    e = jnp.eye(3, dtype=t0.dtype)[jnp.argmin(jnp.abs(t0))]
    a = jnp.cross(e, t0)
    return a / jnp.linalg.norm(a)


def bishop_frames(X: Float[Array, "Mx 3"], closed: bool, axis=None):
    """Unit tangents t_k of the triads' edges and the parallel-transport (Bishop) normals U_k.

    t_k ∝ X[k] − X[k−1] (closed, indices mod M) or X[k+1] − X[k] (open): the D³ of triad k (`Rod.edges`).
    U_0 = (a − (a·t_0)t_0)/|…| (Gram–Schmidt of the reference axis a), then U_{k+1} = R_k U_k with R_k
    the minimal rotation taking t_k to t_{k+1} (discrete parallel transport, `lax.scan`; each U is
    re-projected ⊥ t and normalized, which changes it only at round-off). `jax.numpy` in X.

    **Arguments:** `X` `(M, 3)` (closed) or `(M + 1, 3)` (open) points; `closed`; `axis` `(3,)` the
    reference axis (default: `reference_axis(t_0)`, evaluated in `jax.numpy` so that it also works on
    traced X — a gauge, module docstring).

    **Returns:** `(t, U)`, both `(M, 3)`.
    """
    X = jnp.asarray(X)
    t = _tangents(X, closed)
    a = _default_axis(t[0]) if axis is None else jnp.asarray(axis, X.dtype)
    u0 = a - jnp.dot(a, t[0]) * t[0]
    u0 = u0 / jnp.linalg.norm(u0)

    def step(u, pair):
        t_from, t_to = pair
        v = _transport(t_from, t_to, u)
        v = v - jnp.dot(v, t_to) * t_to
        v = v / jnp.linalg.norm(v)
        return v, v

    _, rest = jax.lax.scan(step, u0, (t[:-1], t[1:]))
    return t, jnp.concatenate([u0[None], rest])


def holonomy(X: Float[Array, "M 3"]) -> Float[Array, ""]:
    """The holonomy h ∈ (−π, π] of discrete parallel transport around the closed polygon X: the angle,
    right-handed about t_0, from U_0 to U_M, the transport of U_{M−1} from t_{M−1} back to t_0
    (independent of U_0). h/2π ≡ `writhe(X)` (mod 1) to round-off (the discrete Fuller theorem)."""
    t, U = bishop_frames(X, True)
    UM = _transport(t[-1], t[0], U[-1])
    return _angle_about(t[0], U[0], UM)


def triads(X: Float[Array, "Mx 3"], closed: bool, twist=None, lk=None, axis=None) -> Float[Array, "M 3 3"]:
    """The triads of the points X: the Bishop frame turned about the tangent by the twist angle φ_k.

        D¹_k = cos φ_k U_k + sin φ_k (t_k × U_k),   D²_k = t_k × D¹_k,   D³_k = t_k,

    orthonormal and right-handed (D¹ × D² = D³) to round-off, with (module docstring)

    - closed: φ_k = 2π(Lk − Wr(X)) k/M + `twist_basis(M, True, K)` · c, Wr = `writhe(X)`;
    - open: φ_k = `twist_basis(M, False, K)` · c (Chebyshev T_1..T_K at σ_k = (k + ½)/M; no Lk).

    `jax.numpy` in X, c and Lk (differentiable; smooth in a real Lk).

    **Arguments:** `X` `(M, 3)` (closed) or `(M + 1, 3)` (open); `closed`; `twist` `(K,)` coefficients
    c (or `None`: K = 0); `lk` the linking number (closed only; required there); `axis` the reference
    axis of U_0 (`bishop_frames`).

    **Returns:** `(M, 3, 3)` triads, rows D¹, D², D³.

    **Raises:** `ValueError` for a closed rod without `lk` or an open rod with one.
    """
    w = "triads"
    if closed and lk is None:
        raise ValueError(f"{w}: lk (the linking number) is needed for a closed rod; got None.")
    if not closed and lk is not None:
        raise ValueError(f"{w}: lk applies to closed rods only (an open rod has no linking number).")
    X = jnp.asarray(X)
    t, U = bishop_frames(X, closed, axis)
    M = t.shape[0]
    phi = jnp.zeros((M,), X.dtype)
    if closed:
        ramp = jnp.asarray(np.arange(M) / M, X.dtype)
        phi = phi + 2.0 * jnp.pi * (jnp.asarray(lk, X.dtype) - writhe(X)) * ramp
    if twist is not None and np.shape(twist)[0] > 0:
        c = jnp.asarray(twist)
        phi = phi + jnp.asarray(twist_basis(M, closed, c.shape[0]), c.dtype) @ c
    d1 = jnp.cos(phi)[:, None] * U + jnp.sin(phi)[:, None] * jnp.cross(t, U)
    d2 = jnp.cross(t, d1)
    return jnp.stack([d1, d2, t], axis=-2)


# ------------------------------------------------------------------------------------------------------
# The rod


def build_rod(
    dense,
    closed: bool,
    nodes: int,
    *,
    P=None,
    depth=None,
    twist=None,
    lk=None,
    ds=None,
    axis=None,
) -> Rod:
    """The initial rod from a dense smooth curve (`smooth_frame`'s) and the fitted coefficients.

    3-D data (`P=None`): the curve is `dense` `(N, 3)`; 2-D data: `dense` `(N, 2)` is lifted,
    `lift(dense, P, depth, closed)`. Then X, Δs = `centerline(curve, nodes, closed)` and
    D = `triads(X, closed, twist, lk, axis)`. Works under `jit`, `grad`, `jacfwd` with traced `depth`,
    `twist`, `lk` (and `ds`): the `Rod` checks skip traced values (`Rod.__check_init__`).

    **Arguments:**

    - `dense`: `(N, 3)` or, with `P`, `(N, 2)` points at the uniform grid `dense_sigma(N, closed)`:
      data (host, not traced).
    - `closed`: closed ring or open rod.
    - `nodes`: M, the number of triads (≥ 3 closed, ≥ 1 open).
    - `P`: `(2, 3)` projection of 2-D data (rows: image axes in lab coordinates), or `None`.
    - `depth`: `(k,)` depth coefficients (`depth_basis`; 2-D data only; `None`: zero depth).
    - `twist`: `(K,)` twist coefficients (`twist_basis`; `None`: none).
    - `lk`: the linking number (closed: required, integer or real; open: must be `None`).
    - `ds`: Δs of the rod (default: the curve's length/M, `centerline`); give the scene's Δs to keep
      the material length.
    - `axis`: the reference axis of U_0 (default `reference_axis` from the data: a gauge).

    **Returns:** a `jaxrod.Rod` (M points closed, M + 1 open).

    **Raises:** `ValueError` for a `dense` of the wrong shape for `P`, `depth` without `P`, too few
    `nodes`, a missing `lk` (closed) or an `lk` for an open rod.
    """
    w = "build_rod"
    closed = _checks.boolean(w, "closed", closed)
    M = _checks.integer(w, "nodes", nodes, 3 if closed else 1)
    # `dense` is host data, or (with `axis` given: the one host-side use) an array traced as data of a
    # compiled fit, so that a new data set does not recompile it.
    x = dense if (axis is not None and _checks.is_traced(dense)) else _host_array(w, "dense", dense)
    d = 3 if P is None else 2
    if x.ndim != 2 or x.shape[1] != d or x.shape[0] < 3:
        what = "(N, 3) points (3-D data, P=None)" if P is None else "(N, 2) projected points (with P)"
        raise ValueError(f"{w}: dense must be {what}, N ≥ 3; got shape {x.shape}.")
    if P is None and depth is not None:
        raise ValueError(f"{w}: depth applies to projected data only (give P); got P=None.")
    if closed and lk is None:
        raise ValueError(f"{w}: lk (the linking number) is needed for a closed rod; got None.")
    if not closed and lk is not None:
        raise ValueError(f"{w}: lk applies to closed rods only (an open rod has no linking number).")
    if P is None:
        curve = jnp.asarray(x)
        a = axis if axis is not None else reference_axis(x[0] - x[-1] if closed else x[1] - x[0])
    else:
        Pm = PROJECTIONS[P] if isinstance(P, str) and P in PROJECTIONS else P
        Pm = _host_array(w, "P", Pm)
        if Pm.shape != (2, 3) or not np.all(np.isfinite(Pm)) or np.linalg.matrix_rank(Pm) < 2:
            raise ValueError(
                f"{w}: P must be a (2, 3) projection matrix of rank 2 (rows: the image axes in lab "
                f"coordinates) or 'xy'; got {_checks.show(P)}."
            )
        Pm, pinv, n = _projection(Pm)
        curve = lift(x, Pm, depth, closed)
        if axis is None:
            a = reference_axis((x[0] - x[-1] if closed else x[1] - x[0]) @ pinv.T, n)
        else:
            a = axis
    X, length_ds = centerline(curve, M, closed)
    D = triads(X, closed, twist, lk, a)
    return Rod(X, D, length_ds if ds is None else ds, closed=closed)


# ------------------------------------------------------------------------------------------------------
# A starting depth


def depth_guess(xy, P, closed: bool, length: float, k: int) -> np.ndarray:
    """A starting guess of the depth coefficients: the lifted curve's 3-D length equals `length`.

    Zero depth is a saddle of any loss of the projection (z → −z maps a lift onto its mirror image with
    the same projection), so a fit must not start there. The guess tilts the in-plane curve
    Y = P⁺ x about an axis of its second-moment ellipse through its centroid c, z = α f:

    - closed: f = (Y − c)·e_minor, a tilt about the major axis. For a ring seen obliquely (an ellipse
      with semi-axes R and R cos θ) this is the exact lift, α = tan θ;
    - open: f = (Y − c)·e_major, a tilt about the minor axis (the foreshortening of a nearly straight
      rod lies along its extent).

    f is projected by least squares on `depth_basis` (with a constant column, then dropped), and α > 0
    is found by root-finding so that the length of the lifted dense polyline equals `length` (it grows
    monotonically with |α|). The mirror image −α gives the same projection and length: the sign is
    not determined by the data, and this returns α > 0 with the axes' signs fixed (the largest
    component of each e positive). If the projected length is already ≥ `length` (a planar rod in the
    image plane, or noise), zero depth is returned.

    **Arguments:** `xy` `(N, 2)` dense projected points (`smooth_frame`'s); `P` `(2, 3)`; `closed`;
    `length` the rod's 3-D length (known from the scene, MΔs); `k` the number of depth coefficients.

    **Returns:** `(k,)` coefficients (NumPy float64).
    """
    from scipy.optimize import brentq

    w = "depth_guess"
    xy = np.asarray(_checks.float_array(w, "xy", xy, np.float64))
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"{w}: xy must be dense projected points (N, 2); got shape {xy.shape}.")
    length = _checks.real(w, "length", length, positive=True)
    k = _checks.integer(w, "k", k, 0)
    _, pinv, n = _projection(P)
    if k == 0:
        return np.zeros(0)
    N = xy.shape[0]
    s = dense_sigma(N, closed)
    Y = xy @ pinv.T
    c = Y.mean(axis=0)
    _, V = np.linalg.eigh((Y - c).T @ (Y - c))
    e = V[:, 1] if closed else V[:, 2]  # eigh: ascending; V[:, 0] ≈ n
    e = e if e[np.argmax(np.abs(e))] > 0 else -e
    f = (Y - c) @ e
    B = depth_basis(s, closed, k)
    g = np.linalg.lstsq(np.concatenate([np.ones((N, 1)), B], axis=1), f, rcond=None)[0][1:]
    zg = B @ g

    def excess(alpha):
        Z = Y + alpha * zg[:, None] * n
        Z = np.concatenate([Z, Z[:1]]) if closed else Z
        return np.sum(np.linalg.norm(np.diff(Z, axis=0), axis=1)) - length

    if excess(0.0) >= 0 or not np.any(np.abs(zg) > 0):
        return np.zeros(k)
    hi = 1.0
    while excess(hi) < 0:
        hi *= 2.0
        if hi > 1e12:
            return np.zeros(k)
    alpha = brentq(excess, 0.0, hi, xtol=1e-14, rtol=1e-14)
    return alpha * g
