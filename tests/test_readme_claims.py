"""The README's headline figures, each at a small size, in the default suite (`make test`).

README.md's two tables ("Headline figures") quote what the long studies measure (docs/validation.md,
scripts/). Each test here is the smallest version of one row that still asserts the fact behind the
figure: a fit that converges, a Stokes gradient against central differences, the order in Δt, SIGKILL
then resume, contact keeping the linking number, the Michell growth rate against linear stability.
Each docstring names its row. The scenes are tiny (a 24-node ring of radius 1; an 8³ Stokes grid), in
float64, and the rings share one shape so that their programs compile once.

Rows already checked by a default test elsewhere (not repeated here):

- "loads by AD against the hand-written eqs. (84)–(89)": tests/loads/test_loads.py::
  test_internal_loads_match_hand, test_rod_loads_match_hand, test_smallest_rods_match_hand.
- "`jaxrod.step` against an independent NumPy IB step (Stokes, NS, couples on/off, open rods)":
  tests/integrate/test_reference_ib.py::test_stokes_step_matches_numpy_reference,
  test_navier_stokes_step_matches_numpy_reference; tests/loads/test_open_rods.py::
  test_bent_open_rod_relaxes_with_free_ends (its first 10 steps against the reference).
- "coupled step, order in Δt", the Dry figures: tests/integrate/test_simulate.py::
  test_second_order_in_time[dry] (the Stokes figures: `test_stokes_step_is_second_order_in_dt` below).
- "Michell threshold of the discrete ring": tests/statics/test_stability.py::
  test_twist_beyond_michell_is_unstable_in_mode_two (the unstable mode-2 pair past the threshold).
- "Michell threshold from a 16-member twist ensemble (Stokes)": tests/integrate/test_simulate.py::
  test_michell_threshold_in_stokes (mode 2 decays at 0.9 × and grows at 1.1 × the threshold of
  `analytic.michell_twist`).
- "explicit Δt limit, measured by bisection ÷ `stable_dt`": tests/integrate/test_timestep.py::
  test_dry_limit_is_the_derived_bound, test_grid_limit_within_the_fitted_band.
- "gradients through `solve` against central differences", NS and Dry: tests/inverse/test_gradients.py::
  test_gradient_matches_finite_differences[navier-stokes], [dry] (Stokes: below).
- Performance table, "compile per preset; a second process with the compilation cache":
  tests/frontends/test_compilation_cache.py::test_second_process_loads_its_programs_from_the_cache[relax],
  test_second_simulate_of_the_same_structure_compiles_nothing. The other performance rows are
  timings, which tests never assert (scripts/bench_*.py measure them).

- "twirling–whirling threshold of a motor-driven rod": tests/validation/test_whirl.py (the reference
  Γ_c against an independent finite-difference solve; decay below and growth above it in a run).
- "sedimenting ring against slender-body theory; twirling rod against 4πμa²ω":
  tests/validation/test_twirl_sediment.py (the ring at R = 6h both ways; the line radius's order 2
  in h/c; the motor-driven rod's steady couple).

Rows with no default test yet (the slow set or a script only): the discrete threshold's value and its
order 2.0 in n (tests/statics/test_stability.py, slow: at 16, 32, 64 nodes the order is 2.15, not yet
asymptotic, and the scan takes about 2 min); "Michell ring at a fixed delta width c = R/4"
(scripts/bench/bench_accuracy.py).
"""

import os
import signal
import subprocess
import sys
import textwrap

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from scipy.stats import linregress

import jaxrod
from jaxrod._reference.processes import RUN_PREAMBLE, kill_once_frames_are_written
from jaxrod.integrate.step import State, step
from jaxrod.rod.tangent import perturb
from jaxrod.scene import centered

# One ring shape for every test: 24 nodes, radius 1 (Δs = 0.26). With a = a₃ Michell's threshold is
# √3 = 1.73 turns, so twist 1 is stable and twist 2 is not; b = 10 keeps the stretch modes (and so the
# explicit step's limit) only ~100× faster than the bending ones.
M, R = 24, 1.0
MODULI = jaxrod.Moduli([1.0, 1.0, 1.0], 10.0)
DRY = jaxrod.Dry(1.0, 1.0)  # ζ = ζ_r: the mobility is 1/(ζΔs) times the identity
L, N = 4.0, 8  # the Stokes box: h = 0.5 ≈ 2Δs


def ring(twist=1, amp=0.1, mode=2):
    return jaxrod.ring(M, R, twist, perturbation=(mode, amp))


def stokes_scene(moduli=MODULI, mu=1.0):
    return jaxrod.Scene(centered(ring(), L), moduli, jaxrod.Stokes(jaxrod.Grid(N, L), mu))


# --------------------------------------------------------------------------------------------------
# validation table
# --------------------------------------------------------------------------------------------------


def test_stokes_step_is_second_order_in_dt():
    """README row "coupled step, order in Δt (X, D)", Stokes (2.07, 2.09 at n = 16, 48 nodes): the
    self-convergence of X and D at t = 0.2 over four step sizes, Δt = 0.02 / 2ᵏ, fitted order in
    [1.8, 2.2], the band of tests/integrate/test_simulate.py (a second-order scheme; the fitted slope of
    three differences carries ±0.1 of higher-order terms at these Δt).

    One compiled loop serves every Δt (Δt and the step count are arguments), so the four runs cost
    one compilation."""
    scene = stokes_scene()
    assert 0.02 < jaxrod.stable_dt(scene)  # every Δt is stable

    @jax.jit
    def run(dt, n):
        return jax.lax.fori_loop(0, n, lambda i, s: step(scene, s, dt), State(scene.rod))

    T, dts = 0.2, [0.02, 0.01, 0.005, 0.0025]
    out = [run(dt, round(T / dt)).rod for dt in dts]
    for field in ("X", "D"):
        err = [float(jnp.max(jnp.abs(getattr(a, field) - getattr(b, field)))) for a, b in zip(out, out[1:])]
        order = linregress(np.log(dts[:-1]), np.log(err)).slope
        print(f"Stokes {field}: differences {err}, fitted order {order:.3f}")
        assert 1.8 <= order <= 2.2, (field, order, err)
    # The ring moved by far more than the differences measured (not a frozen state).
    assert float(jnp.max(jnp.abs(out[-1].X - scene.rod.X))) > 1e3 * err[-1]


def _loss(sc):
    """Displacements and energy changes over 6 steps (as in tests/inverse/test_gradients.py): the loss
    depends on every parameter through the whole coupled step (AD loads, spreading, the Stokes solve,
    interpolation)."""
    tr = jaxrod.solve(sc, 6 * 0.01, 0.01, save_every=2, checkpoint_every=3)
    w = jnp.cos(jnp.arange(tr.X[0].size, dtype=tr.X.dtype)).reshape(tr.X[0].shape)
    return jnp.sum((tr.X[1:] - tr.X[0]) * w) + jnp.sum(tr.energy[1:] - tr.energy[0])


@pytest.mark.slow  # ~25 s on 2 cores: in the slow set since issue 30 (make test's 8-minute budget)
def test_stokes_gradient_through_solve_matches_central_differences():
    """README row "gradients through `solve` against central differences" (≤ 2.7e-7 relative), the
    Stokes case: one reverse pass through a checkpointed `jaxrod.solve` gives d/da₁, d/dκ₃, d/dμ and
    d/dX[3, 2]; each agrees with a central difference to 1e-6 relative.

    Tolerance: ε = 1e-4·|p| (1e-5 for the point) makes the central difference's truncation error
    O(ε²) ~ 1e-8 relative (the loss is smooth: the 4-point delta is C¹, everything else analytic), and
    its round-off ~1e-16·|loss|/(ε|g|) ≤ 1e-10; 1e-6 is far above both and far below any error of the
    adjoint (a dropped term of the step changes the gradient at O(1))."""
    moduli = jaxrod.Moduli([1.0, 1.0, 1.0], 10.0, [0.0, 0.0, 0.2])  # κ₃ ≠ 0: a relative ε exists
    sc = stokes_scene(moduli)
    g = eqx.filter_jit(eqx.filter_grad(_loss))(sc)
    f = eqx.filter_jit(_loss)
    for name in ("a1", "kappa3", "mu"):
        p = float(jaxrod.get_parameter(sc, name))
        eps = 1e-4 * abs(p)
        fd = float(f(jaxrod.set_parameter(sc, name, p + eps))) - float(
            f(jaxrod.set_parameter(sc, name, p - eps))
        )
        fd /= 2 * eps
        ad = float(jaxrod.get_parameter(g, name))
        print(f"d/d{name}: AD {ad:.10e} FD {fd:.10e}")
        assert abs(ad - fd) <= 1e-6 * abs(fd), (name, ad, fd)
    eps = 1e-5
    shift = lambda e: eqx.tree_at(lambda s: s.rod.X, sc, sc.rod.X.at[3, 2].add(e))
    fd = (float(f(shift(eps))) - float(f(shift(-eps)))) / (2 * eps)
    print(f"d/dX[3,2]: AD {float(g.rod.X[3, 2]):.10e} FD {fd:.10e}")
    assert abs(float(g.rod.X[3, 2]) - fd) <= 1e-6 * abs(fd)


KILLED_RUN = RUN_PREAMBLE + (
    "scene = jaxrod.Scene(jaxrod.ring({M}, {R}, 1, perturbation=(2, 0.1)), "
    "jaxrod.Moduli([1.0, 1.0, 1.0], 10.0), jaxrod.Dry(1.0, 1.0))\n"
    "jaxrod.simulate(scene, {t1}, {dt}, save_every={every}, frames_per_chunk=1, out={path!r}, "
    "progress=False)\n"
)
KILL_DT, KILL_EVERY, KILL_FRAMES = 0.002, 1000, 60  # 60 000 steps (t1 = 120): ~10 ms per frame, 0.6 s in all


def _killed_scene():
    return jaxrod.Scene(ring(), MODULI, DRY)


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    """README row "SIGKILL mid-run, then `resume`" (the uninterrupted run's final state to 1e-12): a
    `simulate` in another process is killed with SIGKILL once some of its frames are on disk; the file
    opens with those frames, and `simulate(resume=...)` reaches the uninterrupted run's frames. The
    same deterministic steps in the same order: equal to round-off, 1e-12 of |X| ~ 1."""
    t1 = KILL_DT * KILL_EVERY * KILL_FRAMES
    kw = dict(save_every=KILL_EVERY, frames_per_chunk=1, progress=False)
    full = jaxrod.simulate(_killed_scene(), t1, KILL_DT, **kw)  # first: its programs reach the cache
    path = tmp_path / "killed.h5"
    code = textwrap.dedent(KILLED_RUN).format(M=M, R=R, t1=t1, dt=KILL_DT, every=KILL_EVERY, path=str(path))
    proc = subprocess.Popen([sys.executable, "-c", code], env=os.environ.copy())
    kill_once_frames_are_written(proc, path, 5)
    assert proc.returncode == -signal.SIGKILL
    partial = jaxrod.load(path)
    assert 5 <= len(partial) < KILL_FRAMES + 1, len(partial)  # killed mid-run
    np.testing.assert_array_equal(partial.X, full.X[: len(partial)])  # the flushed frames are whole
    resumed = jaxrod.simulate(_killed_scene(), t1, KILL_DT, resume=path, **kw)
    assert len(resumed) == len(full) == KILL_FRAMES + 1
    np.testing.assert_array_equal(resumed.step, full.step)
    np.testing.assert_allclose(resumed.X, full.X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resumed.D, full.D, rtol=0, atol=1e-12)
    assert float(np.max(np.abs(full.X[-1] - full.X[0]))) > 1e-3  # the run did move


def _hopf_link(stiffness):
    """Two linked rings of radius 1, each with 2 turns of twist: A in the xy-plane about the origin, B
    in the xz-plane through A's centre; body forces of 1 per length pull them apart along x, so that
    they press against each other where they link; `jaxrod.Contact` of distance d = 0.3 and the given
    stiffness between them."""
    a, b = ring(2, 0.01, 2), ring(2, 0.01, 3)
    Rx = jnp.asarray([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # 90° about x
    B = jaxrod.Rod(b.X @ Rx.T + jnp.asarray([R, 0.0, 0.0]), b.D @ Rx.T, b.ds)
    F = jnp.asarray([1.0, 0.0, 0.0])
    terms = (jaxrod.BodyForce(-F, rods=(0,)), jaxrod.BodyForce(F, rods=(1,)))
    return jaxrod.Scene((a, B), MODULI, DRY, terms=terms + (jaxrod.Contact(CONTACT_DISTANCE, stiffness),))


CONTACT_DISTANCE = 0.3


def _hopf_series(tr):
    mutual, own, gap = [], [], []
    for i in range(len(tr)):
        A, B = tr.rod(i)
        mutual.append(float(jaxrod.topology.linking_number(A.X, B.X)))
        own.append([float(jaxrod.topology.rod_linking_number(r)) for r in (A, B)])
        gap.append(float(np.min(np.linalg.norm(np.asarray(A.X)[:, None] - np.asarray(B.X)[None], axis=-1))))
    return np.array(mutual), np.array(own), np.array(gap)


def test_contact_keeps_the_linking_number_of_a_hopf_link():
    """README row "Hopf link of two twisted rings with contact" (mutual linking number −1 to 1e-10 at
    every frame; rings ≥ 0.63 apart for d = 0.6), small: two linked 24-node rings pulled against each
    other for t = 0.8 (Dry, where nothing but contact keeps rods apart).

    - With `jaxrod.Contact` (d = 0.3, k = 40: the barrier integrated along the segments needs ~4× the
      stiffness of the segment-distance one at Δs ≈ d, docs/terms.md) the mutual linking number stays −1
      to 1e-10 at every frame (Gauss's integral of two closed polygons, computed exactly: an integer to
      round-off unless one ring passes through the other), each ring's own Lk stays 2 to 1e-9, the rings
      stay at least 0.85 d apart (measured 1.00 d; the margin is the overlap of a pair pressed by the
      pull), and the energy, contact and body forces included, never rises above round-off (a gradient
      flow).
    - Without contact the same pull takes one ring through the other: the mutual linking number
      changes, which shows that the test can fail."""
    dt = 0.5 * jaxrod.stable_dt(_hopf_link(40.0))  # the limit includes the contact spring
    steps = round(0.8 / dt / 10) * 10
    # The control without contact is the same scene with a vanishing stiffness (k = 1e-12: forces ≤ 1e-12),
    # so that both runs are one compiled program.
    runs = {
        contact: jaxrod.simulate(_hopf_link(k), steps * dt, dt, save_every=steps // 10, progress=False)
        for contact, k in ((True, 40.0), (False, 1e-12))
    }
    mutual, own, gap = _hopf_series(runs[True])
    print(f"contact: mutual Lk {mutual.min():.12f}…{mutual.max():.12f}, smallest gap {gap.min():.4f}")
    assert gap[0] > 2 * CONTACT_DISTANCE and gap.min() < 1.5 * CONTACT_DISTANCE  # they did meet
    np.testing.assert_allclose(mutual, -1.0, rtol=0, atol=1e-10)
    np.testing.assert_allclose(own, 2.0, rtol=0, atol=1e-9)
    assert gap.min() >= 0.85 * CONTACT_DISTANCE
    E = np.asarray(runs[True].energy)
    assert np.all(np.diff(E) <= 1e-13 * abs(E[0])), np.max(np.diff(E))
    mutual_free, _, _ = _hopf_series(runs[False])
    assert abs(mutual_free[-1] + 1.0) > 0.5, mutual_free  # without contact: one passed through the other


def test_michell_growth_rate_is_the_linear_stability_prediction():
    """README rows "Michell threshold of the discrete ring" and "Michell threshold from a twist ensemble
    … against linear stability" (agreement of the dynamics with `jaxrod.stability`), small: a Dry ring
    started on the lowest eigenmode of the energy Hessian at its equilibrium, one member past Michell's
    threshold (twist 2) and one below it (intrinsic twist κ₃ = 0.5 leaves 1.5 excess turns, below
    √3 = 1.73).

    - The equilibrium is the unperturbed ring relaxed by the same Dry run (its radius settles at the
      stretch modes' rate ~b/(ζR²) = 10, to round-off by t = 4; the symmetric ring's unstable modes
      grow from round-off only): the energy gradient is ≤ 1e-12 there, and `jaxrod.relax` gives the
      same ring to 1e-12 (measured 3e-15, 8e-14); this reuses the run's program instead of compiling
      `relax`.
    - With ζ = ζ_r the linearized Dry dynamics is d(δX, δΩ)/dt = −H (δX, δΩ)/(ζΔs), so a start on the
      eigenvector of eigenvalue λ grows at σ = −λ/(ζΔs): positive past the threshold (the mode-2
      pair), negative below it. The measured rate (the slope of log |X − X_eq| over t = 1…4) agrees
      with it to 1e-4 relative (measured 1.8e-7, 3e-8). Tolerance: the midpoint step's error in a rate
      is (σΔt)²σ/6 ~ 1e-7 relative at Δt = 2e-3; the start ε = 1e-6 keeps the nonlinear terms,
      relative size ε e^{σt} ≤ 1e-5, and the faster modes they excite, below 1e-4; a wrong mobility or
      a mode of another eigenvalue misses by ≥ 4% (the gap to the next eigenvalue)."""
    from jaxrod.statics.linear_stability import fourier_mode

    eps, dt, every, frames = 1e-6, 2e-3, 100, 20  # t = 0.2 … 4, one program for both runs
    run = lambda rod, moduli: jaxrod.simulate(
        jaxrod.Scene(rod, moduli, DRY), frames * every * dt, dt, save_every=every, progress=False
    )
    for kappa3, unstable in ((0.0, True), (0.5, False)):
        moduli = jaxrod.Moduli(MODULI.a, MODULI.b, [0.0, 0.0, kappa3])
        eq = run(ring(2, 0.0), moduli).rod(-1)
        gX, tau = jaxrod.energy_gradient(eq, moduli)
        assert max(float(jnp.max(jnp.abs(gX))), float(jnp.max(jnp.abs(tau)))) <= 1e-12
        st = jaxrod.stability(eq, moduli)
        lam = np.asarray(st.eigenvalues)
        sigma = -lam[0] / (DRY.drag * eq.ds)
        assert (sigma > 0) == unstable, lam[:3]
        assert abs(lam[1] / lam[0] - 1) < 1e-8 and abs(lam[2] / lam[0] - 1) > 0.04  # a pair, set apart
        assert fourier_mode(eq, st.mode(0)[0]) == 2
        tr = run(perturb(eq, eps * st.modes[0]), moduli)
        amp = np.linalg.norm(np.asarray(tr.X) - np.asarray(eq.X)[None], axis=(1, 2))
        t = np.asarray(tr.t)
        rate = np.polyfit(t[t >= 1.0], np.log(amp[t >= 1.0]), 1)[0]
        print(f"κ₃ = {kappa3}: measured σ {rate:.8f}, predicted {float(sigma):.8f}, eigenvalues {lam[:3]}")
        assert abs(rate / sigma - 1) <= 1e-4, (rate, sigma)


# --------------------------------------------------------------------------------------------------
# performance table: the facts behind the timings
# --------------------------------------------------------------------------------------------------


@pytest.mark.slow  # ~13 s on 2 cores: in the slow set since issue 30 (make test's 8-minute budget)
def test_fit_converges_to_the_true_moduli():
    """README row "fit of a, a₃ to a buckling ring … from 50% off" (Levenberg–Marquardt) and
    docs/validation.md's "`fit` from 50% off, noise-free synthetic data", small: the 24-node ring
    with 2 turns of twist and a mode-2 bend relaxing in Dry, observed for 60 steps (t = 0.12, a frame
    every 10 steps); `fit` with Levenberg–Marquardt from a₁₂ = 1.5 and a₃ = 0.5 (50% off) stops by
    itself at the truth.

    Noise-free data from the same model: the minimum is a = a₃ = 1 with zero loss, where
    Levenberg–Marquardt converges quadratically; its rtol 1e-10 on the parameters stops it well inside
    1e-6 relative (a fit that stopped early, or a wrong gradient, is off by far more)."""
    truth = jaxrod.Scene(ring(2, 0.2, 2), MODULI, DRY)
    observed = jaxrod.solve(truth, 60 * 0.002, 0.002, save_every=10)
    start = jaxrod.set_parameter(jaxrod.set_parameter(truth, "a12", 1.5), "a3", 0.5)
    lm = optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12)
    res = jaxrod.fit(start, observed, ("a12", "a3"), optimizer=lm, steps=40, uncertainty=False)
    a, a3 = float(res.params["a12"]), float(res.params["a3"])
    iterations = len(res.loss) - 1
    print(f"LM: a = {a:.12f}, a3 = {a3:.12f} after {iterations} iterations; loss {float(res.loss[-1]):.2e}")
    assert abs(a - 1) < 1e-6 and abs(a3 - 1) < 1e-6
    assert iterations < 40  # it converged by its own criterion, not by running out of steps
    assert float(res.loss[-1]) < 1e-12 * float(res.loss[0])
