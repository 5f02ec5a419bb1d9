"""The initial rod built from the first observed frame (`jaxrod.inverse.initial`): the discrete Fuller
identity behind the closed rod's twist, the triads and centerline of a rebuilt ring, the lift of a
projection and its depth guess, the gradients in the fitted coefficients, and the twist of open rods."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.analysis.topology import rod_linking_number, twist, writhe
from jaxrod.inverse.initial import (
    bishop_frames,
    build_rod,
    centerline,
    curve_basis,
    default_modes,
    depth_guess,
    holonomy,
    lift,
    smooth_frame,
    triads,
)
from jaxrod.inverse.observations import arclength_positions

XY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _orders(h, err):
    """The observed orders log(e_i/e_{i+1})/log(h_i/h_{i+1}) between successive resolutions."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    return np.log(err[:-1] / err[1:]) / np.log(h[:-1] / h[1:])


# ------------------------------------------------------------------------------------------------------
# (a) the discrete Fuller identity


def _random_loops(n, M, seed):
    """n smooth closed polygons of M points: a unit circle plus random 3-D harmonics 2..4 of amplitude
    ≤ 0.25/m (small enough that no polygon comes near itself, so the writhe is well defined)."""
    rng = np.random.default_rng(seed)
    th = 2 * np.pi * np.arange(M) / M
    base = np.stack([np.cos(th), np.sin(th), np.zeros(M)], -1)
    out = []
    for _ in range(n):
        X = base.copy()
        for m in range(2, 5):
            a, b = rng.uniform(-0.25, 0.25, (2, 3)) / m
            X += np.cos(m * th)[:, None] * a + np.sin(m * th)[:, None] * b
        out.append(X)
    return np.stack(out)


def test_holonomy_of_parallel_transport_is_the_writhe_mod_one():
    loops = _random_loops(8, 40, seed=3)
    h, wr = jax.jit(jax.vmap(lambda X: (holonomy(X), writhe(X))))(loops)
    d = np.asarray(h) / (2 * np.pi) - np.asarray(wr)
    # Both sides are exact for the polygon (Wr: the exact Gauss integral of each edge pair; h: M exact
    # rotations); round-off: Wr sums ~M² = 1600 terms of size ≤ 1 in float64 (~1e-14), h composes 40
    # rotations (~40 ε). 1e-12 leaves a margin of ~100.
    np.testing.assert_allclose(d - np.round(d), 0.0, atol=1e-12)
    # The identity is not trivially 0 = 0: the loops writhe by various non-integer amounts.
    assert np.ptp(np.asarray(wr)) > 0.05 and np.min(np.abs(np.asarray(wr))) > 1e-3


# ------------------------------------------------------------------------------------------------------
# (b) a ring rebuilt from its points

R_RING, AMPS = 2.5, [(2, 0.1), (3, 0.1)]
M_RING = 48


def _ring_curve(th):
    z = sum(a * np.cos(m * th) for m, a in AMPS)
    return np.stack([R_RING * np.cos(th), R_RING * np.sin(th), z], -1)


def _ring_speed(th):
    dz = sum(-a * m * np.sin(m * th) for m, a in AMPS)
    return np.sqrt(R_RING**2 + dz**2)


def _ring_curvature(th):
    """κ(θ) = |C′ × C″|/|C′|³ of the perturbed ring C(θ) = (R cos θ, R sin θ, z(θ))."""
    d1 = np.stack(
        [-R_RING * np.sin(th), R_RING * np.cos(th), sum(-a * m * np.sin(m * th) for m, a in AMPS)], -1
    )
    d2 = np.stack(
        [-R_RING * np.cos(th), -R_RING * np.sin(th), sum(-a * m * m * np.cos(m * th) for m, a in AMPS)], -1
    )
    return np.linalg.norm(np.cross(d1, d2), axis=-1) / np.linalg.norm(d1, axis=-1) ** 3


def _ring_arclength_points(M):
    """The exact length L of the perturbed ring's curve and its M points evenly spaced in arclength from
    θ₀ = π/48 (the ring's first point): s(θ) integrated term by term from the Fourier series of the
    speed (512 samples: spectral, to round-off), θ(s) by Newton."""
    th = 2 * np.pi * np.arange(512) / 512
    F = np.fft.rfft(_ring_speed(th)) / 512
    mean, m, c = F[0].real, np.arange(1, F.size), F[1:]

    def s_of(t):
        t = np.atleast_1d(t)
        return mean * t + np.sum(2 * np.real(c * (np.exp(1j * m * t[:, None]) - 1) / (1j * m)), -1)

    def th_of(s):
        t = s / mean
        for _ in range(30):
            t = t - (s_of(t) - s) / _ring_speed(t)
        return t

    L = 2 * np.pi * mean
    th0 = np.pi / M_RING
    return L, _ring_curve(th_of(s_of(th0)[0] + np.arange(M) * L / M))


@pytest.fixture(scope="module")
def ring_rods():
    ring = jaxrod.ring(M_RING, R_RING, 5, perturbation=AMPS)
    _, dense = smooth_frame(np.asarray(ring.X), True)
    build = jax.jit(lambda lk, tw: build_rod(dense, True, M_RING, lk=lk, twist=tw))
    tw = jnp.array([0.3, -0.2, 0.1])  # periodic twist modes: they change the twist density, not Lk
    return ring, {lk: build(lk, tw) for lk in (5.0, 5.3)}, build(5.0, jnp.zeros(3))


@jax.jit
def _topology(rod):
    return rod_linking_number(rod), twist(rod) + writhe(rod.triad_points())


def test_ring_rebuilt_has_the_linking_number_it_was_given(ring_rods):
    _, rods, plain = ring_rods
    for rod in (rods[5.0], plain):
        lk, tw_wr = (float(v) for v in _topology(rod))
        D = np.asarray(rod.D)
        # Round-off: each triad is a few exact rotations of unit vectors renormalized at every step.
        np.testing.assert_allclose(
            np.einsum("kij,klj->kil", D, D), np.broadcast_to(np.eye(3), D.shape), atol=1e-13
        )
        np.testing.assert_allclose(np.cross(D[:, 0], D[:, 1]), D[:, 2], atol=1e-13)
        e = np.asarray(rod.edges())
        np.testing.assert_allclose(D[:, 2], e / np.linalg.norm(e, axis=1, keepdims=True), atol=1e-14)
        # The frame closes exactly for an integer Lk (h/2π ≡ Wr, test above): the linking number of the
        # ribbon is the integer asked for; 1e-9 as the issue asks (the Gauss sum is exact to ~1e-13).
        assert abs(lk - 5.0) < 1e-9
        # Călugăreanu–White for the discrete ribbon (jaxrod.topology): exact to round-off (~1e-13).
        assert abs(tw_wr - 5.0) < 1e-12
    # A real Lk (the continuous relaxation): the seam link takes the mismatch 5.3 − 5, and the ribbon's
    # linking number is the nearest integer.
    assert abs(float(_topology(rods[5.3])[0]) - 5.0) < 1e-9


def test_ring_rebuilt_lies_on_the_ring_evenly_spaced(ring_rods):
    ring, rods, _ = ring_rods
    rod = rods[5.0]
    L, ref = _ring_arclength_points(M_RING)
    X = np.asarray(rod.X)
    # The smooth fit's own residual at the 48 observed points measures how far its curve is from the
    # ring (its Fourier series in the chord parameter converges spectrally: 2.2e-6 at the default 12
    # harmonics); the resampling of the dense curve adds its O(h²) error, 5.4e-7 at 16 points per
    # observed point (measured by the slow convergence test below): 1e-6 covers it.
    Xo = np.asarray(ring.X)
    C, _ = smooth_frame(Xo, True)
    resid = np.abs(curve_basis(arclength_positions(Xo, True), True, default_modes(48, True)) @ C - Xo).max()
    assert np.abs(X - ref).max() <= resid + 1e-6
    # The points are not the ring's own (those are evenly spaced in θ, 1e-2 off in arclength).
    assert np.abs(np.asarray(ring.X) - ref).max() > 1e-3
    # Uniform edges: a chord spanning arclength Δs of a curve of curvature κ is Δs(1 − κ²Δs²/24 + O(Δs⁴));
    # the O(Δs⁴) terms are ≈ (κΔs)⁴/1920 ≈ 1e-8 here, and the spacing error ≈ 1e-6: margin 2e-6.
    ds = float(rod.ds)
    chord = np.linalg.norm(np.asarray(rod.edges()), axis=1) / ds
    kappa = _ring_curvature(np.linspace(0, 2 * np.pi, 2000))
    lo, hi = 1 - kappa.max() ** 2 * ds**2 / 24, 1 - kappa.min() ** 2 * ds**2 / 24
    assert np.all(chord >= lo - 2e-6) and np.all(chord <= hi + 2e-6)
    # Δs = length/M (as jaxrod.ring); the cubic's length is fourth order (slow test), 2e-9 here.
    assert abs(M_RING * ds - L) < 1e-7 * L


@pytest.mark.slow  # 4 compiled resolutions of the centerline; the fast test above relies on its figures
def test_centerline_converges_at_second_order_in_position_and_fourth_in_length():
    L, ref = _ring_arclength_points(M_RING)
    th0 = np.pi / M_RING
    errs, lens, hs = [], [], []
    for f in (4, 8, 16, 32):
        N = f * M_RING
        dense = _ring_curve(th0 + 2 * np.pi * np.arange(N) / N)  # exact samples: only resampling errors
        X, ds = jax.jit(lambda d: centerline(d, M_RING, True))(dense)
        errs.append(np.abs(np.asarray(X) - ref).max())
        lens.append(abs(M_RING * float(ds) - L))
        hs.append(L / N)
    # Positions: the points are evenly spaced in cumulative chord length, which differs from the
    # arclength at O(h²); the cubic pieces lie O(h⁴) from the curve. Length: C¹ cubic pieces with
    # second-order tangents, integrated by 3-point Gauss–Legendre: O(h⁴). Measured orders 2.06–2.10 and
    # 4.00; bands of ±0.3 around the nominal orders.
    assert np.all(np.abs(_orders(hs, errs) - 2) < 0.3), _orders(hs, errs)
    assert np.all(np.abs(_orders(hs, lens) - 4) < 0.3), _orders(hs, lens)


# ------------------------------------------------------------------------------------------------------
# (c) lifting a projection


def _tilted_circle(Mo, R, tilt, spin):
    """Mo points on a circle of radius R tilted by `tilt` about the x axis, then turned by `spin` about z
    (so that the ellipse's axes are not the image axes), and the circle's unit normal."""
    psi = 2 * np.pi * (np.arange(Mo) + 0.3) / Mo
    X = np.stack([R * np.cos(psi), R * np.sin(psi) * np.cos(tilt), R * np.sin(psi) * np.sin(tilt)], -1)
    c, s = np.cos(spin), np.sin(spin)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return X @ Rz.T, Rz @ np.array([0.0, -np.sin(tilt), np.cos(tilt)])


def test_lift_projects_back_onto_the_data():
    X, _ = _tilted_circle(32, 1.5, 0.6, 0.4)
    _, xy = smooth_frame(X[:, :2], True)
    c = np.array([0.4, -0.3, 0.2, 0.1, -0.05])
    # "xy": P⁺ = [[1, 0], [0, 1], [0, 0]] and n = e_z, so x and y pass through untouched (bitwise).
    np.testing.assert_array_equal(np.asarray(lift(xy, XY, c, True))[:, :2], xy)
    # A general rank-2 P (skewed, scaled image axes): P P⁺ = I and P n = 0 to round-off, a few ε·cond(P).
    P = np.array([[0.9, 0.3, -0.2], [-0.1, 1.2, 0.5]])
    np.testing.assert_allclose(np.asarray(lift(xy, P, c, True)) @ P.T, xy, atol=1e-14)


def test_depth_guess_recovers_the_tilt_of_a_circle_seen_obliquely():
    R, tilt = 1.5, 0.6
    X, normal = _tilted_circle(48, R, tilt, 0.4)
    _, xy = smooth_frame(X[:, :2], True)
    errs = []
    for k in (4, 8, 12, 16):
        Y = np.asarray(lift(xy, XY, depth_guess(xy, XY, True, 2 * np.pi * R, k), True))
        Y = Y - Y.mean(0)
        n = np.linalg.eigh(Y.T @ Y)[1][:, 0]  # the normal of the lifted curve's plane
        # Up to the mirror image z → −z (the projection cannot tell): compare the tilt angle and the
        # normal with its z component mirrored, whichever is closer.
        mirrored = normal * np.array([1, 1, -1])
        errs.append(min(np.linalg.norm(np.cross(n, v)) for v in (normal, mirrored)))
    # The exact depth z = tanθ·y_minor is an analytic periodic function of the chord parameter, so its
    # truncation to k Fourier terms converges geometrically: measured 4.9e-4, 1.0e-5, 2.2e-7, 5.0e-9
    # (×45 per 4 terms); assert ×10 per step and 1e-7 at k = 16 (the smooth fit of the 48 points and the
    # fourth-order length are below 1e-9 there).
    errs = np.asarray(errs)
    assert np.all(errs[1:] < errs[:-1] / 10) and errs[-1] < 1e-7, errs
    # A curve already as long as the rod in projection: no tilt can shorten it, zero depth.
    assert np.all(depth_guess(xy, XY, True, 0.5 * np.pi * R, 4) == 0)


def test_depth_guess_recovers_a_foreshortened_straight_rod():
    # A straight open rod of length 3 tilted out of the image plane by β: its projection is a segment of
    # length 3 cos β along which the depth is linear, T_1 exactly: the guess is the rod itself (or its
    # mirror image), to the root finding's tolerance (1e-14 relative) and round-off.
    beta, u = 0.7, np.array([np.cos(0.3), np.sin(0.3), 0.0])
    s = np.linspace(0.0, 3.0, 12)
    X = s[:, None] * (np.cos(beta) * u + np.sin(beta) * np.array([0.0, 0.0, 1.0]))
    _, xy = smooth_frame(X[:, :2], False)
    Y = np.asarray(lift(xy, XY, depth_guess(xy, XY, False, 3.0, 1), False))
    tilt = np.arctan2(np.abs(Y[-1, 2] - Y[0, 2]), np.linalg.norm(Y[-1, :2] - Y[0, :2]))
    assert abs(tilt - beta) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(Y[-1] - Y[0]), 3.0, rtol=1e-12)


# ------------------------------------------------------------------------------------------------------
# (d) gradients in the fitted coefficients

KD, KT, M_GRAD = 4, 3, 24


def _grad_problem():
    ring = jaxrod.ring(M_GRAD, 2.5, 5, perturbation=[(2, 0.3), (3, 0.2)])
    _, xy = smooth_frame(np.asarray(ring.X)[:, :2], True)
    rng = np.random.default_rng(7)
    WX, WD = rng.normal(size=(M_GRAD, 3)), rng.normal(size=(M_GRAD, 3, 3))

    def f(p):
        rod = build_rod(xy, True, M_GRAD, P=XY, depth=p[:KD], twist=p[KD : KD + KT], lk=p[-1])
        return jnp.sum(WX * rod.X) + jnp.sum(WD * rod.D) + 10.0 * rod.ds

    p0 = np.concatenate([[0.5, -0.3, 0.2, 0.1], [0.3, -0.2, 0.1], [5.2]])
    return xy, f, p0


def _segments(xy, depth):
    """The dense segment of each rod point (centerline's search), for the lift with `depth`."""
    Y = np.asarray(lift(xy, XY, depth, True))
    Z = np.concatenate([Y, Y[:1]])
    c = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Z, axis=0), axis=1))])
    return np.searchsorted(c, np.arange(M_GRAD) / M_GRAD * c[-1], side="right") - 1


def _richardson(evaluate, p0, h):
    """Central differences of the scalar `evaluate` at steps h and h/2, combined (Richardson) so that
    the O(h²) terms cancel; and the points p0 + steps evaluated."""
    steps = np.concatenate([s * h * np.eye(p0.size) for s in (1, -1, 0.5, -0.5)])
    vals = np.array([evaluate(p0 + d) for d in steps]).reshape(4, p0.size)
    d1 = (vals[0] - vals[1]) / (2 * h)
    d2 = (vals[2] - vals[3]) / h
    return (4 * d2 - d1) / 3, p0 + steps


def _check_against_differences(xy, value_and_jac, p0, g):
    h = 1e-3
    fd, points = _richardson(lambda p: float(value_and_jac(p)[0]), p0, h)
    # The map is smooth (C∞) while no rod point crosses a dense vertex, and C¹ where one does (cubic
    # pieces); no crossing occurs within the steps here, so Richardson's expansion holds:
    for q in points:
        np.testing.assert_array_equal(_segments(xy, q[:KD]), _segments(xy, p0[:KD]))
    scale = np.abs(g).max()
    # Round-off of the differences: ε·|f|/h ≈ 1e-16·30/1e-3 ≈ 3e-12; truncation O(h⁴) ≈ 1e-12.
    # 1e-8 of the largest component leaves a margin of ~1000 and is far below any error of the chain
    # rule (a missing term is O(1) of its component).
    np.testing.assert_allclose(fd, g, rtol=0, atol=1e-8 * scale)
    assert np.all(np.abs(g) > 1e-3 * scale)  # every coefficient moves the rod


@pytest.mark.slow  # compiling the jacfwd of build_rod (~5 s quiet, 18 s at a load of 12): the fast budget
def test_jacobian_in_depth_twist_and_lk_matches_central_differences():
    xy, f, p0 = _grad_problem()
    # One program: the value and the forward-mode derivative (the differences reuse it).
    value_and_jac = jax.jit(lambda p: (f(p), jax.jacfwd(f)(p)))
    _check_against_differences(xy, value_and_jac, p0, np.asarray(value_and_jac(p0)[1]))


@pytest.mark.slow  # a second program (reverse mode); the test above checks forward mode
def test_gradient_in_depth_twist_and_lk_matches_central_differences_and_forward_mode():
    xy, f, p0 = _grad_problem()
    value_and_grad = jax.jit(jax.value_and_grad(f))
    g = np.asarray(value_and_grad(p0)[1])
    _check_against_differences(xy, value_and_grad, p0, g)
    J = np.asarray(jax.jit(jax.jacfwd(f))(p0))
    np.testing.assert_allclose(J, g, rtol=0, atol=1e-12 * np.abs(g).max())  # to round-off


# ------------------------------------------------------------------------------------------------------
# (e) open rods


def _chebyshev_T(m, u):
    return np.cos(m * np.arccos(u))


def _open_twist(X, cs):
    """The triads of the open rod through X with twist coefficients cs, and the rod's `twist`."""
    D = triads(X, False, cs)
    return D, twist(jaxrod.Rod(X, D, 1.0, closed=False))


def _twist_change(cs, M):
    """(φ(σ_{M−1}) − φ(σ_0))/2π for φ = Σ c_m T_m(2σ − 1), σ_k = (k + ½)/M: u = ±(1 − 1/M) at the ends."""
    u = 1 - 1 / M
    return sum(c * (_chebyshev_T(m, u) - _chebyshev_T(m, -u)) for m, c in enumerate(cs, start=1)) / (
        2 * np.pi
    )


def test_open_rod_twist_is_the_change_of_the_twist_angle():
    M = 16
    X = np.asarray(jaxrod.straight(M, 3.0).X)
    cs = np.array([0.7, -0.3, 0.2])
    D, tw = jax.jit(lambda c: _open_twist(X, c))(cs)
    rod = jaxrod.Rod(X, D, 3.0 / M, closed=False)
    # Straight: parallel transport is the identity, so Tw = (φ(σ_{M−1}) − φ(σ_0))/2π with σ_k = (k + ½)/M,
    # u = 2σ − 1 = ±(1 − 1/M) at the end triads: exact to round-off (16 atan2's, ~1e-15).
    u = 1 - 1 / M
    exact = sum(c * (_chebyshev_T(m, u) - _chebyshev_T(m, -u)) for m, c in enumerate(cs, start=1)) / (
        2 * np.pi
    )
    assert abs(float(tw) - exact) < 1e-13
    # ...which tends to the continuum Σ c_m (T_m(1) − T_m(−1))/2π at first order in 1/M (T_m′(±1) = ±m²):
    cont = sum(c * (1 - (-1) ** m) for m, c in enumerate(cs, start=1)) / (2 * np.pi)
    bound = sum(abs(c) * m * m for m, c in enumerate(cs, start=1)) * 2 / M / (2 * np.pi)
    assert abs(exact - cont) <= bound
    # The D³ are the edges; no Lk for an open rod.
    np.testing.assert_allclose(np.asarray(rod.D)[:, 2], np.tile([0.0, 0.0, 1.0], (M, 1)), atol=1e-15)
    with pytest.raises(ValueError, match="triads: lk applies to closed rods only"):
        triads(X, False, cs, lk=1.0)


@pytest.mark.slow  # one more compiled program (the fast budget); the ring tests cover build_rod
def test_open_rod_from_a_helix_spans_its_ends():
    # A helix of radius 1 and pitch 2 observed at 40 points; rebuilt with 32 triads and a twist.
    s = np.linspace(0.0, 8.0, 40)
    c = 2.0 / (2 * np.pi)
    w = np.sqrt(1 + c * c)
    Xo = np.stack([np.cos(s / w), np.sin(s / w), c * s / w], -1)
    C, dense = smooth_frame(Xo, False)
    rod = jax.jit(lambda tw: build_rod(dense, False, 32, twist=tw))(jnp.array([0.7, -0.3]))
    X = np.asarray(rod.X)
    assert X.shape == (33, 3) and rod.D.shape == (32, 3, 3)
    # End to end: the first and last points are the smooth fit at σ = 0 and 1 (the dense ends), exact
    # up to the cubic resampling's round-off.
    np.testing.assert_allclose(X[[0, -1]], dense[[0, -1]], atol=1e-13)
    # Δs = length/M of the fitted curve: the helix's length 8 to the fit's accuracy. The degree-10
    # Chebyshev fit of 40 points leaves a residual r ≈ 6e-5; its error δX enters the length as ∫ t·δX′ ds,
    # of the order of r (measured 3.8e-5): 3r.
    sigma = arclength_positions(Xo, False)
    resid = np.abs(curve_basis(sigma, False, default_modes(40, False)) @ C - Xo).max()
    assert abs(32 * float(rod.ds) - 8.0) < 3 * resid


@pytest.mark.slow  # three compiled resolutions
def test_open_helix_twist_converges_to_the_change_of_the_twist_angle():
    cs = np.array([0.7, -0.3, 0.2])
    errs, hs = [], []
    for M in (32, 64, 128):
        X = np.asarray(jaxrod.helix(M, 1.0, 2.0, 8.0).X)
        rod = jaxrod.Rod(X, triads(X, False, cs), 8.0 / M, closed=False)
        u = 1 - 1 / M
        exact = sum(c * (_chebyshev_T(m, u) - _chebyshev_T(m, -u)) for m, c in enumerate(cs, start=1)) / (
            2 * np.pi
        )
        errs.append(abs(float(twist(rod)) - exact))
        hs.append(8.0 / M)
    # On a curved rod `twist` measures D¹ against transport along the polygon of the triad points, the
    # frame is transported along the polygon of the points X: both are O(Δs²) approximations of the
    # helix's parallel transport. Measured orders 1.95, 1.97; band ±0.2.
    assert np.all(np.abs(_orders(hs, errs) - 2) < 0.2), _orders(hs, errs)


def test_bishop_frames_are_parallel_transport():
    # The minimal rotation turns about w = t_k × t_{k+1} only, so U_{k+1} = R U_k has no spin about the
    # mean tangent: with U_k = a ŵ + β ŵ × t_k (U_k ⊥ t_k), (U_k × U_{k+1})·(t_k + t_{k+1}) =
    # −β² (t_{k+1} − t_k)·(t_{k+1} + t_k) = 0 exactly. Round-off: a few ε.
    X = _random_loops(1, 30, seed=5)[0]
    t, U = (np.asarray(a) for a in jax.jit(lambda X: bishop_frames(X, True, np.array([0.0, 0.0, 1.0])))(X))
    np.testing.assert_allclose(np.sum(t * U, -1), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(U, axis=1), 1.0, atol=1e-14)
    spin = np.sum(np.cross(U[:-1], U[1:]) * (t[:-1] + t[1:]), -1)
    np.testing.assert_allclose(spin, 0.0, atol=1e-14)
