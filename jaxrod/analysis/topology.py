"""Topology of closed rods: linking number, writhe and twist (Călugăreanu–White–Fuller), and the Fourier
modes of a ring's deviation from a circle (Michell's instability).

**Lk = Tw + Wr.** A closed rod is a ribbon: its centerline C and the curve C + ε D¹ traced by the tip
of the first director. Three numbers describe it:

- the *linking number* Lk of C with C + ε D¹ (for small ε), Gauss's double integral

      Lk(X, Y) = (1/4π) ∮∮ (X − Y)·(dX × dY) / |X − Y|³,

  an integer, the number of turns the ribbon edge makes around the centerline;
- the *writhe* Wr of C alone, the same integral with Y = X (a property of the centerline only, not an
  integer: how much the centerline coils on itself);
- the *twist* Tw = (1/2π) ∮ (U × U′)·T ds of the unit normal U (the component of D¹ normal to the
  tangent T), the number of turns of D¹ about the tangent, measured against parallel transport.

Călugăreanu's theorem (Călugăreanu 1959; White, Amer. J. Math. 91:693 (1969); Fuller, PNAS 68:815
(1971)) states Lk = Tw + Wr. Lk is a *topological invariant*: it is constant under any continuous motion
of the rod during which the centerline does not pass through itself (and the ribbon stays embedded,
i.e. D¹ never becomes tangent), because the integer-valued Gauss integral can only jump when C and
C + ε D¹ intersect. A smooth dynamics — elastic relaxation, motion in a fluid — therefore conserves Lk
while it exchanges twist for writhe: this is what happens when a twisted ring buckles out of plane
(Michell's instability; `mode_amplitudes` measures the buckled shape). A change of Lk in a simulation
means the rod passed through itself (or the time step was too large to resolve the motion).

**Discretization.** Everything is exact for polygons, so no quadrature error enters Lk or Wr:

- `linking_number` and `writhe` sum, over pairs of straight edges, the exact Gauss integral of the pair:
  ±Ω/(4π), Ω the area of the spherical quadrilateral swept by the unit vector between the two edges
  (Banchoff, Indiana Univ. Math. J. 25:1171 (1976); Klenin & Langowski, Biopolymers 54:307 (2000)).
  Ω is computed as the sum of the solid angles of two planar triangles by the formula of Van Oosterom &
  Strackee, IEEE Trans. Biomed. Eng. 30:125 (1983), with `atan2` (no `arcsin` of clipped normals).
- `twist` is the rotation of D¹ relative to discrete parallel transport along the centerline polygon
  through the triad points (see its docstring). With this definition the discrete ribbon obeys
  Călugăreanu's theorem *exactly*: for a closed rod, `twist(rod) + writhe(A)` equals the integer
  `rod_linking_number(rod)` to round-off (A the polygon of `ribbon`), whatever the resolution, while
  Tw and Wr separately converge at second order in Δs to those of the smooth rod.

All functions are written with `jax.numpy` for one configuration; use `jax.vmap` over the frames of a
trajectory. The dtype follows the input.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from .. import _checks
from ..rod.rod import Rod

__all__ = [
    "linking_number",
    "writhe",
    "twist",
    "ribbon",
    "rod_linking_number",
    "mode_amplitudes",
]


def _dot(a, b):
    return jnp.sum(a * b, axis=-1)


def _safe_norm(v, valid):
    """|v| where `valid`, 1 elsewhere: finite values and gradients for the masked-out pairs."""
    return jnp.sqrt(jnp.where(valid, _dot(v, v), 1.0))


def _segment_pair_gauss(p1, e, p3, f, valid):
    """Exact Gauss integral (1/4π) ∫∫ (x − y)·(dx × dy)/|x − y|³ over the segments x = p1 + s e and
    y = p3 + t f, s, t ∈ [0, 1] (broadcasting over the leading axes); 0 where `valid` is False.

    With r(s, t) = y − x, the unit vector r/|r| sweeps the spherical quadrilateral with vertices
    a = p3 − p1, b = a + f, c = a + f − e, d = a − e (these form a planar parallelogram, a + c = b + d, so
    the quadrilateral is convex and lies in a hemisphere). The Jacobian of (s, t) ↦ r/|r| is
    |r·(e × f)|/|r|³ and the integrand is (x − y)·(e × f)/|r|³ = −a·(e × f)/|r|³, of constant sign, so
    the integral is −Ω/(4π) with Ω the signed area of the quadrilateral, oriented by a·(e × f). Split
    along the diagonal a–c, Ω = Ω(a, b, c) + Ω(a, c, d), each by Van Oosterom & Strackee (1983):

        tan(Ω(a, b, c)/2) = a·(b × c) / (|a||b||c| + (a·b)|c| + (a·c)|b| + (b·c)|a|),

    and both triple products equal a·(e × f), computed from the edge vectors without cancellation.
    """
    a = p3 - p1
    b = a + f
    c = b - e
    d = a - e
    la, lb, lc, ld = (_safe_norm(v, valid) for v in (a, b, c, d))
    num = _dot(a, jnp.cross(e, f))
    num = jnp.where(valid, num, 0.0)
    den_abc = la * lb * lc + _dot(a, b) * lc + _dot(a, c) * lb + _dot(b, c) * la
    den_acd = la * lc * ld + _dot(a, c) * ld + _dot(a, d) * lc + _dot(c, d) * la
    den_abc = jnp.where(valid, den_abc, 1.0)
    den_acd = jnp.where(valid, den_acd, 1.0)
    omega = 2.0 * (jnp.arctan2(num, den_abc) + jnp.arctan2(num, den_acd))
    return jnp.where(valid, -omega / (4.0 * jnp.pi), 0.0)


def linking_number(X: Float[Array, "P 3"], Y: Float[Array, "Q 3"]) -> Float[Array, ""]:
    """Gauss linking number of two closed polygons, exact for polygons.

    The polygons have edges X[k] → X[k+1] and Y[l] → Y[l+1] (indices mod P and mod Q). The Gauss
    integral

        Lk(X, Y) = (1/4π) ∮∮ (X − Y)·(dX × dY) / |X − Y|³

    is summed over all P·Q edge pairs, each pair integrated exactly as −Ω/(4π), Ω the signed solid angle
    of the spherical quadrilateral swept by the direction between the two edges (Banchoff 1976; Klenin
    & Langowski, Biopolymers 54:307–317 (2000), eq. 14; evaluated with the triangle formula of Van
    Oosterom & Strackee 1983, see the module docstring). For disjoint polygons the result is an integer
    up to round-off (≈ 1e-13 in float64 for a few hundred edges). With this (standard) sign convention Lk is
    the signed number of times Y crosses a surface bounded by X, oriented by the right-hand rule: the
    Hopf link of the circles (cos t, sin t, 0) and (1 + cos t, 0, sin t) has Lk = −1 (Y crosses the disc
    of X downwards), and the ribbon of a ring with k right-handed turns of twist has Lk = +k.
    Lk(Y, X) = Lk(X, Y); reversing one polygon changes the sign.

    **Arguments:**

    - `X`: `(P, 3)` vertices of the first closed polygon (P ≥ 2).
    - `Y`: `(Q, 3)` vertices of the second closed polygon (Q ≥ 2), disjoint from the first.

    **Returns:** the linking number, a scalar of the inputs' dtype (an integer-valued float).
    """
    _checks.point_array("linking_number", "X", X)
    _checks.point_array("linking_number", "Y", Y)
    eX = jnp.roll(X, -1, axis=-2) - X
    eY = jnp.roll(Y, -1, axis=-2) - Y
    valid = jnp.ones((X.shape[-2], Y.shape[-2]), dtype=bool)
    G = _segment_pair_gauss(X[:, None, :], eX[:, None, :], Y[None, :, :], eY[None, :, :], valid)
    return jnp.sum(G)


def writhe(X: Float[Array, "M 3"]) -> Float[Array, ""]:
    """Writhe of a closed polygon, exact for polygons.

        Wr = (1/4π) ∮∮_{s≠t} (X(s) − X(t))·(X′(s) × X′(t)) / |X(s) − X(t)|³ ds dt
           = Σ_{i≠j} G(eᵢ, eⱼ),

    with eᵢ the edge X[i] → X[i+1] (indices mod M) and G the exact Gauss integral over a pair of edges
    used by `linking_number` (Klenin & Langowski, Biopolymers 54:307–317 (2000), eqs. 13–16). A pair of
    adjacent edges (and an edge with itself) lies in one plane, where the integrand vanishes, so those
    pairs contribute exactly zero and are skipped. Wr is invariant under rotations, translations,
    scalings and reversal of the orientation, changes sign under a mirror reflection, and is 0 for a
    planar polygon. All M² pairs are evaluated at once (vectorized; O(M²) memory and work).

    **Arguments:**

    - `X`: `(M, 3)` vertices of a closed polygon without self-intersections.

    **Returns:** the writhe, a scalar of the input's dtype.
    """
    _checks.point_array("writhe", "X", X)
    M = X.shape[-2]
    e = jnp.roll(X, -1, axis=-2) - X
    i = jnp.arange(M)
    gap = (i[None, :] - i[:, None]) % M
    valid = (gap != 0) & (gap != 1) & (gap != M - 1)
    G = _segment_pair_gauss(X[:, None, :], e[:, None, :], X[None, :, :], e[None, :, :], valid)
    return jnp.sum(G)


def _transport(t_from, t_to, v):
    """Apply the minimal rotation taking the unit vector `t_from` to `t_to` (discrete parallel transport
    across a vertex) to `v`: R v = c v + w × v + (w·v) w/(1 + c), c = t_from·t_to, w = t_from × t_to."""
    c = _dot(t_from, t_to)
    w = jnp.cross(t_from, t_to)
    return c[..., None] * v + jnp.cross(w, v) + (_dot(w, v) / (1.0 + c))[..., None] * w


def _angle_about(t, u, v):
    """Signed angle from the projection of `u` to that of `v` on the plane ⊥ the unit vector `t`, in
    (−π, π], right-handed about `t`. The components along t drop out of t·(u × v)."""
    return jnp.arctan2(_dot(t, jnp.cross(u, v)), _dot(u, v) - _dot(u, t) * _dot(v, t))


def twist(rod: Rod) -> Float[Array, ""]:
    """Total twist Tw (in turns) of the ribbon of a rod: D¹ at the triad points about the centerline.

    The centerline is the polygon through the triad points Pₖ = `rod.triad_points()` with unit edge
    tangents Tₖ₊½ = (Pₖ₊₁ − Pₖ)/|Pₖ₊₁ − Pₖ|; the normal field is Uₖ = D¹(sₖ) at the vertices. Along an
    edge the tangent is constant and parallel transport is the identity in the normal plane; across the
    vertex k it is the minimal rotation Rₖ taking Tₖ₋½ to Tₖ₊½. The twist is the total angle by which
    the normal turns relative to this transport, divided by 2π:

        2π Tw = Σₖ ∠_{Tₖ₊½}(Uₖ, Uₖ₊₁)  +  Σₖ ∠_{Tₖ₊½}(Rₖ Uₖ, Uₖ),

    with ∠_T(u, v) ∈ (−π, π] the angle, right-handed about T, from the projection of u to that of v on
    the plane ⊥ T (`atan2`). The first sum is the rotation of D¹ along the links, the second the small
    correction at the vertices where D¹ (nearly ⊥ D³, not exactly ⊥ either edge) is re-projected after
    the tangent turns. This is exactly the twist (1/2π)∮ (U × U′)·T ds of the piecewise-smooth normal
    field that linearly interpolates D¹ along each edge of the polygon, i.e. of the ribbon whose
    edge is `ribbon(rod)[1]`; hence for a closed rod White's formula holds exactly for the discrete
    objects, `twist(rod) + writhe(P) == rod_linking_number(rod)` to round-off. As an approximation of
    the twist of a smooth rod sampled at the triads it is second order, O(Δs²) (the polygon through
    the triad points is itself an O(Δs²) approximation of the centerline). It needs a resolved rod:
    D¹ not parallel to an edge, and neighbouring normals turned by less than π.

    A ring with `twist` = k integer turns gives exactly k (to round-off). For an open rod
    (`closed=False`) the sums run over the M − 1 links and the M − 2 interior vertices (the twist
    between the first and the last triad).

    **Arguments:**

    - `rod`: a `Rod` (one configuration; `jax.vmap` over a batch).

    **Returns:** Tw in turns, a scalar of the rod's dtype.
    """
    _checks.instance("twist", "rod", rod, Rod, "jaxrod.Rod")
    P = rod.triad_points()
    U = rod.D[..., 0, :]
    if rod.closed:
        e = jnp.roll(P, -1, axis=-2) - P  # edge k+½: P[k] → P[k+1]
        T = e / jnp.linalg.norm(e, axis=-1, keepdims=True)
        edge = _angle_about(T, U, jnp.roll(U, -1, axis=-2))
        T_prev = jnp.roll(T, 1, axis=-2)  # edge k−½ arriving at vertex k
        vertex = _angle_about(T, _transport(T_prev, T, U), U)
        total = jnp.sum(edge) + jnp.sum(vertex)
    else:
        e = P[1:] - P[:-1]
        T = e / jnp.linalg.norm(e, axis=-1, keepdims=True)
        edge = _angle_about(T, U[:-1], U[1:])
        Ui = U[1:-1]
        vertex = _angle_about(T[1:], _transport(T[:-1], T[1:], Ui), Ui)
        total = jnp.sum(edge) + jnp.sum(vertex)
    return total / (2.0 * jnp.pi)


def _require_closed(rod: Rod, name: str):
    if not rod.closed:
        raise ValueError(f"{name}: the linking number needs a closed rod (closed=True).")


def ribbon(rod: Rod, eps=None) -> tuple[Float[Array, "M 3"], Float[Array, "M 3"]]:
    """The two closed polygons of a closed rod's ribbon: its centerline and the edge traced by D¹.

        A = Pₖ (the triad points, `rod.triad_points()`),   B = Pₖ + ε D¹(sₖ).

    `linking_number(A, B)` is the rod's Lk and `writhe(A)` its Wr; `twist(rod)` uses the same polygon A.

    **Choice of ε.** Lk(A, B) is the framing integer Tw + Wr as long as the strip of quadrilaterals
    between A and B is embedded: ε must be smaller than the polygon's radius of curvature (≫ Δs for a
    resolved rod) and than half the distance between non-neighbouring stretches of the rod (≳ the rod's
    thickness, itself ≳ Δs in an immersed-boundary model). The default ε = 0.1 Δs satisfies both with a
    margin of about ten even for a rod in near self-contact, and since the pair formula is exact and
    scale-invariant, a small ε costs no accuracy (the integer is found to ≈ 1e-12 for ε/Δs ~ 1e-3).
    For a ring of radius R with k turns of twist, any 0 < ε < R gives Lk = k.

    **Arguments:**

    - `rod`: a closed `Rod`.
    - `eps`: the offset ε (default `0.1 * rod.ds`).

    **Returns:** `(A, B)`, two `(M, 3)` arrays.

    **Raises:** `ValueError` for an open rod.
    """
    _require_closed(rod, "ribbon")
    if eps is None:
        eps = 0.1 * rod.ds
    A = rod.triad_points()
    B = A + jnp.asarray(eps, A.dtype)[..., None, None] * rod.D[..., 0, :]
    return A, B


def rod_linking_number(rod: Rod, eps=None) -> Float[Array, ""]:
    """Linking number Lk of a closed rod's ribbon: `linking_number(*ribbon(rod, eps))`.

    An integer (to round-off), conserved by any motion in which the rod does not pass through itself;
    Lk = `twist(rod)` + `writhe(rod.triad_points())`. See `ribbon` for `eps`.

    **Raises:** `ValueError` for an open rod.
    """
    _require_closed(rod, "rod_linking_number")
    return linking_number(*ribbon(rod, eps))


def mode_amplitudes(X: Float[Array, "M 3"], modes: Int[Array, " K"]) -> Float[Array, " K"]:
    """Amplitudes of the Fourier modes of a closed centerline's deviation from a circle.

    Used to follow Michell's instability of a twisted ring, whose buckled shape is dominated by one mode
    m (out-of-plane z ∝ cos mφ). With c the centroid of the points Xₖ and Yₖ = Xₖ − c:

    1. the normal n of the best-fit plane is the eigenvector of the smallest eigenvalue of the
       second-moment matrix Σₖ Yₖ Yₖᵀ (the plane through c minimizing Σ zₖ²), its sign chosen so that
       n·Σₖ Yₖ × Yₖ₊₁ > 0 (the curve circulates counter-clockwise about n);
    2. zₖ = Yₖ·n is the out-of-plane displacement, and in the plane, with the in-plane basis
       e₁ ∝ Y₀ − z₀n, e₂ = n × e₁ (rotation-covariant, so even the phases are frame-independent),
       ρₖ = |Yₖ − zₖn| is the radius and φₖ = atan2(Yₖ·e₂, Yₖ·e₁) the angle of the point;
    3. for g = z and g = ρ − mean(ρ), ĝₘ = (2/M) Σₖ gₖ e^{−imφₖ}, and the amplitude of mode m is

           Aₘ = √(|ẑₘ|² + |ρ̂ₘ|²).

    For points equally spaced in φ (M > 2m) the discrete Fourier sums are exactly orthogonal, so a ring
    z = a cos(m(φ − φ₀)), ρ = R gives Aₘ = a and Aₘ′ = 0 (m′ ≠ m, m′ < M − m) to round-off. For points
    equally spaced in arclength instead (as on a rod), φ is not uniform, φ ≈ ψ + (ε/8m) sin 2mψ with ψ
    uniform and ε = (ma/R)², and the estimate is biased at relative order ε: Aₘ ≈ a(1 − (ma/R)²/8),
    with a leak of the same size into mode 3m. By construction of the fitted plane and centroid, the
    m = 0 and m = 1 modes (rigid shift and tilt) are ≈ 0; the meaningful modes are m ≥ 2. The
    amplitudes are invariant under rigid motions and reversal of the orientation. Differentiable
    (`eigh` of a 3 × 3 matrix).

    **Arguments:**

    - `X`: `(M, 3)` points of one closed centerline (e.g. `rod.X`); `jax.vmap` over frames `(T, M, 3)`.
    - `modes`: `(K,)` integer mode numbers m (not batched).

    **Returns:** `(K,)` amplitudes Aₘ (length units), in the dtype of `X`.
    """
    _checks.point_array("mode_amplitudes", "X", X)
    M = X.shape[-2]
    Y = X - jnp.mean(X, axis=-2)
    C = Y.T @ Y
    _, V = jnp.linalg.eigh(C)
    n = V[:, 0]
    circulation = jnp.sum(jnp.cross(Y, jnp.roll(Y, -1, axis=-2)), axis=-2)
    n = jnp.where(_dot(n, circulation) < 0, -n, n)
    z = Y @ n
    Yp = Y - z[:, None] * n
    e1 = Yp[0] / jnp.linalg.norm(Yp[0])
    e2 = jnp.cross(n, e1)
    u, v = Yp @ e1, Yp @ e2
    phi = jnp.arctan2(v, u)
    rho = jnp.sqrt(u * u + v * v)
    drho = rho - jnp.mean(rho)
    m = jnp.asarray(modes).astype(X.dtype)
    ang = m[:, None] * phi[None, :]
    cos, sin = jnp.cos(ang), jnp.sin(ang)
    parts = jnp.stack([cos @ z, sin @ z, cos @ drho, sin @ drho]) * (2.0 / M)
    sq = jnp.sum(parts * parts, axis=0)
    pos = sq > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)
