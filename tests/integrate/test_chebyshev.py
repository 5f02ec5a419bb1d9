"""Runge–Kutta–Chebyshev steps (`jaxrod.chebyshev`, `simulate(method="rkc")`): the stability polynomial
to round-off, the second order, the spectral-radius estimate against the explicit limit, and the Michell
growth rate at Δt far beyond the explicit limit."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import linregress

import jaxrod
from jaxrod import chebyshev as ch
from jaxrod import presets
from jaxrod.integrate.step import initial_state
from jaxrod.scene import centered


@pytest.mark.parametrize("s", [2, 3, 7, 20, 60])
def test_one_step_of_the_linear_problem_is_the_stability_polynomial(s):
    """For y′ = λy one step multiplies y by R_s(z) = a_s + b_s T_s(w₀ + w₁z) (the recursion of the stages
    is the three-term recursion of T_j): equal to round-off (1e-12 relative: a few ulps per stage, s ≤ 60)
    for static and traced s; |R_s| ≤ 1 on [−β(s), 0] and β(s) is inside the measured interval."""
    w0, w1, a_s, b_s = ch.coefficients(s)
    z = -np.linspace(0.0, ch.beta(s), 37)
    R = a_s + b_s * np.polynomial.chebyshev.Chebyshev.basis(s)(w0 + w1 * z)
    for stages in (s, jnp.int32(s)):
        y = ch.chebyshev_step(lambda y: (jnp.asarray(z) * y[0],), (jnp.ones(z.size),), 1.0, stages)[0]
        np.testing.assert_allclose(np.asarray(y), R, rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(R) <= 1 + 1e-12)
    assert ch.beta(s) <= ch.stability_interval(s)


def test_second_order_on_a_nonlinear_system():
    """Global error at t = 1 of a nonlinear two-component system (a pytree) for Δt = 0.1, 0.05, 0.025,
    0.0125 with 6 stages: fitted order in [1.8, 2.2] (second-order scheme)."""
    F = lambda y: (-(y[0] ** 2) + jnp.sin(y[1]), -3.0 * y[1] + y[0] * y[1])
    y0 = (jnp.asarray(1.0), jnp.asarray(0.5))

    def run(dt, s):
        go = jax.jit(
            lambda y: jax.lax.fori_loop(0, round(1.0 / dt), lambda i, y: ch.chebyshev_step(F, y, dt, s), y)
        )
        y = go(y0)
        return np.array([float(y[0]), float(y[1])])

    ref = run(1e-3, 6)
    dts = [0.1, 0.05, 0.025, 0.0125]
    err = [np.linalg.norm(run(dt, 6) - ref) for dt in dts]
    slope = linregress(np.log(dts), np.log(err)).slope
    assert 1.8 <= slope <= 2.2, (err, slope)


def stokes_michell():
    return presets.build(presets.config("michell", model="stokes", n=16, nodes=48))


def test_spectral_radius_is_the_explicit_limit():
    """ρ from `spectral_radius` against 2/`stable_dt`. Dry: the estimate is exact (derived from the
    node-alternating mode), so ρ·stable_dt/2 = 1 to 2% (30 power iterations from a generic vector).
    Stokes (n = 16, 48 nodes): the bisection of scripts/validation/stability_limits.py puts the true limit at
    0.998-1.125x the fitted estimate, i.e. ρ·stable_dt/2 in [0.89, 1.0]; allowed [0.85, 1.02]."""
    rod = jaxrod.ring(64, 2.5, 0, perturbation=(2, 0.01))
    dry = jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Dry(1.0, 1.0))
    radius = eqx.filter_jit(ch.spectral_radius)
    rho, _ = radius(dry, initial_state(dry), iters=200)
    assert float(rho) * jaxrod.stable_dt(dry) / 2 == pytest.approx(1.0, rel=0.02)
    sc = stokes_michell()
    rho, _ = radius(sc, initial_state(sc), iters=60)
    assert 0.85 <= float(rho) * jaxrod.stable_dt(sc) / 2 <= 1.02


def mode2(tr):
    A = jaxrod.diagnostics.mode_series(tr, (2,))[:, 0]
    return jaxrod.diagnostics.growth_rate(np.asarray(tr.t), A, upto=0.3, skip=0.3)


@pytest.mark.slow  # a 4000-step explicit reference run (~40 s on 2 cores)
def test_michell_growth_at_fifty_times_the_explicit_limit():
    """The Stokes Michell ring (n = 16, 48 nodes, ex4 moduli): RKC at Δt = 0.4, 54x `stable_dt`, gives
    the mode-2 growth rate of the explicit midpoint run at 0.5x `stable_dt` to 1% (the accuracy the issue
    asks for; measured 6e-5), with the energy non-increasing at every step (a gradient flow) and the
    triads orthonormal to 1e-12 (they are rotated by exact exponentials)."""
    sc = stokes_michell()
    ref = jaxrod.simulate(sc, 12.0, 0.003, save_every=100, progress=False)
    rkc = jaxrod.simulate(sc, 12.0, 0.4, method="rkc", progress=False)
    assert 0.4 / jaxrod.stable_dt(sc) > 50
    s_ref, s_rkc = mode2(ref), mode2(rkc)
    assert s_rkc == pytest.approx(s_ref, rel=0.01), (s_ref, s_rkc)
    assert np.all(np.diff(rkc.energy) <= 1e-12 * rkc.energy[0])
    D = np.asarray(rkc.D[-1])
    assert np.max(np.abs(np.einsum("kij,klj->kil", D, D) - np.eye(3))) < 1e-12


@pytest.mark.slow  # a convergence study over step sizes (~40 s on 2 cores)
def test_dry_relaxation_converges_at_second_order():
    """A perturbed, twisted Dry ring relaxing, from a state whose stiff (stretch/shear) components have
    already relaxed (2000 midpoint steps): X at T = 3200 `stable_dt` from RKC steps of 320x, 160x, 80x and
    40x `stable_dt` against RKC at 5x; fitted order in [1.8, 2.2] (measured 2.02). From the raw
    perturbed ring the stiff initial transient is damped by R_s(z), not followed, and the errors are not
    O(Δt²) (measured slopes 2.7-4.5, not monotone): the order holds on the slow manifold."""
    rod = jaxrod.ring(32, 2.5, 1, perturbation=(2, 0.05))
    sc = jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Dry(1.0, 1.0))
    sd = jaxrod.stable_dt(sc)
    tr = jaxrod.solve(sc, 1000 * sd, 0.5 * sd, save_every=2000)
    sc = eqx.tree_at(lambda s: (s.rod.X, s.rod.D), sc, (tr.X[-1], tr.D[-1]))
    T = 3200 * sd
    run = lambda m: np.asarray(
        jaxrod.simulate(sc, T, m * sd, save_every=round(3200 / m), method="rkc", progress=False).X[-1]
    )
    ref = run(5)
    mults = [320, 160, 80, 40]
    err = [np.max(np.abs(run(m) - ref)) for m in mults]
    slope = linregress(np.log(mults), np.log(err)).slope
    assert 1.8 <= slope <= 2.2, (err, slope)


@pytest.mark.slow  # compiles a Stokes RKC step to hit the stage limit (~25 s on 2 cores)
def test_rkc_refuses_navier_stokes_and_too_many_stages():
    g = jaxrod.Grid(16, 10.0)
    rod = centered(jaxrod.ring(48, 2.5, 5), 10.0)
    ns = jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.NavierStokes(g, 1.0, 0.01))
    with pytest.raises(ValueError, match="the RKC stepper integrates the rates of a quasi-static scene"):
        jaxrod.simulate(ns, 0.1, 0.01, method="rkc", progress=False)
    sc = stokes_michell()
    st = initial_state(sc)
    # rkc_step is the stepper's step: a step that needs more than max_stages is taken with max_stages
    # and its state made NaN (which stops a run there), and it reports the count it needed.
    new, _, _, need = ch.rkc_step(sc, st, 1.0, ch.initial_vector(st), max_stages=4)
    assert int(need) > 4
    assert not np.any(np.isfinite(np.asarray(new.rod.X)))


def _ffts(jaxpr) -> int:
    """The `fft` equations of a jaxpr, its sub-jaxprs (loop and branch bodies) included, each counted
    once: how many instances of the Stokes rates a compiled program holds (each evaluation of the rates
    is two FFTs, forward and back)."""
    n = 0
    for eqn in jaxpr.eqns:
        n += eqn.primitive.name == "fft"
        for sub in jax.extend.core.jaxprs_in_params(eqn.params):
            n += _ffts(sub)
    return n


def test_a_step_holds_one_instance_of_the_rates():
    """Compile time (issues 28, 31): a step's F(Y₀), its stages and its power iteration share one loop
    body, so the step's program holds the rates once (the FFTs of its jaxpr are those of one rates
    evaluation): `RKC()` (stages chosen per step, its start-up the same loop) and a fixed stage count
    without a start-up; with a start-up twice, the start-up's substeps and the plain step being the two
    branches of a `lax.cond`. `init` holds none with stages chosen per step, one (its power iterations)
    with a fixed count."""
    import jax.extend

    from jaxrod.integrate.adaptive import rotation_rates

    rod = jaxrod.ring(16, 1.0, 0, perturbation=(2, 0.05))
    scene = jaxrod.Scene(
        centered(rod, 4.0), jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Stokes(jaxrod.Grid(8, 4.0), 0.1)
    )
    state = jaxrod.State(scene.rod)
    F, _, y0 = rotation_rates(scene, state.rods, state.t)
    one = _ffts(jax.make_jaxpr(F)(y0).jaxpr)
    assert one == 2  # forward and back
    for stepper, in_step, in_init in [
        (jaxrod.RKC(), 1, 0),
        (jaxrod.RKC(stages=6, startup=0), 1, 1),
        (jaxrod.RKC(stages=6), 2, 1),
    ]:
        init, carry = jax.make_jaxpr(lambda s: stepper.init(scene, s, 0.1), return_shape=True)(state)
        step = jax.make_jaxpr(lambda s, c: stepper.step(scene, s, 0.1, c))(state, carry)
        assert (_ffts(step.jaxpr), _ffts(init.jaxpr)) == (in_step * one, in_init * one), stepper
