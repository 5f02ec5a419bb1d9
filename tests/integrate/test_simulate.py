"""The coupled rod–fluid dynamics (eqs. 93–98 with 84–89): scenes, the step, simulate."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import linregress

import jaxrod
from jaxrod.coupling.exchange import forcing
from jaxrod.fluid.grid import laplacian
from jaxrod.integrate import simulation
from jaxrod.integrate.step import State, rates, step
from jaxrod.scene import centered

L, R, M, N = (
    10.0,
    2.5,
    48,
    16,
)  # ex4's box, radius and fluid, at the small size of the issue (n = 16, 48 nodes)
EX4 = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)


def ring(twist=3, amp=0.1, mode=2, nodes=M):
    return centered(jaxrod.ring(nodes, R, twist, perturbation=(mode, amp)), L)


def fluid(kind, n=N):
    g = jaxrod.Grid(n, L)
    if kind == "stokes":
        return jaxrod.Stokes(g, 0.01)
    if kind == "ns":
        return jaxrod.NavierStokes(g, 1.0, 0.01)
    return jaxrod.Dry(1.0, 1.0)


@pytest.mark.slow  # ~35 s on 2 cores; both couple forms are also in tests/integrate/test_reference_ib.py
def test_couple_support_equals_curl_then_interpolate():
    """The gradient-of-delta couple terms equal eqs. (95) and (98) as written (curl on the grid) to
    round-off: they are the same sums rearranged by summation by parts (eq. 97)."""
    for cells in (1, 2):
        g = jaxrod.Grid(16, 5.0)
        d = jaxrod.Delta(cells * g.h)
        k = jax.random.split(jax.random.PRNGKey(cells), 3)
        u = jax.random.normal(k[0], (3, 16, 16, 16))
        p = jax.random.uniform(k[1], (7, 3)) * 5.0
        Nc = jax.random.normal(k[2], (7, 3))
        s = jaxrod.couple_support(g, d, p)
        a, b = jaxrod.couple_interpolate(g, u, s), jaxrod.angular_velocity(g, d, u, p)
        assert jnp.max(jnp.abs(a - b)) <= 1e-13 * jnp.max(jnp.abs(b))  # ~64 terms of O(1): round-off
        a, b = jaxrod.couple_spread(g, Nc, s), jaxrod.spread_couple(g, d, p, Nc)
        assert jnp.max(jnp.abs(a - b)) <= 1e-13 * jnp.max(jnp.abs(b))


@pytest.mark.parametrize("couples", [True, False])
def test_stokes_power_balance(couples):
    """Semi-discrete energy law of a Stokes scene: dE/dt = Σ ∂E/∂X·U + Σ τ·Ω (the rate of the energy
    along the motion) equals −Σ_x u·f h³ = −μ Σ_x u·(−Δ_h u) h³, the viscous dissipation of the discrete
    Stokes flow (eqs. 96, 99). Without couple exchange the local rotational drag adds −Σ|τ|²/ζ_r."""
    scene = jaxrod.Scene(ring(), EX4, fluid("stokes"), couples=couples)
    rod = scene.rod
    gX, tau = jaxrod.energy_gradient(rod, EX4)
    U, W = rates(scene, rod)
    g = scene.fluid.grid
    f, *_ = forcing(g, scene.fluid.delta, (rod,), [gX], [tau], couples)
    u = jaxrod.stokes_solve(g, f, scene.fluid.mu)
    power = jnp.sum(gX * U) + jnp.sum(tau * W)
    dissipation = 0.01 * jnp.sum(u * -laplacian(g, u)) * g.h**3
    if not couples:
        dissipation = dissipation + jnp.sum(tau * tau) / jaxrod.scene.rotational_drag(scene.fluid)
    assert power < 0
    assert abs(power + dissipation) <= 1e-11 * abs(power)  # identities of the discrete operators


# The Stokes case (~30 s on 2 cores) runs with the slow studies; NS and Dry in the default set.
@pytest.mark.parametrize(
    "kind",
    [pytest.param("stokes", marks=pytest.mark.slow), pytest.param("ns", marks=pytest.mark.slow), "dry"],
)  # NS (~35 s) too since issue 19, for the make test budget
def test_second_order_in_time(kind):
    """Self-convergence of the centerline and the triads at a fixed time over four step sizes: the
    fitted order of ‖X_Δt − X_Δt/2‖ lies in [1.8, 2.2] (formally second-order schemes, `jaxrod.step`)."""
    dts, T = {
        "stokes": ([0.002, 0.001, 0.0005, 0.00025], 0.2),
        "ns": ([0.02, 0.01, 0.005, 0.0025], 0.4),
        "dry": ([0.0004, 0.0002, 0.0001, 0.00005], 0.04),
    }[kind]
    scene = jaxrod.Scene(ring(), EX4, fluid(kind))
    out = [jaxrod.simulate(scene, T, dt, save_every=round(T / dt), progress=False) for dt in dts]
    errs = {}
    for field in ("X", "D"):
        err = [np.max(np.abs(getattr(a, field)[-1] - getattr(b, field)[-1])) for a, b in zip(out, out[1:])]
        order = linregress(np.log(dts[:-1]), np.log(err)).slope
        print(f"{kind} {field}: fitted order {order:.3f}")
        assert 1.8 <= order <= 2.2, (field, order, err)
        errs[field] = err
    # The ring moved well beyond the differences of X measured (the test is not of a frozen state).
    assert np.max(np.abs(out[-1].X[-1] - out[-1].X[0])) > 1e3 * errs["X"][-1]


@pytest.mark.parametrize("kind", ["stokes", "ns"])
def test_energy_non_increasing(kind):
    """Stokes: the elastic energy decreases at every step; NS: elastic + kinetic energy does. The
    semi-discrete law is exact (test above); the explicit step adds O(Δt³) per step, far below the
    dissipation Δt·D at these Δt (a rise above round-off, 1e-13·E, fails the test)."""
    dt = 0.002 if kind == "stokes" else 0.01
    scene = jaxrod.Scene(ring(twist=3, amp=0.2), EX4, fluid(kind))
    tr = jaxrod.simulate(scene, 300 * dt, dt, save_every=1, progress=False)
    E = np.asarray(tr.total_energy)
    assert np.all(np.diff(E) <= 1e-13 * E[0]), np.max(np.diff(E))
    assert E[-1] < E[0] - 1e-4 * E[0]  # and it does dissipate


@pytest.mark.slow  # relaxations and Stokes and NS runs (~40 s on 2 cores)
def test_rest_state_stays_at_rest():
    """A ring at its discrete dry equilibrium (`jaxrod.relax`) stays at rest in Stokes and NS fluid: the
    velocities are at round-off scale, 1e-9 of those of the unrelaxed ring."""
    rod0 = centered(jaxrod.ring(M, R, 2), L)
    rod = jaxrod.relax(rod0, EX4, tol=1e-13)
    scene = jaxrod.Scene(rod, EX4, fluid("stokes"))
    U, W = rates(scene, rod)
    U0, W0 = rates(scene, rod0)
    scale = max(float(jnp.max(jnp.abs(U0))), float(jnp.max(jnp.abs(W0))))
    assert scale > 1e-4
    assert float(jnp.max(jnp.abs(U))) <= 1e-9 * scale and float(jnp.max(jnp.abs(W))) <= 1e-9 * scale
    ns = jaxrod.Scene(rod, EX4, fluid("ns"))
    state, jstep = State(rod, ns.u), jax.jit(step)
    for _ in range(20):
        state = jstep(ns, state, 0.01)
    assert float(jnp.max(jnp.abs(state.u))) <= 1e-9 * scale
    assert float(jnp.max(jnp.abs(state.rod.X - rod.X))) <= 1e-9 * scale * 0.2


def _mode2(X):
    return jaxrod.topology.mode_amplitudes(X, jnp.array([2]))[0]


# The README's row "Michell in Stokes": mode-2 growth rates with κ₃ set for 0.9 / 1.1 × the threshold, as
# printed, and the run they come from: 8 frames every 500 steps of Δt = 0.004 (t = 2, 4, …, 16), fitted
# by `diagnostics.growth_rate(skip=0.25)`, i.e. over the frames t = 6…16.
MICHELL_DT, MICHELL_EVERY, MICHELL_FRAMES, MICHELL_SKIP = 0.004, 500, 8, 0.25


@pytest.fixture(scope="module")
def michell_run():
    """Michell's instability in a Stokes scene with ex4's moduli (L = 10, μ = 0.01, R = 2.5, n = 16, 48
    nodes, twist 3, mode-2 perturbation 0.01): the excess twist 3 − κ₃R set 10% below and 10% above
    `michell_twist`, both members in one vmapped scan. Returns the frame times, the mode-2 amplitudes
    (2, frames) and what the linearization needs."""
    thr = float(jaxrod.analytic.michell_twist(0.3, 0.2, 2))
    k3 = jnp.array([(3 - 0.9 * thr) / R, (3 - 1.1 * thr) / R])
    rod = centered(jaxrod.ring(M, R, 3, perturbation=(2, 0.01)), L)
    fl = fluid("stokes")
    dt, every = MICHELL_DT, MICHELL_EVERY

    def run(kappa3):
        sc = jaxrod.Scene(rod, michell_moduli(kappa3), fl)

        def frame(s, _):
            s = jax.lax.fori_loop(0, every, lambda i, s: step(sc, s, dt), s)
            return s, _mode2(s.rod.X)

        return jax.lax.scan(frame, State(rod), None, length=MICHELL_FRAMES)[1]

    A = np.asarray(jax.jit(jax.vmap(run))(k3))  # (2, frames)
    t = dt * every * np.arange(1, MICHELL_FRAMES + 1)
    return {"t": t, "A": A, "k3": k3, "rod": rod, "fluid": fl}


def michell_moduli(kappa3):
    return jaxrod.Moduli(EX4.a, EX4.b, jnp.array([0.0, 0.0, 1.0]) * kappa3)


def test_michell_threshold_in_stokes(michell_run):
    """Michell's instability in Stokes flow: 10% below the threshold the mode-2 amplitude decays, 10%
    above it grows (measured −0.06237, +0.03204; the slow test below holds the run to the linearized
    dynamics, an independent account of the rates, so this test does not pin the code's own figures).

    The fitted rates are fits to a signal that is not yet a single exponential (the mode-2 perturbation
    projects on several modes): moving the start or the end of the window by one frame changes the fit
    by up to 0.0016 below and 0.0007 above the threshold. That sensitivity is asserted (≤ 0.002), and
    each rate's sign must hold with a margin 5× that (|rate| > 0.01), so the verdict does not depend on
    the window."""
    t, A = michell_run["t"], michell_run["A"]
    rates = [jaxrod.diagnostics.growth_rate(t, a, skip=MICHELL_SKIP) for a in A]
    print(f"mode-2 growth rates: 0.9 threshold {rates[0]:.5f}, 1.1 threshold {rates[1]:.5f}")
    start = int(MICHELL_SKIP * len(t))
    assert rates[0] < -0.01 and rates[1] > 0.01, rates
    for a, rate in zip(A, rates):
        # The same fit with one end of the window moved by one frame (t = 4…16, 8…16, 6…14; the run
        # ends at t = 16). Measured changes: 0.0016, 0.0013, 0.0010 below; 0.0007, 0.0005, 0.0002 above.
        for lo, hi in ((start - 1, None), (start + 1, None), (start, -1)):
            shifted = np.polyfit(t[lo:hi], np.log(a[lo:hi]), 1)[0]
            assert abs(shifted - rate) <= 2e-3, (lo, hi, shifted, rate)


@pytest.mark.slow  # the linearization: a relax and a 288-column Jacobian per member (~1 min on 2 cores)
def test_michell_growth_follows_the_linearized_stokes_dynamics(michell_run):
    """The mode-2 amplitude of the Stokes run above follows the linearized dynamics about the relaxed
    ring: d(δX, δΩ)/dt = J (δX, δΩ), J = ∂(U, Ω)/∂(δX, δΩ) of `rates` (eqs. 93–98 with the Stokes solve)
    at the discrete equilibrium, by forward-mode differentiation.

    - At an equilibrium J = −𝓜 H, with 𝓜 the symmetric positive definite IB mobility (spreading and
      interpolation are adjoint, eqs. 96–97) and H the energy Hessian: J is similar to the symmetric
      −𝓜^½ H 𝓜^½, so its spectrum is real and, by Sylvester's law of inertia, has as many positive
      eigenvalues as H has negative ones: none at 0.9 × the threshold (above the zero modes' 1e-11
      scale), two at 1.1 × (the mode-2 pair, split by the cubic grid into cos 2θ and sin 2θ: measured
      0.0384, 0.0335; the out-of-plane mode-2 pair at 0.9 × is −0.0661, −0.0607).
    - exp(Jt) applied to the initial deviation from equilibrium predicts the simulated amplitude to
      1% at every frame (measured 0.20–0.36%): the neglected terms are quadratic in a deviation of size
      0.01 (the perturbation; the triads are off the equilibrium ones by ≤ 7e-3 rad).
    - Fitted over the same window, the prediction's rate is the simulation's to within the README's
      rounding, ½e-3 (measured differences 1.1e-4, 2.4e-5): the README's figures are properties of the
      linearized operator and the initial perturbation, not of nonlinear effects."""
    from scipy.linalg import expm
    from scipy.spatial.transform import Rotation

    from jaxrod.rod.tangent import n_dof, perturb

    t, A, rod0, fl = michell_run["t"], michell_run["A"], michell_run["rod"], michell_run["fluid"]
    nd = n_dof(rod0)

    @jax.jit
    def jacobian(eq, moduli):
        scene = jaxrod.Scene(rod0, moduli, fl)

        def velocity(v):
            U, W = rates(scene, perturb(eq, v))
            return jnp.concatenate([U.ravel(), W.ravel()])

        return jax.jacfwd(velocity)(jnp.zeros(nd))

    amplitude = jax.jit(_mode2)
    for k, kappa3 in enumerate(michell_run["k3"]):
        moduli = michell_moduli(kappa3)
        eq = jaxrod.relax(centered(jaxrod.ring(M, R, 3), L), moduli, tol=1e-13)
        J = np.asarray(jacobian(eq, moduli))
        ev = np.linalg.eigvals(J)
        assert np.max(np.abs(ev.imag)) <= 1e-9  # similar to a symmetric matrix: a real spectrum
        unstable = np.sort(ev.real[ev.real > 1e-8])
        print(f"member {k}: positive eigenvalues of J {unstable}")
        assert len(unstable) == (0, 2)[k], unstable
        # The initial state as a tangent vector at eq: δX = X₀ − X_eq, and δΩ_k the rotation vector of
        # exp(δΩ_k×) = D₀ᵀ D_eq (rows are directors: rotate_triads maps D to D exp(δΩ×)ᵀ).
        Q = np.einsum("kji,kjl->kil", np.asarray(rod0.D), np.asarray(eq.D))
        v0 = np.concatenate([np.ravel(rod0.X - eq.X), Rotation.from_matrix(Q).as_rotvec().ravel()])
        back = perturb(eq, jnp.asarray(v0))
        assert float(jnp.max(jnp.abs(back.D - rod0.D))) <= 1e-13  # the logarithm is right
        A_lin = np.array([float(amplitude(perturb(eq, jnp.asarray(expm(J * s) @ v0)).X)) for s in t])
        rel = A_lin / A[k] - 1
        print(f"member {k}: linear / simulated amplitude - 1: {np.round(rel, 5)}")
        assert np.max(np.abs(rel)) <= 1e-2, rel
        fit = lambda a: jaxrod.diagnostics.growth_rate(t, a, skip=MICHELL_SKIP)
        assert abs(fit(A_lin) - fit(A[k])) <= 5e-4, (fit(A_lin), fit(A[k]))


@pytest.mark.slow  # 10⁵ steps: a stress test (issue 6 §3), run with the slow studies
def test_triads_stay_orthonormal_over_1e5_steps():
    """Triads are advanced by exact rotations: after 10⁵ steps (Dry scene) max |DDᵀ − I| stays at
    accumulated round-off. Each Rodrigues product is orthonormal to a few ε = 2.2e-16, and the errors
    can add up linearly: 10⁵ · 4ε ≈ 1e-10 is the bound (measured 6e-12). Along the way the energy of
    this gradient flow never rises (above round-off, 1e-13 E₀) and the linking number of the ribbon,
    a topological invariant, stays 2 to 1e-9 (exact polygon formulas: round-off only)."""
    rod = ring(twist=2, amp=0.2)
    scene = jaxrod.Scene(rod, EX4, fluid("dry"))
    tr = jaxrod.simulate(scene, 100000 * 1e-4, 1e-4, save_every=5000, progress=False)
    D = np.asarray(tr.D[-1])
    err = np.max(np.abs(np.einsum("kij,klj->kil", D, D) - np.eye(3)))
    print(f"max |DD^T - I| after 1e5 steps: {err:.2e}")
    assert err <= 1e-10, err
    assert len(tr) == 21
    E = np.asarray(tr.energy)
    assert np.all(np.diff(E) <= 1e-13 * E[0])
    assert E[-1] < 0.99 * E[0]  # the perturbation's energy relaxed (measured 1.381 -> 1.345; twist remains)
    frame = lambda x, d: jaxrod.Rod(jnp.asarray(x), jnp.asarray(d), rod.ds, closed=True)
    lk = [float(jaxrod.topology.rod_linking_number(frame(x, d))) for x, d in zip(tr.X, tr.D)]
    assert np.max(np.abs(np.array(lk) - 2.0)) < 1e-9, lk


def test_bad_input_names_the_parameter():
    g = jaxrod.Grid(N, L)
    scene = jaxrod.Scene(ring(), EX4, jaxrod.Stokes(g, 0.01))
    for dt in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="dt"):
            jaxrod.simulate(scene, 1.0, dt, progress=False)
    with pytest.raises(ValueError, match="inside the box"):
        jaxrod.Scene(jaxrod.ring(M, R, 3), EX4, jaxrod.Stokes(g, 0.01))  # centred at the origin
    with pytest.raises(ValueError, match="width/h"):
        jaxrod.Stokes(g, 0.01, jaxrod.Delta(1.5 * g.h))
    with pytest.raises(ValueError, match="mu"):
        jaxrod.Stokes(g, -0.01)
    bad = ring()
    with pytest.raises(ValueError, match="X"):
        jaxrod.Scene(jaxrod.Rod(bad.X.at[3, 1].set(jnp.nan), bad.D, bad.ds), EX4, jaxrod.Stokes(g, 0.01))
    with pytest.raises(ValueError, match="u"):
        jaxrod.Scene(bad, EX4, jaxrod.NavierStokes(g, 1.0, 0.01), u=jnp.full((3, N, N, N), jnp.inf))
    with pytest.raises(ValueError, match="save_every"):
        jaxrod.simulate(scene, 1.0, 0.01, save_every=0, progress=False)
    with pytest.raises(ValueError, match="t1/dt"):
        jaxrod.simulate(scene, 1.0, 0.3, progress=False)


def test_nonfinite_run_stops_and_keeps_good_frames(tmp_path, monkeypatch):
    """A Dry run with Δt far beyond its stability limit blows up: the error names the step, the time and
    the first non-finite quantity, and the file holds every frame before it. (The stability checks,
    which stop this run at its first frame, are switched off: this is the path of a frame that turns
    non-finite before they see it; `test_explosions.py` tests them.)"""
    monkeypatch.setattr(simulation, "_CHECKS", False)
    scene = jaxrod.Scene(ring(), EX4, fluid("dry"))
    path = tmp_path / "blowup.h5"
    # the dt check warns first (0.05 is ~50x the Dry estimate), then the run blows up
    with pytest.warns(jaxrod.StabilityWarning, match="dt = 0.05"):
        with pytest.raises(jaxrod.NonFiniteError, match=r"step \d+ \(t = .*rod\.X") as info:
            jaxrod.simulate(scene, 2.0, 0.05, save_every=1, out=path, progress=False)
    tr = jaxrod.load(path)
    bad = int(str(info.value).split("step ")[1].split(" ")[0])
    assert len(tr) == bad and np.all(np.isfinite(tr.X)) and np.all(np.isfinite(tr.energy))
    assert list(tr.step) == list(range(bad))


@pytest.mark.parametrize("save_every, per_chunk", [(7, None), (5, 3)])
def test_nonfinite_step_is_exact_when_checked_per_frame(tmp_path, monkeypatch, save_every, per_chunk):
    """`simulate` checks the state once per saved frame, and re-runs the frame that went non-finite one
    step at a time: the step and quantity it names are those of an independent Python loop over
    `jaxrod.step` that checks every state, and the file holds exactly the frames before that frame
    (frames of 7 steps in one chunk; frames of 5 steps, 3 per chunk). The stability checks, which would
    stop the run earlier, are off (as in the test above)."""
    monkeypatch.setattr(simulation, "_CHECKS", False)
    scene = jaxrod.Scene(ring(), EX4, fluid("dry"))
    dt = 0.05  # ~50x the Dry limit: the run blows up within some tens of steps
    one = jax.jit(lambda s: step(scene, s, dt))
    s, first = State(scene.rod, None), None
    for k in range(1, 41):
        s = one(s)
        bad = [q for q, a in (("rod.X", s.rod.X), ("rod.D", s.rod.D)) if not np.all(np.isfinite(a))]
        if bad:
            first = (k, bad[0])
            break
    assert first is not None and first[0] > save_every  # the failure is not in the first frame
    path = tmp_path / "blowup.h5"
    with pytest.warns(jaxrod.StabilityWarning):
        with pytest.raises(jaxrod.NonFiniteError) as info:
            jaxrod.simulate(
                scene, 2.0, dt, save_every=save_every, out=path, progress=False, frames_per_chunk=per_chunk
            )
    msg = str(info.value)
    assert f"at step {first[0]} (t = {first[0] * dt:.6g}): first non-finite quantity {first[1]}" in msg
    tr = jaxrod.load(path)
    assert list(tr.step) == list(range(0, first[0], save_every))  # every finite frame, none after
    assert np.all(np.isfinite(tr.X)) and np.all(np.isfinite(tr.D))


def test_hdf5_roundtrip_and_xdmf(tmp_path):
    import xml.etree.ElementTree as ET

    scene = jaxrod.Scene(ring(), EX4, fluid("ns"))
    mem = jaxrod.simulate(scene, 0.2, 0.01, save_every=5, progress=False)
    path = tmp_path / "ns.h5"
    disk = jaxrod.simulate(scene, 0.2, 0.01, save_every=5, out=path, save_fluid=True, progress=False)
    for f in ("t", "X", "D", "energy", "kinetic_energy", "step"):
        np.testing.assert_array_equal(getattr(mem, f), getattr(disk, f))
    np.testing.assert_array_equal(mem.u, disk.u)
    attrs = jaxrod.io.attributes(path)
    assert attrs["scene.kind"] == "navier-stokes" and attrs["fluid.n"] == N and attrs["run.dt"] == 0.01
    assert attrs["jax.version"] == jax.__version__ and attrs["dtype"] == "float64"
    np.testing.assert_array_equal(jaxrod.io.velocity(path, -1), mem.u)
    root = ET.parse(path.with_suffix(".xdmf")).getroot()
    grids = root.findall(".//Grid[@GridType='Uniform']")
    assert len(grids) == len(mem) + jaxrod.io.datasets(path)["fluid/u"][0][0]


KILL_SCRIPT = """
import sys, jax
jax.config.update("jax_enable_x64", True)
sys.path[:0] = [{tests!r}, {tests!r} + '/..']
from test_simulate import resume_scene
import jaxrod
jaxrod.simulate(resume_scene(), 4.0, 0.01, save_every=4, frames_per_chunk=1, out={path!r}, progress=False)
"""


def resume_scene():
    return jaxrod.Scene(ring(), EX4, fluid("ns"))


@pytest.mark.slow  # ~45 s on 2 cores (a killed subprocess); resume itself is in tests/output/test_resume.py
def test_sigkill_then_resume_matches_uninterrupted(tmp_path):
    """A run killed with SIGKILL leaves a file that opens with every flushed frame, and resuming it
    reaches the uninterrupted run's final state to 1e-12 (the same deterministic steps)."""
    import subprocess
    import sys
    from pathlib import Path

    from jaxrod._reference.processes import kill_once_frames_are_written

    path = tmp_path / "killed.h5"
    code = KILL_SCRIPT.format(tests=str(Path(__file__).parent), path=str(path))
    kill_once_frames_are_written(subprocess.Popen([sys.executable, "-c", code]), path, 20)
    partial = jaxrod.load(path)
    assert 20 <= len(partial) < 101, len(partial)  # killed mid-run
    assert np.all(np.isfinite(partial.X))
    resumed = jaxrod.simulate(
        resume_scene(), 4.0, 0.01, save_every=4, frames_per_chunk=1, resume=path, progress=False
    )
    full = jaxrod.simulate(resume_scene(), 4.0, 0.01, save_every=4, progress=False)
    assert len(resumed) == len(full) == 101
    np.testing.assert_allclose(resumed.X, full.X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resumed.u, full.u, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(resumed.step, full.step)


@pytest.mark.parametrize("kind", [pytest.param("stokes", marks=pytest.mark.slow), "dry"])  # Stokes ~30 s
def test_adaptive_matches_fixed_step(kind):
    """diffrax with a PID controller (Bosh3) reaches the fixed-step solution: the difference is the
    tolerance-level error of the adaptive solve plus the O(Δt²) error of the fine midpoint run, both
    ≤ 1e-6 here (measured differences are ~1e-8)."""
    T, dt = {"stokes": (0.1, 0.0005), "dry": (0.02, 0.0001)}[kind]
    scene = jaxrod.Scene(ring(), EX4, fluid(kind))
    fixed = jaxrod.simulate(scene, T, dt, save_every=round(T / dt), progress=False)
    adapt = jaxrod.simulate(scene, T, T / 4, save_every=4, method="adaptive", tol=1e-9, progress=False)
    assert np.max(np.abs(adapt.X[-1] - fixed.X[-1])) <= 1e-6
    D = np.asarray(adapt.D[-1])
    assert np.max(np.abs(np.einsum("kij,klj->kil", D, D) - np.eye(3))) <= 1e-13  # exact rotations


def test_linking_number_conserved_while_the_twisted_ring_buckles():
    """The twist-5 ring (above Michell's threshold) buckles out of plane (Dry scene, writhe reaches
    −0.68): the linking number of the centerline with the ribbon X + εD¹ (exact Gauss formula for two
    closed polygons) stays 5 at every saved frame (to 1e-9: an integer computed in float64), and
    Tw + Wr, computed separately (twist against parallel transport, writhe by the pair formula of the
    triad-point polygon), matches it to 1e-9, inside the issue's 1e-2: the discrete Călugăreanu–White
    identity is exact for a polygonal ribbon."""
    rod = jaxrod.ring(32, R, 5, perturbation=(2, 0.2))
    scene = jaxrod.Scene(rod, EX4, jaxrod.Dry(0.1, 0.1))
    tr = jaxrod.simulate(scene, 20.0, 1e-4, save_every=10000, progress=False)
    Lk = jaxrod.diagnostics.linking_series(tr)
    Tw = jaxrod.diagnostics.twist_series(tr)
    Wr = jaxrod.diagnostics.writhe_series(tr)
    assert np.min(Wr) < -0.5  # it did buckle
    np.testing.assert_allclose(Lk, 5.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(Tw + Wr, Lk, rtol=0, atol=1e-9)
