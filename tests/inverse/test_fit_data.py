# ruff: noqa: E501  (one bad input per row: the table reads best unwrapped)
"""`jaxrod.fit` on observations as experiments deliver them: other point counts (arclength resampling),
uneven times, a start after t = 0, and the errors for data that fit none of these (issue: fit data)."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx
import pytest
from test_fit import A3, DT, EVERY, T1, A, B, scene

import jaxrod
from jaxrod.inverse.fit import arclength_positions, resample

# ------------------------------------------------------------------------------------------------------
# (a) the resampler


def _rods():
    closed = jaxrod.ring(16, 1.0, 2, perturbation=[(2, 0.15), (3, 0.1)]).X
    # An open helix with points unevenly spaced along it (a non-uniform rod).
    s = np.linspace(0.0, 1.0, 13) ** 1.3 * 6.0
    open_ = np.stack([np.cos(s), np.sin(s), 0.2 * s], -1)
    return [(np.asarray(closed), True), (open_, False)]


@pytest.mark.parametrize("X, closed", _rods(), ids=["closed ring", "open helix"])
def test_resample_reproduces_points_and_segment_midpoints(X, closed):
    X = jnp.asarray(X)
    sigma = arclength_positions(X, closed)
    # Round-off: σ·S recomputes a cumulative sum of ≤ 16 lengths, then X_k + w·(X_{k+1} − X_k) with
    # w ≈ 0 or 1 within a few ulps: errors of a few ε·|X| ≈ 1e-15; 1e-14 leaves a margin of ~10.
    tol = 1e-14 * float(jnp.max(jnp.abs(X)))
    np.testing.assert_allclose(resample(X, jnp.asarray(sigma), closed), X, rtol=0, atol=tol)
    assert sigma[0] == 0.0 and np.all(np.diff(sigma) > 0)
    assert (sigma[-1] < 1.0) if closed else (sigma[-1] == 1.0)
    # The midpoint of each segment sits at (c_k + L_k/2)/S.
    Y = np.concatenate([X, X[:1]]) if closed else np.asarray(X)
    L = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    c = np.concatenate([[0.0], np.cumsum(L)])
    mid = (c[:-1] + 0.5 * L) / c[-1]
    np.testing.assert_allclose(
        resample(X, jnp.asarray(mid), closed), 0.5 * (Y[:-1] + Y[1:]), rtol=0, atol=tol
    )


def test_resample_derivative_matches_finite_differences():
    X, closed = _rods()[1]
    X = jnp.asarray(X)
    sigma = jnp.asarray([0.0, 0.13, 0.5, 0.77, 1.0])
    w = jnp.cos(jnp.arange(15.0)).reshape(5, 3)
    f = lambda X: jnp.sum(w * resample(X, sigma, closed))
    g = jax.grad(f)(X)
    # Central differences with ε = 1e-6: f is piecewise quadratic-over-linear in X (smooth within the
    # segments, which do not change under so small a step), truncation ~ε² ≈ 1e-12, round-off
    # ~ε_mach/ε ≈ 2e-10: agreement to 1e-8.
    eps = 1e-6
    for j, i in [(0, 0), (3, 1), (7, 2), (12, 0)]:
        e = jnp.zeros_like(X).at[j, i].set(eps)
        fd = (f(X + e) - f(X - e)) / (2 * eps)
        assert abs(float(g[j, i]) - float(fd)) <= 1e-8 * max(1.0, abs(float(fd))), (j, i, g[j, i], fd)


# ------------------------------------------------------------------------------------------------------
# (b) a fit from observations with another number of points


@pytest.fixture(scope="module")
def observed():
    return jaxrod.solve(scene(A, A3, B), T1, DT, save_every=EVERY)


def _thirds(X):
    """48 points per frame from the 16-point closed polyline: each vertex and the points a third and two
    thirds along the segment to the next (NumPy: independent of `resample`)."""
    X = np.asarray(X)
    nxt = np.roll(X, -1, axis=1)
    pts = [X + f * (nxt - X) for f in (0.0, 1 / 3, 2 / 3)]
    return np.stack(pts, axis=2).reshape(X.shape[0], -1, 3)


def _hand_resampled_loss(X, Xo):
    """The arclength loss by hand in NumPy (np.interp along each closed polyline)."""
    J = 0.0
    for x, xo in zip(np.asarray(X), np.asarray(Xo)):
        cyc = lambda p: np.concatenate([p, p[:1]])
        cum = lambda p: np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(cyc(p), axis=0), axis=1))])
        c, co = cum(x), cum(xo)
        s = co[:-1] / co[-1] * c[-1]
        xs = np.stack([np.interp(s, c, cyc(x)[:, d]) for d in range(3)], -1)
        J += np.mean(np.sum((xs - xo) ** 2, -1))
    Xo = np.asarray(Xo)
    scale = np.mean(np.sum((Xo - Xo.mean(axis=1, keepdims=True)) ** 2, -1))
    return J / len(Xo) / scale


def test_48_point_loss_is_the_arclength_loss_and_vanishes_at_the_truth(observed):
    data = {"t": observed.t, "X": _thirds(observed.X), "step": observed.step}
    start = scene(1.2 * A, A3, B)
    J = float(jaxrod.fit(start, data, "a12", steps=0, uncertainty=False).loss[0])
    J_true = float(jaxrod.fit(scene(A, A3, B), data, "a12", steps=0, uncertainty=False).loss[0])
    hand = _hand_resampled_loss(jaxrod.solve(start, T1, DT, save_every=EVERY).X, data["X"])
    # Two implementations of one formula (sums of ~1500 squares of O(1e-3) differences, each point's
    # interpolation weight from lengths accurate to ~1e-16): agreement to ~1e-13 relative; 1e-10 bound.
    assert J > 1e-6
    assert J == pytest.approx(hand, rel=1e-10, abs=0)
    # At the truth the observed points are the simulated polyline's own (module note above _thirds): the
    # residuals are round-off, ~1e-16 of |X| = 1, so J ~ 1e-32; 1e-26 is a bound with room.
    assert J_true < 1e-26


@pytest.mark.slow  # about 25 s on 2 cores (compiling the Levenberg–Marquardt step)
def test_fit_from_48_points_recovers_a(observed):
    data = {"t": observed.t, "X": _thirds(observed.X), "step": observed.step}
    assert data["X"].shape[1] == 48
    res = jaxrod.fit(
        scene(1.5 * A, A3, B),
        data,
        "a12",
        optimizer=optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12),
        steps=30,
        uncertainty=False,
    )
    # The 48 points lie on the true simulation's polyline and their chords rebuild it exactly, so their
    # arclength positions are those on the simulated polyline: J(true a) = 0 to round-off, the minimum
    # is at a = 0.3, and Levenberg–Marquardt converges to it well below the 1e-6 asserted.
    print(f"a12 = {float(res.params['a12']):.12f} after {len(res.loss) - 1} iterations")
    assert abs(float(res.params["a12"]) / A - 1) < 1e-6
    assert float(res.loss[-1]) < 1e-14


# ------------------------------------------------------------------------------------------------------
# (c) uneven times and a start after 0


@pytest.mark.parametrize("steps", [(0, 30, 70, 160, 300), (40, 100, 160, 300)], ids=["uneven", "late"])
def test_uneven_times_give_the_pointwise_loss_of_those_frames(observed, steps):
    steps = np.asarray(steps)
    idx = steps // EVERY  # the frames of the save_every = 10 run
    data = {"t": steps * DT, "X": observed.X[idx], "step": steps}
    start = scene(1.2 * A, A3, B)
    res = jaxrod.fit(start, data, "a12", steps=0, uncertainty=False)
    # By hand: the loss restricted to those frames, from a run saving every 10 steps.
    tr = jaxrod.solve(start, T1, DT, save_every=EVERY)
    Xo = np.asarray(observed.X[idx])
    scale = np.mean(np.sum((Xo - Xo.mean(axis=1, keepdims=True)) ** 2, -1))
    J = np.mean(np.sum((np.asarray(tr.X[idx]) - Xo) ** 2, -1)) / scale
    # The same steps from the same state (the fit saves every gcd = 10 or 20 steps): equal frames, and
    # a mean of 80 terms in another order: agreement to ~1e-15 relative; 1e-12 is a safe bound.
    assert J > 1e-6  # a real misfit, not a vanishing one
    assert float(res.loss[0]) == pytest.approx(J, rel=1e-12, abs=0)
    np.testing.assert_allclose(res.trajectory.t, steps * DT, rtol=1e-14)
    np.testing.assert_array_equal(res.trajectory.step, steps)
    np.testing.assert_allclose(res.trajectory.X, tr.X[idx], rtol=0, atol=1e-13)


# ------------------------------------------------------------------------------------------------------
# (d) errors

ROD = scene(A, A3, B)
X3 = np.asarray(jaxrod.ring(16, 1.0, 0).X)[None].repeat(3, 0)
T3 = np.array([0.0, 0.01, 0.03])
D3 = np.asarray(ROD.rod.D)[None].repeat(3, 0)


def _with(**kw):
    return {"t": T3, "X": X3, **kw}


BAD = [
    ("X ndim", dict(observed=_with(X=X3[0])), r"X of shape \(T, Mo, 3\); got t \(3,\), X \(16, 3\)"),
    ("X last axis", dict(observed=_with(X=X3[..., :2])), r"shape \(T, Mo, 3\).*X \(3, 16, 2\)"),
    ("T mismatch", dict(observed=_with(t=T3[:2])), r"got t \(2,\), X \(3, 16, 3\)"),
    ("Mo 1", dict(observed=_with(X=X3[:, :1])), r"at least 2 points per frame \(Mo ≥ 2\); got Mo = 1"),
    ("negative t", dict(observed=_with(t=T3 - 0.01)), r"times must be ≥ 0.*t\[0\] = -0.01"),
    ("decreasing t", dict(observed=_with(t=T3[::-1])), r"strictly increasing; got t\[0\] = 0.03"),
    ("repeated t", dict(observed=_with(t=np.array([0.0, 0.01, 0.01]))), r"strictly increasing"),
    ("not a step", dict(observed=_with(t=np.array([0.0, 0.01, 0.0305]))), r"whole number of steps dt = 0.001.*t\[2\] = 0.0305"),
    ("t nan", dict(observed=_with(t=np.array([0.0, np.nan, 0.03]))), r"observed 't' must be finite; frame 1"),
    ("X inf", dict(observed=_with(X=np.where(np.arange(3)[:, None, None] == 2, np.inf, X3))), r"observed 'X' must be finite; frame 2"),
    ("only t = 0", dict(observed={"t": T3[:1], "X": X3[:1]}), r"at least one frame after t = 0"),
    ("step inconsistent", dict(observed=_with(step=np.array([0, 10, 20])), dt=None), r"step numbers are inconsistent with t.*frame 1 has step 10"),
    ("step fractional", dict(observed=_with(step=np.array([0, 1.5, 3])), dt=None), r"non-negative whole step numbers"),
    ("step shape", dict(observed=_with(step=np.array([0, 10])), dt=None), r"'step' must hold the step number of each frame, shape \(3,\)"),
    ("coincident", dict(observed=_with(X=np.concatenate([X3[:, :5], X3[:, 4:5], X3[:, 5:12]], 1))), r"frame 0 has coincident consecutive points 4 and 5"),
    ("closing coincident", dict(observed=_with(X=np.concatenate([X3[:, :8], X3[:, :1]], 1))), r"coincident consecutive points 8 and 0"),
    ("points Mo", dict(observed=_with(X=X3[:, :8]), match="points"), r"match='points' needs .* \(8, 3\); the scene's rod has \(16, 3\)"),
    ("bad match", dict(match="closest"), r"match must be one of 'points', 'arclength', 'nearest'; got 'closest'"),
    ("triads arclength", dict(observed=_with(X=X3[:, :8], D=D3), triads=True), r"triads=True compares triads point by point.*match='arclength' with Mo = 8"),
    ("triads no D", dict(triads=True), r"triads=True needs observed triads 'D' .* \(T, 16, 3, 3\); got None"),
    ("noise pair", dict(noise=(0.1, 0.2)), r"noise must be one positive number .* unless triads=True"),
    ("noise triads", dict(observed=_with(D=D3), triads=True, noise=0.1), r"with triads=True, noise must be a pair"),
    ("noise negative", dict(noise=-0.1), r"noise must be positive and finite; got -0.1"),
]  # fmt: skip


@pytest.mark.parametrize("kw, pattern", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_fit_refuses_bad_observations(kw, pattern):
    kw = {"observed": _with(), "dt": DT, **kw}
    observed = kw.pop("observed")
    with pytest.raises(ValueError, match=pattern):
        jaxrod.fit(ROD, observed, "a12", steps=0, **kw)


def test_step_numbers_give_dt_and_an_explicit_dt_overrides_them(observed):
    """With dt=None, dt = t/step; an explicit dt reads the times alone (the steps may be another run's)."""
    from jaxrod.inverse.fit import _observed

    t, _, _, dt, n = _observed(observed, None)
    assert dt == pytest.approx(DT, rel=1e-14) and np.array_equal(n, np.arange(0, 301, EVERY))
    _, _, _, dt, n = _observed(observed, DT / 2)
    assert dt == DT / 2 and np.array_equal(n, np.arange(0, 601, 2 * EVERY))


# ------------------------------------------------------------------------------------------------------
# A least-squares optimizer

LM = optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12)


@pytest.mark.slow  # ~15 s on 2 cores (compiling the Levenberg–Marquardt step)
def test_levenberg_marquardt_recovers_a_and_a3_from_50_percent_off(observed):
    res = jaxrod.fit(
        scene(1.5 * A, 0.5 * A3, B), observed, ("a12", "a3"), optimizer=LM, steps=40, uncertainty=False
    )
    a, a3 = float(res.params["a12"]), float(res.params["a3"])
    iterations = len(res.loss) - 1
    # Noise-free data from the same model: the minimum is a = 0.3, a3 = 0.2 with J = 0, where
    # Levenberg–Marquardt converges quadratically; its rtol 1e-10 on log a stops it well inside 1e-6.
    assert abs(a / A - 1) < 1e-6 and abs(a3 / A3 - 1) < 1e-6
    # fit's loop ends when the solver reports convergence, before the 40 steps allowed run out.
    assert iterations < 40
    assert res.history["a3"].shape == res.loss.shape == (iterations + 1,)
    assert float(res.history["a12"][0]) == pytest.approx(1.5 * A)
    # The recorded iterates are the solver's accepted points: a trust-region step is accepted only when
    # it lowers the loss, so the loss never rises (rejected steps repeat the last value).
    assert np.all(np.diff(np.asarray(res.loss)) <= 0)
    np.testing.assert_allclose(res.scene.moduli.a, [a, a, a3], rtol=1e-14)
    # The returned trajectory is the fitted scene's run (the same compiled solve: equal to round-off).
    np.testing.assert_allclose(
        res.trajectory.X, jaxrod.solve(res.scene, T1, DT, save_every=EVERY).X, rtol=0, atol=1e-13
    )


@pytest.mark.slow  # about 40 s on 2 cores (compiling the gradient of the 300-step loss)
def test_an_optax_step_is_taken_on_log_parameters_with_the_gradient_of_the_loss(observed):
    """One `optax.sgd(lr)` step of `fit` moves θ = log a by −lr ∂J/∂θ, with ∂J/∂θ from central
    differences of the loss that `fit(steps=0)` reports; and each recorded loss is that of the recorded
    iterate."""
    a0, lr, eps = 1.2 * A, 100.0, 1e-5
    res = jaxrod.fit(scene(a0, A3, B), observed, "a12", optimizer=optax.sgd(lr), steps=1, uncertainty=False)
    J = lambda a: float(jaxrod.fit(scene(a, A3, B), observed, "a12", steps=0, uncertainty=False).loss[0])
    g = (J(a0 * np.exp(eps)) - J(a0 * np.exp(-eps))) / (2 * eps)
    a1 = float(res.history["a12"][1])
    assert float(res.history["a12"][0]) == pytest.approx(a0, rel=1e-15) and a1 < a0  # a descent step
    # Central differences in θ with ε = 1e-5: truncation ~ε² ≈ 1e-10 relative; round-off ~ε_mach·J/ε
    # ≈ 1e-16 against g ~ 1e-4, 1e-12 relative; the step log(a1/a0) ≈ 1e-2 carries round-off ~1e-14
    # relative: agreement to 1e-7 leaves a wide margin.
    assert np.log(a1 / a0) == pytest.approx(-lr * g, rel=1e-7, abs=0)
    # The same loss program at the same parameters: equal to round-off of the exp/log round trip.
    assert float(res.loss[0]) == pytest.approx(J(a0), rel=1e-12, abs=0)
    assert float(res.loss[1]) == pytest.approx(J(a1), rel=1e-12, abs=0)
