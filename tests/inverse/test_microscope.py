"""Fitting what a microscope sees (issue 32, validations 1 and 2, and the new fit features): centerlines
in projection, in a lab frame, from a clock of their own, with tracking outliers.

The scene is the 16-node Dry ring of `tests/inverse/test_fit.py` (`jaxrod._reference.fit_ring`): a
twisted ring bent out of its plane by modes 2 and 3 (`jaxrod.ring`'s perturbation is the height z), so
its relaxation moves the points in z as well as in x, y: the motion is not planar in z. The fits are
Levenberg–Marquardt's (`LM`), which converges quadratically on these small-residual problems; they
start 20% off in a and a₃ (`START`). Every test compiles a run with its tangents and takes 30–90 s on
the shared 2-CPU machine at load ~10 (7 min for the module; mostly compilation, one program per fit
structure: projection, lab frame, t0 and loss are static), so each is marked slow.
"""

import numpy as np
import optimistix as optx
import pytest

import jaxrod
from jaxrod._reference.fit_ring import A3, DT, EVERY, T1, A, B, dry_scene

LM = optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12)
PARAMS = ("a12", "a3")
START = dry_scene(1.2 * A, 0.8 * A3, B)
TRUTH = {"a12": A, "a3": A3}
NOISE = 0.01  # 1% of the ring's radius 1, on every recorded coordinate

# Noise-free data of the model itself: J = 0 at the truth, and LM's Gauss–Newton steps converge
# quadratically there, so its stopping rule (steps below rtol = 1e-10 relative) leaves the iterate at
# round-off (the fits below end at |Δa|/a ~ 1e-15). 1e-8 relative is that with a wide margin, and still
# far below any bias a wrong model (a frame, a clock or a projection handled wrongly) would leave.
EXACT = 1e-8


def _fit(observed, params=PARAMS, start=START, match="points", **kw):
    """The fits of this file compare point by point: their observations are the rod's own points
    (`observe` without `points=`), material points, so the data of the 3-D and the projected fits are
    nested (the Hausman argument below) and an outlier is a displaced material point. (`Observations`
    are compared with the nearest point of the curve by default: tests/inverse/test_match.py.)"""
    return jaxrod.fit(start, observed, params, optimizer=LM, steps=60, dt=DT, match=match, **kw)


def _values(res, names=PARAMS):
    return {n: float(res.params[n]) for n in names}


def _errors(res, names=PARAMS):
    return {n: float(res.stderr[n]) for n in names}


@pytest.fixture(scope="module")
def truth():
    """The ring's trajectory at the true moduli: 31 frames, t = 0 to 0.3."""
    return jaxrod.solve(dry_scene(A, A3, B), T1, DT, save_every=EVERY)


@pytest.fixture(scope="module")
def noisy(truth):
    """A 3-D movie with 1% noise, in the box frame."""
    return jaxrod.observe(truth, noise=NOISE, seed=3)


@pytest.fixture(scope="module")
def box_fit(noisy):
    """The 3-D, box-frame fit of `noisy`: the reference of the projected and the lab-frame fits."""
    return _fit(noisy)


# ------------------------------------------------------------------------------------------------------
# 1. Projection


@pytest.mark.slow  # two fits (3-D, the module fixture, and projected): 92 s at load 10 on 2 cores
def test_projected_fit_recovers_what_the_3d_fit_recovers(truth, noisy, box_fit):
    """The x, y columns of the same noisy movie (`project="xy"`): the data of the projected fit are a
    subset of the 3-D fit's. For nested least-squares estimators the difference θ₂ − θ₃ is, to first
    order, uncorrelated with the efficient θ₃ (Hausman), so its variance is se₂² − se₃²: the projected
    estimate lies within 3 such standard deviations of the 3-D one (a 0.3% two-sided chance to fail for
    Gaussian estimators; a fixed seed), and both within 3 of their own standard errors of the truth."""
    xy = jaxrod.Observations(noisy.t, noisy.X[..., :2], project="xy")
    res2 = _fit(xy)
    v3, s3, v2, s2 = _values(box_fit), _errors(box_fit), _values(res2), _errors(res2)
    print(f"3-D fit: {v3} ± {s3}\nxy fit: {v2} ± {s2}")
    for n in PARAMS:
        # Less data, less information: the projected standard error is the larger (each σ is estimated
        # from its own residuals, within a few % of the true 0.01; a 5% margin covers that).
        assert s2[n] >= 0.95 * s3[n]
        sd = np.sqrt(max(s2[n] ** 2 - s3[n] ** 2, 0.0))
        assert abs(v2[n] - v3[n]) <= 3 * max(sd, 0.05 * s2[n]), n
        assert abs(v3[n] - TRUTH[n]) <= 3 * s3[n] and abs(v2[n] - TRUTH[n]) <= 3 * s2[n], n


def _flat_ring():
    """A 16-node untwisted ring in the xy plane, deformed in the plane only (its radius modulated by modes
    2 and 3, and stretched by 3%): D¹ radial, D³ tangent, both in the plane, and D² = −z (`jaxrod.ring`'s
    triads with twist 0). Its relaxation rotates the triads about z alone, so κ₁ = κ₃ = 0 throughout:
    the motion lies in the plane and does not depend on a₁ (bending about the in-plane D¹, out of the
    plane) nor a₃; a₂ (bending about D² = −z, in the plane) drives it."""
    r = jaxrod.ring(16, 1.0, 0)
    th = 2 * np.pi * (np.arange(16) + 0.5) / 16
    X = np.asarray(r.X) * (1.03 * (1 + 0.15 * np.cos(2 * th) + 0.1 * np.cos(3 * th)))[:, None]
    return jaxrod.Rod(X, r.D, r.ds)


@pytest.mark.slow  # the start's Jacobian (one compiled forward-mode run): 31 s at load 10
def test_projected_fit_refuses_out_of_plane_bending_of_a_motion_in_the_imaging_plane():
    """A ring lying and relaxing in the imaging plane, observed in x, y: the fit of (a1, a2) is refused
    at the start, naming a1 (its Jacobian column is zero to round-off, κ₁ ≡ 0) and not a2."""
    scene = jaxrod.Scene(_flat_ring(), jaxrod.Moduli([A, A, A3], B), jaxrod.Dry(1.0, 1.0))
    tr = jaxrod.solve(scene, 0.05, DT, save_every=EVERY)
    assert float(np.max(np.abs(np.asarray(tr.X)[..., 2]))) == 0.0  # the motion is planar, exactly
    with pytest.raises(ValueError, match=r"fit: the observed points do not depend on a1 at the start") as e:
        _fit(jaxrod.observe(tr, project="xy"), ("a1", "a2"), start=scene)
    assert "a2" not in str(e.value).split(" at the start")[0]


def _orders(h, err):
    """The observed orders log(e_i/e_{i+1})/log(h_i/h_{i+1}) between successive resolutions."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    return np.log(err[:-1] / err[1:]) / np.log(h[:-1] / h[1:])


@pytest.mark.slow  # two programs (the loss and its gradient): 66 s at load 10
def test_fit_loss_gradient_in_the_depth_coefficients_matches_central_differences(truth):
    """The loss of a projected fit whose initial rod is lifted from the first observed frame with three
    fitted depth coefficients (`InitialState(depth=3, lk=2)`; the set-up `fit` makes: `prepare`,
    `observations`, `set_up`), differentiated by reverse mode in "initial.depth", against central
    differences at three steps h: their error is the O(h²) truncation term, so it falls 4× per halving
    (observed order 2) and Richardson's combination removes it. The point c is a generic depth: at zero
    depth (where `depth_guess` starts this stretched ring, whose projection is longer than its rest
    length) z → −z symmetry makes the first components vanish."""
    import equinox as eqx
    import jax

    from jaxrod.inverse import experiment, observations, problem

    scene = dry_scene(A, A3, B)
    movie = jaxrod.observe(truth, project="xy", frames=slice(0, 11))  # t ≤ 0.1
    prep = experiment.prepare(scene, movie, PARAMS, jaxrod.InitialState(depth=3, lk=2), None)
    assert prep.params == (*PARAMS, "initial.depth")
    print(f"depth_guess: {prep.start['initial.depth']}")
    # As `fit` does with an initial state: tracked points compared by arclength, LM (forward mode).
    obs = observations.observations(
        scene, prep.observed, DT, "arclength", False, dim=prep.dim, steps=prep.steps
    )
    stepper = problem.check_stepper(scene, jaxrod.Midpoint(), obs.dt)
    prob, theta0, data = problem.set_up(
        scene,
        prep.params,
        obs,
        stepper,
        None,
        False,
        1.0,
        True,
        lab=prep.lab,
        start=prep.start,
        extra=prep.extra,
    )
    at = lambda c: {**theta0, "initial.depth": jax.device_put(np.asarray(c, np.float64))}
    # The loss `fit` minimizes (`problem.loss_at`, the data as arguments of the compiled program) and its
    # gradient by reverse mode, an independent path from the forward-mode Jacobian that fit's LM uses.
    value_and_grad = eqx.filter_jit(jax.value_and_grad(lambda th, d: prob.loss(scene, th, d)))
    c0 = np.array([0.06, -0.04, 0.03])
    J0, grad = value_and_grad(at(c0), data)
    g = np.asarray(grad["initial.depth"], np.float64)
    J = lambda c: float(problem.loss_at(prob, scene, at(c), data))
    h = np.array([1e-3, 5e-4, 2.5e-4])
    D = np.array([[(J(c0 + hk * e) - J(c0 - hk * e)) / (2 * hk) for e in np.eye(3)] for hk in h])
    scale = np.abs(g).max()
    err = np.abs(D - g).max(axis=1) / scale
    print(
        f"J = {float(J0):.6e}, grad = {g}, relative errors of the differences {err}, orders {_orders(h, err)}"
    )
    assert np.all(np.abs(g) > 1e-2 * scale)  # every coefficient moves the loss
    # Order 2 to ±0.1: the differences' error is their h² term (measured 3.5e-5 of |g| at h = 1e-3), far
    # above their round-off (ε·J/h ≈ 3e-15, 1e-11 of |g|, at the smallest h). A wrong gradient would
    # leave an error that does not fall with h (order 0).
    assert np.all(np.abs(_orders(h, err) - 2) <= 0.1)
    # Richardson (h, h/2): the h² terms cancel; what is left is O(h⁴) and round-off, ~1e-11 of |g|
    # (measured 6e-11 and 1e-11): 1e-8 of the largest component leaves a margin of ~100, and is far below
    # any error of the chain rule (a missing term is O(1) of its component).
    rich = (4 * D[1:] - D[:-1]) / 3
    print(f"Richardson's relative errors {np.abs(rich - g).max(axis=1) / scale}")
    np.testing.assert_allclose(rich, np.broadcast_to(g, rich.shape), rtol=0, atol=1e-8 * scale)


# ------------------------------------------------------------------------------------------------------
# 2. The rigid frame


@pytest.mark.slow  # one fit: 64 s at load 10
def test_rigid_frame_fit_recovers_the_lab_motion_and_the_moduli(truth):
    """A noise-free 3-D movie moved into a lab frame by a known rotation and translation, x = R X + T
    (`observe(rotation=..., translation=...)`), fitted from Kabsch's alignment of the first frame. The
    model is invariant under rigid motions (Dry drag is isotropic; there is no box), so the lab-frame
    loss at (θ, R, T) equals the box-frame loss at θ: zero at the truth with the known R, T, which the
    box-frame fit of the same (noise-free) data recovers exactly."""
    rv, T = np.array([0.3, -0.5, 0.9]), np.array([1.0, -2.0, 0.5])
    lab = jaxrod.observe(truth, rotation=rv, translation=T)
    assert lab.frame == "rigid"
    res = _fit(lab)
    frame = {k: np.asarray(res.params[f"frame.{k}"]) for k in ("rotation", "translation")}
    print(f"rigid: {_values(res)}, {frame}")
    # The frame to 1e-6, the figure (the same quadratic convergence as EXACT's: the fits end at
    # ~1e-15).
    np.testing.assert_allclose(res.params["frame.rotation"], rv, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.params["frame.translation"], T, rtol=0, atol=1e-6)
    # The frame's numbers are fitted parameters like the moduli, with standard errors (0 to round-off
    # here: noise-free data, σ from the residuals).
    assert {n: np.shape(v) for n, v in res.stderr.items()} == {
        "a12": (), "a3": (), "frame.rotation": (3,), "frame.translation": (3,)
    }  # fmt: skip
    for n in PARAMS:
        assert abs(float(res.params[n]) / TRUTH[n] - 1) <= EXACT, n


@pytest.mark.slow  # one fit: 54 s at load 10
def test_rigid_frame_fit_of_projected_data_recovers_the_tilt_and_the_moduli(truth):
    """A noise-free projected movie of the ring in a lab frame tilted out of the imaging plane
    (`observe(rotation=..., translation=...)`): the 2-D Procrustes start finds only the turn about the
    optical axis; the fit recovers the tilt, the image-plane translation (P T: the depth of T is not
    observable) and the moduli, which the box-frame fit of noise-free data recovers exactly (the truth)."""
    rv, T = np.array([0.12, -0.08, 0.7]), np.array([0.4, -0.3, 2.0])
    lab = jaxrod.observe(truth, project="xy", rotation=rv, translation=T)
    assert lab.frame == "rigid"
    res = _fit(lab)
    frame = {k: np.asarray(res.params[f"frame.{k}"]) for k in ("rotation", "translation")}
    print(f"rigid xy: {_values(res)}, {frame}")
    np.testing.assert_allclose(res.params["frame.rotation"], rv, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.params["frame.translation"], T[:2], rtol=0, atol=1e-6)
    assert np.shape(res.stderr["frame.translation"]) == (2,)  # in the image plane
    for n in PARAMS:
        assert abs(float(res.params[n]) / TRUTH[n] - 1) <= EXACT, n


# ------------------------------------------------------------------------------------------------------
# 3. t0


@pytest.mark.slow  # one fit (every step saved): 35 s at load 10
def test_fitted_t0_recovers_the_clock_offset(truth):
    """A movie that starts at the third frame (t = 0.02) on a lab clock that reads t + t0, t0 = 0.1375,
    fitted with the moduli from a guess 0.4 steps off within t0_range (±10 steps). The run is saved at
    every step and interpolated linearly in time at t_i − t0. At the true t0 every t_i − t0 is a whole
    step (to the round-off of the subtraction), where linear interpolation is exact: it returns the saved
    frame itself, the observed one, so the loss is 0 there, its minimum. (Between the steps the loss is
    piecewise smooth with kinks at whole steps; on the piece next to the truth the residuals are linear
    in t0 and vanish at its end, so Gauss–Newton steps land on it.)

    The moduli start 5% off: from 20% off the first LM steps trade the moduli's error for a shift of t0
    of several steps, and beyond t0_range the clip of `_Problem.observed_run` makes the loss flat in t0
    (zero derivative), where the fit stalls at the bound (measured: t0 stuck at 0.14065, the upper bound
    of a ±3-step range)."""
    t0 = 0.1375
    movie = jaxrod.observe(truth, frames=slice(2, None), t0=t0)
    np.testing.assert_allclose(movie.t, np.asarray(truth.t)[2:] + t0, rtol=0, atol=1e-15)
    guess = jaxrod.Observations(movie.t, movie.X, t0=t0 + 0.4 * DT, t0_range=(t0 - 10 * DT, t0 + 10 * DT))
    res = _fit(guess, (*PARAMS, "t0"), start=dry_scene(1.05 * A, 0.95 * A3, B), uncertainty=False)
    print(f"t0: {float(res.params['t0'])!r}, {_values(res)}, history {np.asarray(res.history['t0'])}")
    assert abs(float(res.params["t0"]) - t0) <= 1e-6  # the figure (the fit ends at ~1e-17)
    for n in PARAMS:
        assert abs(float(res.params[n]) / TRUTH[n] - 1) <= EXACT, n


# ------------------------------------------------------------------------------------------------------
# 4. The Huber loss


@pytest.mark.slow  # two fits (Huber, and least squares compiled by the 3-D fit): 57 s at load 10
def test_huber_fit_resists_tracking_outliers(noisy):
    """The 1%-noise movie with 8 gross tracking errors (points displaced by 1, 100σ, in random directions,
    in frames after the fifth; 8 of 496 points): the Huber fit (δ = 0.025, 2.5σ) is within 2 of its
    standard errors of the truth; least squares is pulled away from it by more than twice the Huber
    fit's standard error, and its own standard error, from the residual σ that the outliers inflate, is
    more than twice the Huber fit's. (Measured: Huber a12 = 0.3019 ± 0.0100, a3 = 0.2094 ± 0.0136;
    least squares a12 = 0.223 ± 0.076, a3 = 0.032 ± 0.107.)"""
    rng = np.random.default_rng(7)
    X = np.array(noisy.X)
    frames = rng.choice(np.arange(5, X.shape[0]), 8, replace=False)
    points = rng.choice(X.shape[1], 8)
    kick = rng.standard_normal((8, 3))
    X[frames, points] += 1.0 * kick / np.linalg.norm(kick, axis=1, keepdims=True)
    bad = jaxrod.Observations(noisy.t, X)
    hub = _fit(bad, loss="huber", huber_scale=2.5 * NOISE)
    lsq = _fit(bad)
    vh, sh, vl, sl = _values(hub), _errors(hub), _values(lsq), _errors(lsq)
    print(f"huber: {vh} ± {sh}\nsquares: {vl} ± {sl}")
    for n in PARAMS:
        assert abs(vh[n] - TRUTH[n]) <= 2 * sh[n], n
        assert sl[n] > 2 * sh[n], n  # the outliers inflate the residual σ of least squares
        assert abs(vl[n] - TRUTH[n]) > 2 * sh[n], n
