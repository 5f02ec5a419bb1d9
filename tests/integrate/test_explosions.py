"""Explosions are caught (issue 28): a run stops with `jaxrod.StabilityError` at the first saved frame
whose total energy rose (a passive scene) or whose last step moved a point farther than its Δs (or the
grid spacing h), even while the state stays finite; and a stable run near the limit is not stopped.

The first bad frame is found independently on the host: from the frames of an unchecked run
(`jaxrod.solve(..., throw=False)`, whose frames do not depend on the checks) or of a Python loop over
`jaxrod.step`. The unstable runs save a frame every few steps, so that an unstable mode grows by many
orders of magnitude per frame: the frame at which its energy crosses any threshold between round-off
(~1e-13 of E) and 1e-3 of E is then the same, and the host's threshold (1e-8 of E₀) needs no tuning
to the library's tolerance.
"""

import io
import json
import re
import time
import warnings
from pathlib import Path

import jax
import numpy as np
import pytest

import jaxrod
from jaxrod import presets
from jaxrod.integrate import drivers, engine, simulation
from jaxrod.scene import centered

LIMITS = json.loads((Path(__file__).parents[2] / "scripts/results/stability_limits.json").read_text())[
    "results"
]


def measured(model, n, nodes):
    """The bisected limit of `scripts/validation/stability_limits.py` (ex4 moduli, b = 54, μ = 0.01)."""
    row = next(
        r for r in LIMITS
        if r["model"] == model and r["n"] == n and r["nodes"] == nodes and r["b"] == 54.0 and r["a"] == 0.3
        and r["mu"] == 0.01 and r["cells"] == 1
    )  # fmt: skip
    return row["measured"]


def scene_of(model, n=16, nodes=48):
    """The scenes of `scripts/validation/stability_limits.py`: a ring of radius 2.5 (mode-2 perturbation
    0.01) with a = 0.3, a₃ = 0.2, b = 54, in a box L = 10 with μ = 0.01 (ρ = 1), or Dry with ζ = ζ_r = 1."""
    rod = jaxrod.ring(nodes, 2.5, 0, perturbation=(2, 0.01))
    mod = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)
    if model == "dry":
        return jaxrod.Scene(rod, mod, jaxrod.Dry(1.0, 1.0))
    grid = jaxrod.Grid(n, 10.0)
    fluid = jaxrod.Stokes(grid, 0.01) if model == "stokes" else jaxrod.NavierStokes(grid, 1.0, 0.01)
    return jaxrod.Scene(centered(rod, 10.0), mod, fluid)


def total(tr):
    return np.asarray(tr.energy, np.float64) + np.asarray(tr.kinetic_energy, np.float64)


def first_rise(tr, rel=1e-8):
    """The index of the first frame whose total energy rose by more than `rel`·|E₀| (host side)."""
    E = total(tr)
    rise = np.diff(E) > rel * abs(E[0])
    assert rise.any(), "the unchecked run's energy never rose"
    return int(np.argmax(rise)) + 1


def stopped_at(run):
    """Run `run()`, which must raise `StabilityError`; returns (step named, the error)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", jaxrod.StabilityWarning)  # the dt check's warning
        with pytest.raises(jaxrod.StabilityError) as info:
            run()
    m = re.search(r"at the frame ending at step (\d+) \(t = ", str(info.value))
    assert m, str(info.value)
    return int(m.group(1)), info.value


def unchecked(scene, t1, dt, every, stepper=None):
    """The frames of the run without the checks (`engine.run(..., checks=False)`, as `solve` runs it)."""
    stepper = engine.stepper_for("solve", stepper).check(scene, dt, "solve")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", jaxrod.StabilityWarning)
        tr, _, _ = drivers._solve_jit(scene, jax.numpy.asarray(dt), round(t1 / dt), every, 4, stepper, False)
    return tr


# (a) `jaxrod run relax --set nodes=12 --set dt=1 --set t1=20`, from Python.
def test_relax_preset_far_above_its_limit_is_stopped():
    """The relax preset at nodes = 12 and dt = 1 (90× its stable_dt): its energy rises from the first
    step (a Python loop of `jaxrod.step` shows E₁ > E₀ while |X| is still finite), so simulate stops at
    the first frame: with the preset's save_every (1000, beyond the 20 steps: frames 0 and 20 only) at
    step 20, and with save_every = 1 at step 1, keeping frame 0 only, finite."""
    cfg = presets.config("relax", nodes=12, dt=1.0, t1=20.0)
    scene = presets.build(cfg)
    s0 = jaxrod.State(scene.rod)
    s1 = jaxrod.step(scene, s0, 1.0)
    e0, e1 = (float(scene.potential(s.rod)) for s in (s0, s1))
    assert e1 > e0 and np.all(np.isfinite(np.asarray(s1.rod.X)))
    step, err = stopped_at(
        lambda: jaxrod.simulate(scene, 20.0, 1.0, save_every=cfg["save_every"], progress=False)
    )
    assert step == 20 and len(err.trajectory) == 1
    step, err = stopped_at(lambda: jaxrod.simulate(scene, 20.0, 1.0, progress=False))
    assert step == 1 and len(err.trajectory) == 1
    msg = str(err)
    assert "the total energy" in msg and "dt = 1 against jaxrod.stable_dt = 0.0111" in msg, msg
    assert np.all(np.isfinite(np.asarray(err.trajectory.X)))


# (b) a run 13× above the explicit limit.
def test_dry_ring_thirteen_times_above_the_limit_raises():
    """A Dry ring at dt = 13 stable_dt: the alternating mode grows by |1 − z + z²/2| ≈ 300 per step
    (z = 26), so its energy rises within the first steps while |X| stays finite; simulate and solve
    (10 steps, all finite) raise `StabilityError` naming the step and dt against stable_dt."""
    scene = scene_of("dry", nodes=64)
    dt = 13 * jaxrod.stable_dt(scene)
    for run in (
        lambda: jaxrod.simulate(scene, 10 * dt, dt, save_every=5, progress=False),
        lambda: jaxrod.solve(scene, 10 * dt, dt, save_every=5),
    ):
        step, err = stopped_at(run)
        assert step == 5 and f"dt = {dt:g} against jaxrod.stable_dt" in str(err)
        assert np.all(np.isfinite(np.asarray(err.trajectory.X)))


# (c) an unstable run of each fluid model and stepper is stopped at the first bad frame.
@pytest.mark.parametrize(
    "model, n, nodes, factor, every, t_frames",
    [("dry", 16, 64, 2.0, 10, 12), ("stokes", 16, 24, 2.0, 10, 12), ("navier-stokes", 16, 48, 2.0, 2, 12)],
)
def test_unstable_midpoint_is_stopped_at_the_first_bad_frame(
    tmp_path, model, n, nodes, factor, every, t_frames
):
    """Midpoint at twice the measured limit: the first frame whose energy rose (host side, from the
    unchecked run's frames) is the frame simulate names; the file and the error's trajectory hold
    exactly the frames before it, and they are finite."""
    scene = scene_of(model, n, nodes)
    dt = factor * measured(model, n, nodes)
    t1 = t_frames * every * dt
    tr = unchecked(scene, t1, dt, every)
    f = first_rise(tr)
    path = tmp_path / "run.h5"
    step, err = stopped_at(lambda: jaxrod.simulate(scene, t1, dt, save_every=every, out=path, progress=False))
    assert step == f * every, (step, f, total(tr)[: f + 2])
    kept = jaxrod.load(path)
    assert list(kept.step) == [every * i for i in range(f)] == list(np.asarray(err.trajectory.step))
    assert np.all(np.isfinite(kept.X))


def test_rkc_with_too_few_fixed_stages_is_stopped_at_its_first_frame():
    """RKC(stages=4) on the Dry ring at dt = 0.005 (ρΔt ≈ 18 from the host's power iteration, above
    β(4) = 9.7): the stepper's guard says UNSTABLE from the first step, and simulate stops at the
    first frame with the guard's message."""
    scene = scene_of("dry", nodes=64)
    dt, stepper = 0.005, jaxrod.RKC(stages=4, startup=0)
    rho = float(jaxrod.spectral_radius(scene, jaxrod.State(scene.rod), iters=30)[0])
    assert rho * dt > jaxrod.integrate.chebyshev.beta(4)
    step, err = stopped_at(
        lambda: jaxrod.simulate(scene, 20 * dt, dt, save_every=5, stepper=stepper, progress=False)
    )
    assert step == 5 and len(err.trajectory) == 1 and "β(4)" in str(err)


def test_inaccurate_adaptive_run_is_stopped_at_the_first_bad_frame():
    """Adaptive with rtol = atol = 0.1 on the stiff Dry ring: the controller accepts steps at the edge of
    Bosh3's stability region with an error of 0.1, and the energy rises (to ~2000 E₀ by t = 5); simulate
    stops at the first frame whose energy rose, found on the host from the unchecked run. (At the
    default tolerances Adaptive cannot be made unstable: its error control rejects a growing step.)"""
    scene = scene_of("dry", nodes=64)
    stepper, dt, every = jaxrod.Adaptive(0.1, 0.1), 0.05, 1
    tr = unchecked(scene, 2.0, dt, every, stepper)
    f = first_rise(tr)
    step, err = stopped_at(lambda: jaxrod.simulate(scene, 2.0, dt, stepper=stepper, progress=False))
    assert step == f * every and len(err.trajectory) == f


def test_a_motor_scene_is_stopped_by_the_step_of_its_points():
    """A scene that is not passive (a Motor feeds energy in: no energy check) is stopped by the points'
    steps: at dt = 3 stable_dt the largest step of a point in the frame's last step exceeds Δs at the
    first frame whose largest displacement between saved frames does (host side)."""
    rod = jaxrod.ring(32, 1.0, 0, perturbation=(2, 0.01))
    scene = jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Dry(),
                         terms=(jaxrod.Motor(0, 1.0, 1.0, rod_at=rod),))  # fmt: skip
    assert not scene.passive
    dt = 3 * jaxrod.stable_dt(scene)
    tr = unchecked(scene, 40 * dt, dt, 1)
    d = np.max(np.linalg.norm(np.diff(np.asarray(tr.X), axis=0), axis=-1), axis=-1) / float(rod.ds)
    f = int(np.argmax(d > 1)) + 1
    assert d[f - 1] > 1 and np.all(np.isfinite(np.asarray(tr.X[: f + 1])))
    step, err = stopped_at(lambda: jaxrod.simulate(scene, 40 * dt, dt, progress=False))
    assert step == f and "the step of a point" in str(err)


# (d) a stable run near the limit is not stopped.
@pytest.mark.parametrize(
    "model, n, nodes, steps, stepper",
    [
        ("dry", 16, 32, 400, None),
        ("stokes", 16, 24, 200, None),
        ("navier-stokes", 16, 48, 200, None),
    ],
)
def test_stable_run_near_the_limit_is_not_stopped(model, n, nodes, steps, stepper):
    """Midpoint at 0.9 of the measured limit, every step a frame (the strictest check): simulate and
    solve run to the end without a word (the dt check is off: 0.9 of the measured limit is above the
    estimate for Stokes, whose estimate is 8% low)."""
    scene = scene_of(model, n, nodes)
    dt = 0.9 * measured(model, n, nodes)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any StabilityWarning fails the test
        assert len(jaxrod.simulate(scene, steps * dt, dt, progress=False, check_dt="off")) == steps + 1
        assert len(jaxrod.solve(scene, steps * dt, dt).t) == steps + 1


@pytest.mark.parametrize(
    "model, stepper, dt",
    [
        pytest.param("stokes", "rkc", 0.4, marks=pytest.mark.slow),  # ~15 s on 2 cores
        pytest.param("dry", "rkc", 0.05, marks=pytest.mark.slow),  # ~10 s
        ("dry", "adaptive", 0.05),
    ],
)
def test_stable_rkc_and_adaptive_runs_are_not_stopped(model, stepper, dt):
    """RKC at 50× (Stokes) and 90× (Dry) the explicit limit, and Adaptive at its default tolerances:
    stable, every frame checked, not stopped, and the energy fell."""
    scene = scene_of(model, 16, 48)
    tr = jaxrod.simulate(scene, 40 * dt, dt, method=stepper, progress=False)
    assert total(tr)[-1] < total(tr)[0]
    jaxrod.solve(scene, 40 * dt, dt, stepper=stepper)


def test_ensemble_names_the_unstable_member():
    """An ensemble over b whose second member is 13× beyond its limit (finite over 10 steps): the
    StabilityError names member 1."""
    scene = scene_of("dry", nodes=64)
    dt = 1.3 * jaxrod.stable_dt(scene)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", jaxrod.StabilityWarning)
        with pytest.raises(
            jaxrod.StabilityError, match=r"ensemble: the run turned unstable in member 1 of 2 at"
        ):
            jaxrod.ensemble(scene, {"b": np.asarray([5.4, 540.0])}, 10 * dt, dt, save_every=5)


def test_the_progress_bar_says_compiling_until_the_first_chunk(monkeypatch):
    """The bar reads "(compiling)" until the first chunk has returned, and its rate counts from then: a
    first chunk that takes 2 s more (a stand-in for compiling) does not enter the rate shown at the end
    (200 steps of a 16-node Dry ring take well under a second after it)."""
    calls = []
    real = simulation._chunk

    def slow_first(*a, **k):
        out = real(*a, **k)
        if not calls:
            time.sleep(2.0)
        calls.append(1)
        return out

    monkeypatch.setattr(simulation, "_chunk", slow_first)
    stream = io.StringIO()
    from tqdm import auto

    monkeypatch.setattr(
        auto, "tqdm", lambda *a, **k: __import__("tqdm").tqdm(*a, file=stream, mininterval=0, **k)
    )
    scene = jaxrod.Scene(
        jaxrod.ring(16, 1.0, 1, perturbation=(2, 0.1)), jaxrod.Moduli([1.0, 1.0, 0.8], 10.0), jaxrod.Dry()
    )
    dt = 0.5 * jaxrod.stable_dt(scene)
    jaxrod.simulate(scene, 200 * dt, dt, frames_per_chunk=10, save_every=10)
    shown = [s for s in re.split(r"[\r\n]", stream.getvalue()) if s.strip()]
    assert "(compiling)" in shown[0] and "(compiling)" not in shown[-1], shown
    rate = float(re.search(r"([0-9.]+)step/s", shown[-1]).group(1))
    assert len(calls) == 2 and rate > 200 / 2.0, shown[-1]
