"""`jaxrod.fit`'s standard errors and covariance (the Gauss–Newton / Laplace approximation at the fitted
values): against a finite-difference Jacobian in NumPy, and against the spread of independent fits."""

import numpy as np
import optimistix as optx
import pytest
from test_fit import A3, DT, EVERY, T1, A, B, scene

import jaxrod


@pytest.fixture(scope="module")
def observed():
    return jaxrod.solve(scene(A, A3, B), T1, DT, save_every=EVERY)


P0 = {"a12": 1.2 * A, "a3": 0.8 * A3}  # a point off the optimum, so RSS > 0 without noise


def _scene(p):
    return scene(p["a12"], p["a3"], B)


def _fd_jacobian(observed, what=("X",), p0=P0):
    """The residuals r(p) and the central-difference ∂r/∂p `(N, 2)` in natural units (a12, a3)."""

    def r(p):
        tr = jaxrod.solve(_scene(p), T1, DT, save_every=EVERY)
        return np.concatenate(
            [(np.asarray(getattr(tr, k)) - np.asarray(getattr(observed, k))).ravel() for k in what]
        )

    cols = []
    for name in p0:
        # ε = 1e-5·p: truncation O(ε²) ~ 1e-10 relative (the run is smooth in the moduli); round-off
        # ~ε_mach·|X|/(ε p) ~ 1e-10 of the O(0.1–1) entries. Either is far below the 1e-6 asserted below.
        eps = 1e-5 * p0[name]
        up, dn = dict(p0), dict(p0)
        up[name] += eps
        dn[name] -= eps
        cols.append((r(up) - r(dn)) / (2 * eps))
    return r(p0), np.stack(cols, 1)


def test_covariance_is_sigma2_inverse_JTJ_of_a_finite_difference_jacobian(observed):
    res = jaxrod.fit(_scene(P0), observed, ("a12", "a3"), steps=0)
    r, J = _fd_jacobian(observed)
    N, P = J.shape
    s2 = np.sum(r**2) / (N - P)
    cov = s2 * np.linalg.inv(J.T @ J)
    # σ̂ from the same residuals (the fit's own at P0): round-off only.
    assert float(res.noise) == pytest.approx(np.sqrt(s2), rel=1e-12)
    # The FD Jacobian is good to ~1e-9 relative (above); the covariance to the same order.
    np.testing.assert_allclose(res.covariance, cov, rtol=1e-6)
    np.testing.assert_allclose([res.stderr["a12"], res.stderr["a3"]], np.sqrt(np.diag(cov)), rtol=1e-6)
    assert res.stderr["a12"].shape == () and res.covariance.shape == (2, 2)
    corr = np.asarray(res.correlation)
    assert corr[0, 1] == pytest.approx(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1]), rel=1e-6)

    # A given noise replaces σ̂: the covariance scales by (σ/σ̂)², exactly (same Jacobian).
    res2 = jaxrod.fit(_scene(P0), observed, ("a12", "a3"), steps=0, noise=0.01)
    np.testing.assert_allclose(res2.covariance, res.covariance * (0.01**2 / s2), rtol=1e-12)


@pytest.mark.slow  # ~7 s on 2 cores; the centerline case above is quick
def test_triad_covariance_is_the_sandwich_of_the_loss_weights(observed):
    """With triads the loss weights W need not be Σ⁻¹: Cov = (JᵀWJ)⁻¹ JᵀWΣWJ (JᵀWJ)⁻¹ (NumPy, FD)."""
    sx, sd, w_D = 0.01, 0.2, 0.3
    res = jaxrod.fit(
        _scene(P0), observed, ("a12", "a3"), steps=0, triads=True, triad_weight=w_D, noise=(sx, sd)
    )
    r, J = _fd_jacobian(observed, ("X", "D"))
    T, Mx, M = observed.X.shape[0], observed.X.shape[1], observed.D.shape[1]
    NX = T * Mx * 3
    Xo = np.asarray(observed.X)
    scale = np.mean(np.sum((Xo - Xo.mean(axis=1, keepdims=True)) ** 2, -1))
    w = np.r_[np.full(NX, 1 / (T * Mx * scale)), np.full(r.size - NX, w_D / (T * M))]
    s2 = np.r_[np.full(NX, sx**2), np.full(r.size - NX, sd**2)]
    Ainv = np.linalg.inv(J.T @ (w[:, None] * J))
    cov = Ainv @ (J.T @ ((w**2 * s2)[:, None] * J)) @ Ainv
    # FD Jacobian to ~1e-9 (above): 1e-6.
    np.testing.assert_allclose(res.covariance, cov, rtol=1e-6)
    # The sandwich is not the naive inverse: the check above is not vacuous.
    naive = np.linalg.inv(J.T @ (J / s2[:, None]))
    assert np.max(np.abs(naive / cov - 1)) > 1e-2


def test_undetermined_parameter_gives_inf_stderr_and_a_warning(observed):
    # A parameter the loss does not depend on (a zero Jacobian column), through fit's covariance at the
    # fit's own residuals and Jacobian. (fit itself refuses the overlapping names, ("a1", "a"), that
    # once made one: a after a1 overwrote it.)
    from jaxrod.inverse import observations, problem

    sc = _scene(P0)
    obs = observations.observations(sc, observed, None, None, False)
    stepper = problem.check_stepper(sc, jaxrod.Midpoint(), obs.dt)
    prob, theta, data = problem.set_up(sc, ("a12", "a3"), obs, stepper, None, False, 1.0)
    jac, (r, _, _) = problem.jacobian(prob, sc, theta, data)
    jac = {**jac, "a12": 0 * jac["a12"]}
    with pytest.warns(RuntimeWarning, match="do not determine a12"):
        stderr, cov, _ = problem.covariance(prob, sc, theta, r, jac, data, None)
    assert np.isinf(stderr["a12"])
    assert np.isfinite(stderr["a3"]) and stderr["a3"] > 0
    assert np.all(np.isnan(np.asarray(cov)[0, :])) and np.all(np.isnan(np.asarray(cov)[:, 0]))
    assert np.isfinite(np.asarray(cov)[1, 1])


# ------------------------------------------------------------------------------------------------------
# The statistical check: reported standard errors against the spread of independent fits.

SIGMA = 0.01  # 1% of the ring radius (1.03)
K = 48


@pytest.mark.slow  # about 70 s on 2 cores: 48 Levenberg–Marquardt fits and their compilation
def test_standard_errors_match_the_spread_of_fits_under_noise(observed):
    # Frames after t = 0 only: the initial rod is the true one (the scene's), not a noisy frame.
    t, Xtrue, step = np.asarray(observed.t[1:]), np.asarray(observed.X[1:]), np.asarray(observed.step[1:])
    rng = np.random.default_rng(20240607)
    solver = optx.LevenbergMarquardt(rtol=1e-9, atol=1e-12)
    fitted, stderr, noise = [], [], []
    for _ in range(K):
        data = {"t": t, "X": Xtrue + SIGMA * rng.standard_normal(Xtrue.shape), "step": step}
        res = jaxrod.fit(scene(1.05 * A, 0.95 * A3, B), data, ("a12", "a3"), optimizer=solver, steps=40)
        assert len(res.loss) < 41  # converged (the solver terminated)
        fitted.append([float(res.params["a12"]), float(res.params["a3"])])
        stderr.append([float(res.stderr["a12"]), float(res.stderr["a3"])])
        noise.append(float(res.noise))
    fitted, stderr = np.asarray(fitted), np.asarray(stderr)
    spread = fitted.std(axis=0, ddof=1)
    reported = stderr.mean(axis=0)
    print(f"spread {spread}, reported {reported}, ratio {spread / reported}, mean {fitted.mean(0)}")
    # The sample std of K = 48 values has a relative std of 1/√(2(K − 1)) ≈ 0.10: a factor 1.5 is 4σ
    # above and (1/1.5 = 0.67) 3.2σ below, so a correct stderr fails with probability ~1e-3 per parameter;
    # the reported errors vary little between samples (σ̂ from 1440 residuals: 2%).
    assert np.all(spread / reported < 1.5) and np.all(spread / reported > 1 / 1.5)
    # The estimates are unbiased to first order: the mean is within 4 standard errors of the mean.
    assert np.all(np.abs(fitted.mean(0) - [A, A3]) < 4 * reported / np.sqrt(K))
    # σ̂² = RSS/(N − P) estimates σ²: relative std of σ̂ is 1/√(2N) ≈ 2% for N = 1440; 10% is 5σ.
    assert np.all(np.abs(np.asarray(noise) / SIGMA - 1) < 0.1)
