"""What the stability checks of issue 28 cost, and how close stable runs come to their energy tolerance.

**Cost.** `simulate`'s jitted chunk (`jaxrod.integrate.engine.chunk`) with its per-frame checks (the
total energy of a passive scene against the frame before, and the largest step of a point in the
frame's last step, for which the step loop hands on the centerline before each step) against the same
chunk with `checks=False` (the private switch), on the same state, interleaved repeat by repeat
(alternating order), `--repeats` times. Scenes: the stability-limit ring (radius 2.5, a = 0.3,
a₃ = 0.2, b = 54) as `Dry` (64 nodes), `Stokes` and `NavierStokes` (n = 16, 48 nodes, μ = 0.01, ρ = 1),
at 0.5 of `jaxrod.stable_dt`, one chunk of 4000 (Dry) or 200 steps per timed call, with a frame every
step (`save_every = 1`: the checks once per step, their worst case), every 10 and every 100 steps. The
overhead is the median over repeats of the paired ratio − 1, with the min–max stated, and the ratio of
the fastest calls (less sensitive to a loaded machine); the load average is recorded. Target: ≤ 2% of a
step; every frame rate is reported.

**Tolerance.** For stable runs near the limit (Midpoint at 0.9 of the measured limit, RKC, Adaptive;
float64 and float32) the largest rise of the total energy between frames over its tolerance
(`jaxrod.integrate.engine.energy_tolerance`): below 1 means such a run is not stopped, and the ratio
states the margin.

Writes `scripts/results/bench_stability.json`. Usage: `python scripts/bench/bench_stability.py
[--repeats 15]`.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.integrate import engine  # noqa: E402
from jaxrod.integrate.step import initial_state  # noqa: E402
from jaxrod.scene import centered  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RUN = eqx.filter_jit(engine.run)  # the run of solve, here without its checks (their margin is measured)
CALL_STEPS = {"dry": 4000, "stokes": 200, "navier-stokes": 200}  # steps per timed call: ~0.1 s each
LIMITS = {"dry": 5.5696e-4, "stokes": 7.9919e-3, "navier-stokes": 0.55661}  # stability_limits.json, b = 54


def scene_of(model, dtype=jnp.float64):
    nodes = 64 if model == "dry" else 48
    rod = jaxrod.ring(nodes, 2.5, 0, perturbation=(2, 0.01), dtype=dtype)
    mod = jaxrod.Moduli(jnp.asarray([0.3, 0.3, 0.2], dtype), jnp.asarray(54.0, dtype))
    if model == "dry":
        return jaxrod.Scene(rod, mod, jaxrod.Dry(jnp.asarray(1.0, dtype), jnp.asarray(1.0, dtype)))
    grid = jaxrod.Grid(16, 10.0, dtype=dtype)
    fluid = jaxrod.Stokes(grid, 0.01) if model == "stokes" else jaxrod.NavierStokes(grid, 1.0, 0.01)
    return jaxrod.Scene(centered(rod, 10.0), mod, fluid)


def cost(model, save_every, repeats):
    frames = max(1, CALL_STEPS[model] // save_every)
    scene = scene_of(model)
    stepper = jaxrod.Midpoint()
    dt = jnp.asarray(0.5 * jaxrod.stable_dt(scene))
    state = initial_state(scene)
    k0 = jnp.asarray(0, jnp.int64)
    sc = engine.init(stepper, scene, state, dt)
    k_stop = jnp.asarray(frames * save_every, jnp.int64)
    t0 = jnp.asarray(0.0)

    def call(checks):
        out = engine.chunk(stepper, scene, sc, k0, k_stop, dt, t0, frames, save_every, checks)
        jax.block_until_ready(out)
        return out

    for checks in (True, False):
        call(checks)  # compile
    assert int(call(True)[2]) == 0, "the run near the limit failed a check"
    ratios, times = [], {True: [], False: []}
    for r in range(repeats):
        for checks in (True, False) if r % 2 else (False, True):
            start = time.perf_counter()
            call(checks)
            times[checks].append(time.perf_counter() - start)
        ratios.append(times[True][-1] / times[False][-1])
    steps = frames * save_every
    return {
        "save_every": save_every,
        "steps": steps,
        "step_seconds_unchecked": statistics.median(times[False]) / steps,
        "overhead": statistics.median(ratios) - 1,
        "overhead_min": min(ratios) - 1,
        "overhead_max": max(ratios) - 1,
        "overhead_of_fastest": min(times[True]) / min(times[False]) - 1,
        "load_average": os.getloadavg()[0],
    }


def margin(model, stepper, dt, steps, dtype):
    """The largest energy rise between frames over its tolerance, in a stable run saved every step."""
    scene = scene_of(model, dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = engine.stepper_for("bench", stepper).check(scene, dt, "bench")
        tr, _, _ = RUN(scene, jnp.asarray(dt, dtype), steps, 1, 4, st, False)
    e, k = tr.energy, tr.kinetic_energy
    scale = engine.roundoff_scale(scene, tuple(r.X for r in scene.rods))
    tol = engine.energy_tolerance(scene, scale, e[:-1] + k[:-1], e[1:] + k[1:], k[:-1], k[1:])
    rise = (e[1:] + k[1:]) - (e[:-1] + k[:-1])
    slack = scene.fluid.energy_slack(k[:-1], k[1:])
    return {
        "model": model,
        "method": st.name,
        "stepper": str(st),
        "dtype": jnp.dtype(dtype).name,
        "dt": float(dt),
        "steps": steps,
        "frames_that_rose": int(np.sum(np.asarray(rise) > 0)),
        "max_rise_over_tolerance": float(np.max(np.asarray(rise / tol))),
        "max_rise_over_slack": float(np.max(np.asarray(rise / jnp.where(slack > 0, slack, jnp.inf)))),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=31)
    p.add_argument("--out", default=ROOT / "scripts/results/bench_stability.json")
    args = p.parse_args()
    result = {"machine": machine_info(), "repeats": args.repeats, "target": 0.02, "cost": [], "margin": []}
    for model in ("dry", "stokes", "navier-stokes"):
        for every in (1, 10, 100):
            row = {"model": model, **cost(model, every, args.repeats)}
            result["cost"].append(row)
            print(row, flush=True)
    cases = [
        ("dry", None, 0.9 * LIMITS["dry"], 1000),
        ("stokes", None, 0.9 * LIMITS["stokes"], 300),
        ("navier-stokes", None, 0.9 * LIMITS["navier-stokes"], 300),
        ("stokes", jaxrod.RKC(), 0.4, 100),
        ("dry", jaxrod.RKC(), 0.05, 100),
        ("dry", jaxrod.Adaptive(), 0.05, 100),
    ]
    for dtype in (jnp.float64, jnp.float32):
        for model, stepper, dt, steps in cases:
            row = margin(model, stepper, dt, steps, dtype)
            result["margin"].append(row)
            print(row, flush=True)
    write_json(args.out, result)


if __name__ == "__main__":
    main()
