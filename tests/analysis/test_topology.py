"""Topology of closed rods (`jaxrod.topology`): the exact polygon Gauss integrals (linking number,
writhe), the discrete twist and Călugăreanu's theorem Lk = Tw + Wr, and the Fourier modes of a ring.

The functions are jitted once here so that every resolution compiles each function only once.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import linregress

import jaxrod
from jaxrod import topology as tp

# float64 round-off of a sum of M² ≈ 1e4–1e5 edge-pair terms, each O(1) and accurate to a few ulps:
# the observed error is ≈ 1e-14; 1e-10 leaves a wide margin and is still far from any integer jump.
INTEGER = 1e-10
# Round-off of O(M) terms of O(1) (twist sums, rigid-motion invariance, Fourier sums).
ROUNDOFF = 1e-12

linking_number = jax.jit(tp.linking_number)
writhe = jax.jit(tp.writhe)
twist = jax.jit(tp.twist)
rod_linking_number = jax.jit(tp.rod_linking_number)
mode_amplitudes = jax.jit(tp.mode_amplitudes)


@jax.jit
def lk_tw_wr(rod):
    """(Lk, Tw, Wr) of a closed rod in one compiled call."""
    return tp.rod_linking_number(rod), tp.twist(rod), tp.writhe(rod.triad_points())


def circle(n, center=(0.0, 0.0, 0.0), e1=(1.0, 0.0, 0.0), e2=(0.0, 1.0, 0.0), radius=1.0):
    t = 2 * np.pi * np.arange(n) / n
    return np.asarray(center) + radius * (np.cos(t)[:, None] * np.asarray(e1) + np.sin(t)[:, None] * e2)


def rotation(seed):
    """A random proper rotation (QR of a Gaussian matrix, det = +1)."""
    Q, R = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q * np.sign(np.linalg.det(Q))


# ---------------------------------------------------------------------------------------------------
# A (2, 3) torus knot framed by the torus normal: a non-planar, knotted, chiral test rod with a
# known linking number and an independently computable continuum twist.
# ---------------------------------------------------------------------------------------------------

P_WIND, Q_WIND, R_TORUS, R_TUBE = 2, 3, 2.0, 0.8


def torus_knot(th):
    """Point, dX/dθ, torus normal N and dN/dθ of ((R + r cos qθ) cos pθ, (R + r cos qθ) sin pθ, r sin qθ)."""
    p, q, R, r = P_WIND, Q_WIND, R_TORUS, R_TUBE
    cq, sq, cp, sp = np.cos(q * th), np.sin(q * th), np.cos(p * th), np.sin(p * th)
    X = np.stack([(R + r * cq) * cp, (R + r * cq) * sp, r * sq], -1)
    dX = np.stack(
        [-r * q * sq * cp - p * (R + r * cq) * sp, -r * q * sq * sp + p * (R + r * cq) * cp, r * q * cq], -1
    )
    N = np.stack([cq * cp, cq * sp, sq], -1)
    dN = np.stack([-q * sq * cp - p * cq * sp, -q * sq * sp + p * cq * cp, q * cq], -1)
    return X, dX, N, dN


def torus_knot_rod(n):
    """Closed rod on the torus knot, laid out like `jaxrod.ring`: triads at θₖ = 2πk/n with D³ the unit
    tangent and D¹ the torus normal (exactly ⊥ D³), centerline points at θₖ + π/n."""
    th = 2 * np.pi * np.arange(n) / n
    X, _, _, _ = torus_knot(th + np.pi / n)
    _, dX, N, _ = torus_knot(th)
    T = dX / np.linalg.norm(dX, axis=-1, keepdims=True)
    D = np.stack([N, np.cross(T, N), T], -2)
    ds = np.mean(np.linalg.norm(np.roll(X, -1, 0) - X, axis=-1))
    return jaxrod.Rod(X, D, ds)


def torus_knot_twist():
    """Continuum twist (1/2π) ∮ (N × dN/dθ)·T dθ by the trapezoidal rule, spectrally accurate for this
    smooth periodic integrand (8192 points: exact to round-off)."""
    th = 2 * np.pi * np.arange(8192) / 8192
    _, dX, N, dN = torus_knot(th)
    T = dX / np.linalg.norm(dX, axis=-1, keepdims=True)
    return float(np.mean(np.sum(np.cross(N, dN) * T, axis=-1)))


# ---------------------------------------------------------------------------------------------------
# Linking number and writhe: the exact pair formula
# ---------------------------------------------------------------------------------------------------


def test_pair_formula_matches_gauss_quadrature():
    # A skew quadrilateral: its writhe is 2 (G(e0, e2) + G(e1, e3)), the adjacent pairs being coplanar.
    # Each non-adjacent pair is integrated by 60 × 60 Gauss–Legendre points; the integrand is analytic
    # on the square (the edges are ≥ 0.5 apart for lengths ≈ 1), so the quadrature converges
    # exponentially (observed agreement 5e-16).
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.2], [1.1, 1.0, 0.9], [0.1, 0.9, -0.6]])
    x, w = np.polynomial.legendre.leggauss(60)
    x, w = (x + 1) / 2, w / 2

    def gauss(p1, p2, p3, p4):
        e, f = p2 - p1, p4 - p3
        r = (p1 + x[:, None] * e)[:, None] - (p3 + x[:, None] * f)[None]
        return w @ (r @ np.cross(e, f) / np.linalg.norm(r, axis=-1) ** 3) @ w / (4 * np.pi)

    expected = 2 * (gauss(V[0], V[1], V[2], V[3]) + gauss(V[1], V[2], V[3], V[0]))
    assert abs(expected) > 0.05  # a genuinely non-planar test case
    assert float(writhe(jnp.asarray(V))) == pytest.approx(expected, abs=1e-13)


def test_hopf_link():
    # Y passes through the disc of X (counter-clockwise about +z) at its centre moving along −z, so with
    # Gauss's convention Lk = (1/4π)∮∮ (X − Y)·(dX × dY)/|X − Y|³ this Hopf link has Lk = −1.
    X = jnp.asarray(circle(64))
    Y = jnp.asarray(circle(37, center=(1.0, 0.0, 0.0), e2=(0.0, 0.0, 1.0)))
    lk = float(linking_number(X, Y))
    assert lk == pytest.approx(-1.0, abs=INTEGER)
    assert float(linking_number(Y, X)) == pytest.approx(-1.0, abs=INTEGER)  # symmetric
    assert float(linking_number(X, Y[::-1])) == pytest.approx(1.0, abs=INTEGER)  # orientation
    assert float(linking_number(X[::-1], Y)) == pytest.approx(1.0, abs=INTEGER)
    # Far apart (and, separately, unlinked but interleaved: Y shifted so it passes outside X).
    assert abs(float(linking_number(X, Y + jnp.array([10.0, 3.0, -2.0])))) < INTEGER
    assert abs(float(linking_number(X, Y + jnp.array([1.5, 0.0, 0.0])))) < INTEGER
    # Lk is locally constant: its gradient with respect to the vertices vanishes (to round-off of the
    # O(1) derivatives of the O(M²) pair terms).
    g = jax.jit(jax.grad(tp.linking_number))(X, Y)
    assert float(jnp.max(jnp.abs(g))) < 1e-12


def test_writhe_invariances():
    X = np.asarray(torus_knot_rod(48).triad_points())
    wr = float(writhe(jnp.asarray(X)))
    assert abs(wr) > 1.0  # a strongly chiral curve (the trefoil)
    Q = rotation(0)
    moved = 2.7 * X @ Q.T + np.array([1.0, -3.0, 0.5])
    assert float(writhe(jnp.asarray(moved))) == pytest.approx(wr, abs=ROUNDOFF)
    assert float(writhe(jnp.asarray(X[::-1]))) == pytest.approx(wr, abs=ROUNDOFF)  # orientation
    mirror = X * np.array([-1.0, 1.0, 1.0])
    assert float(writhe(jnp.asarray(mirror))) == pytest.approx(-wr, abs=ROUNDOFF)
    # A planar polygon (here a star-shaped one, so not self-intersecting) has zero writhe: in the plane
    # z = 0 every triple product vanishes exactly, after a rigid motion up to round-off.
    th = 2 * np.pi * np.arange(48) / 48
    rho = 1.0 + 0.3 * np.cos(3 * th) + 0.2 * np.sin(5 * th)
    flat = np.stack([rho * np.cos(th), rho * np.sin(th), np.zeros(48)], -1)
    assert float(writhe(jnp.asarray(flat))) == 0.0
    assert abs(float(writhe(jnp.asarray(flat @ Q.T + 1.0)))) < ROUNDOFF


# ---------------------------------------------------------------------------------------------------
# Rings: Lk = Tw = k, Wr = 0
# ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [0, 1, 3, -2])
def test_twisted_ring(k):
    rod = jaxrod.ring(60, 1.3, k)
    lk, tw, wr = (float(v) for v in lk_tw_wr(rod))
    assert lk == pytest.approx(k, abs=1e-9)
    # The ring is planar, so Wr = 0 exactly, and the discrete Călugăreanu identity makes Tw = Lk.
    assert wr == 0.0
    assert float(writhe(rod.X)) == 0.0
    assert tw == pytest.approx(k, abs=ROUNDOFF)
    # Any ribbon width below the radius gives the same integer (see `ribbon`); ds ≈ 0.136, R = 1.3.
    for eps in (1e-3, 1.0, 5.0):
        assert float(rod_linking_number(rod, eps * rod.ds)) == pytest.approx(k, abs=1e-9)


def test_perturbed_ring_has_no_writhe():
    # z = Σ aₘ cos(mθ) is symmetric under the mirror y → −y (θ → −θ maps the sample points θ = (j + ½)2π/n
    # onto themselves), and writhe is odd under reflections, so Wr = 0 and Tw = Lk = 3 even though the
    # ring is far from planar.
    rod = jaxrod.ring(60, 1.3, 3, perturbation=[(2, 0.4), (3, 0.3)])
    lk, tw, wr = (float(v) for v in lk_tw_wr(rod))
    assert abs(wr) < ROUNDOFF
    assert lk == pytest.approx(3.0, abs=1e-9)
    assert tw == pytest.approx(3.0, abs=ROUNDOFF)


def test_float32_follows_input():
    rod = jaxrod.ring(60, 1.3, 2, dtype=jnp.float32)
    lk, tw, wr = lk_tw_wr(rod)
    assert lk.dtype == tw.dtype == wr.dtype == jnp.float32
    # float32 round-off of 3600 O(1) pair terms: ≈ 1e-6; 1e-4 is a wide margin.
    assert float(lk) == pytest.approx(2.0, abs=1e-4)


# ---------------------------------------------------------------------------------------------------
# Călugăreanu's theorem on a knotted, chiral rod, and convergence of Tw and Wr
# ---------------------------------------------------------------------------------------------------


def test_torus_knot_lk_tw_wr():
    # The push-off of a (p, q) torus knot along the torus normal is a parallel (p, q) torus knot; it links
    # the knot ±pq times. This parametrization winds left-handedly about the torus core (e_r turns
    # towards e_z while moving along +e_φ), a negative trefoil, so Lk = −pq = −6.
    tw_ref = torus_knot_twist()
    lk_ref = -P_WIND * Q_WIND
    wr_ref = lk_ref - tw_ref  # the continuum writhe, by Călugăreanu's theorem
    ns = np.array([64, 128, 256])
    err_tw, err_wr = [], []
    for n in ns:
        lk, tw, wr = (float(v) for v in lk_tw_wr(torus_knot_rod(int(n))))
        assert lk == pytest.approx(lk_ref, abs=1e-9)
        # The discrete identity is exact (the twist is that of the polygonal ribbon, see `twist`), so the
        # brief's 1e-2 is met to round-off at every resolution.
        assert tw + wr == pytest.approx(lk, abs=INTEGER)
        err_tw.append(abs(tw - tw_ref))
        err_wr.append(abs(wr - wr_ref))
    # Tw and Wr separately approximate the smooth rod at second order in Δs (observed errors 1.8e-2,
    # 4.7e-3, 1.2e-3 for Tw; fitted order 1.97). Order window ±0.2 for the fit over a factor 4 in n.
    for err in (err_tw, err_wr):
        order = -linregress(np.log(ns), np.log(err)).slope
        assert 1.8 < order < 2.2, (order, err)
    assert err_tw[-1] < 2e-3 and err_wr[-1] < 2e-3


def test_open_rod_twist():
    # A straight rod with twist τ turns: ψₖ = 2πτ(k + ½)/n, so between the first and last triad D¹
    # turns by exactly τ(n − 1)/n turns about the constant tangent.
    rod = jaxrod.straight(10, 2.0, twist=1.7)
    assert float(twist(rod)) == pytest.approx(1.7 * 9 / 10, abs=ROUNDOFF)
    # The Frenet frame of a helix turns against parallel transport at the torsion τ, so over the
    # (n − 1)Δs between the end triads Tw = τ(n − 1)Δs/2π; the discretization error is second order
    # (observed 6.5e-3 at n = 50 and 1.6e-3 at n = 100, a ratio of 4.0): the bound 1e-2·(50/n)² follows
    # the O(Δs²) error with a 1.5x margin at both resolutions and would fail for a first-order error.
    r, pitch, L = 1.0, 2.0, 12.0
    c = pitch / (2 * np.pi)
    tau = c / (r * r + c * c)
    for n in (50, 100):
        rod = jaxrod.helix(n, r, pitch, L)
        ref = tau * (n - 1) * (L / n) / (2 * np.pi)
        assert abs(float(twist(rod)) - ref) < 0.01 * (50 / n) ** 2
    with pytest.raises(ValueError, match="closed rod"):
        tp.rod_linking_number(rod)


# ---------------------------------------------------------------------------------------------------
# Fourier modes of the deviation from a circle
# ---------------------------------------------------------------------------------------------------

MODES = jnp.arange(7)


def radial_and_z_ring(n, R, a, b, seed=None):
    """z = a cos 2θ and ρ = R + b cos 3θ at equally spaced θ, optionally rigidly moved."""
    th = 2 * np.pi * (np.arange(n) + 0.5) / n
    rho = R + b * np.cos(3 * th)
    X = np.stack([rho * np.cos(th), rho * np.sin(th), a * np.cos(2 * th)], -1)
    if seed is not None:
        X = X @ rotation(seed).T + np.random.default_rng(seed).normal(size=3)
    return X


def test_mode_amplitudes_of_a_perturbed_ring():
    # Points equally spaced in φ with ρ = R exactly: the fitted plane is z = 0 (the tilt sums Σ cos θ cos 2θ
    # vanish), φₖ = θₖ, and the discrete Fourier sums are exactly orthogonal (M = 60 > 2·6): A₂ = a and
    # the other modes vanish, to round-off.
    a = 0.1
    A = np.asarray(mode_amplitudes(jaxrod.ring(60, 1.5, 0, perturbation=(2, a)).X, MODES))
    assert A[2] == pytest.approx(a, abs=ROUNDOFF)
    assert np.all(np.abs(np.delete(A, 2)) < ROUNDOFF)
    # Points equally spaced in arclength (as along a rod): the predicted bias is relative −(ma/R)²/8
    # (see `mode_amplitudes`), with a correction of relative order (ma/R)² ≲ 7% at a = 0.2: observed
    # ratios 0.966, 0.991, 0.998 to the prediction.
    R, m = 1.5, 2
    f = np.linspace(0, 2 * np.pi, 20001)
    for a in (0.2, 0.1, 0.05):
        speed = np.sqrt(R**2 + (a * m * np.sin(m * f)) ** 2)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(f))])
        phi = np.interp((np.arange(60) + 0.5) * s[-1] / 60, s, f)
        X = np.stack([R * np.cos(phi), R * np.sin(phi), a * np.cos(m * phi)], -1)
        A = np.asarray(mode_amplitudes(jnp.asarray(X), MODES))
        predicted = -((m * a / R) ** 2) / 8
        assert (A[2] / a - 1) / predicted == pytest.approx(1.0, abs=0.05)
        assert np.all(A[[0, 1, 3, 4, 5]] < ROUNDOFF)  # the bias leaks only into mode 3m = 6


def test_mode_amplitudes_rigid_motion_and_vmap():
    base = mode_amplitudes(jnp.asarray(radial_and_z_ring(60, 1.0, 0.05, 0.03)), MODES)
    # Both perturbations show up. The in-plane mode 3 and the out-of-plane mode 2 couple through the tilt
    # sum Σ ρ cos θ z ∝ ab, which tilts the fitted plane by O(ab/R²) (the mode-1 amplitude, 7.5e-4, shows
    # it), so A₂ = a and A₃ = b only up to coupling terms bounded by ab = 1.5e-3 (observed 1.1e-5 and
    # 1.9e-5); that bound is still far below |a − b| = 2e-2.
    assert float(base[2]) == pytest.approx(0.05, abs=0.05 * 0.03)
    assert float(base[3]) == pytest.approx(0.03, abs=0.05 * 0.03)
    for seed in (1, 2):
        moved = mode_amplitudes(jnp.asarray(radial_and_z_ring(60, 1.0, 0.05, 0.03, seed)), MODES)
        np.testing.assert_allclose(moved, base, atol=ROUNDOFF)
    reversed_ = mode_amplitudes(jnp.asarray(radial_and_z_ring(60, 1.0, 0.05, 0.03)[::-1]), MODES)
    np.testing.assert_allclose(reversed_, base, atol=ROUNDOFF)
    # A trajectory of frames (T, M, 3): vmap equals the loop (same arithmetic, batched).
    frames = np.stack(
        [
            radial_and_z_ring(60, 1.0, a, b, seed)
            for a, b, seed in [(0.0, 0.0, 3), (0.1, 0.0, 4), (0.02, 0.05, 5)]
        ]
    )
    batched = jax.jit(jax.vmap(tp.mode_amplitudes, in_axes=(0, None)))(jnp.asarray(frames), MODES)
    looped = jnp.stack([mode_amplitudes(jnp.asarray(Xf), MODES) for Xf in frames])
    np.testing.assert_allclose(batched, looped, atol=ROUNDOFF)
    assert float(batched[1, 2]) == pytest.approx(0.1, abs=ROUNDOFF)
