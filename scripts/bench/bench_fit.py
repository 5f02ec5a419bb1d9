"""Fitting in fluid (issue 18): the Stokes ring fit with RKC against the explicit step.

**The case.** IBAMR ex4's ring (twist 5, a = 0.3, a₃ = 0.2, b = 54, μ = 0.01, L = 10, R = 2.5) at n = 16
with 48 nodes, perturbed out of plane in modes 2 and 3 (amplitude 0.1 each), in Stokes flow. Observed:
13 frames, every 0.5 up to t = 6 (it begins to buckle), from the explicit midpoint step at Δt = 0.002
(3.7x below its stability limit; the observations come from a different stepper and step than either
fit). Fitted: a (= a₁ = a₂, `"a12"`) and a₃ from 50% off (a × 1.5, a₃ × 0.5), μ and b known.

**Measured**, in one process, float64:

- **one gradient against one forward solve** for each stepper: the jitted loss and its jitted
  `value_and_grad`, medians of `--repeats` interleaved calls after compiling;
- **memory**: XLA's account of the compiled gradient's buffers (`memory_analysis()`: temporaries +
  outputs + arguments) for the case to t = 6 and, for its growth, to t = 12;
- **the fit**: `jaxrod.fit` with `--iterations` L-BFGS iterations (`optax.lbfgs()`, the optimizer of
  the issue's 1 227 s explicit fit) from the same start, wall time including its compilation, and the
  final relative errors of a and a₃: `stepper=jaxrod.RKC()` with Δt = 0.5 (the observation spacing;
  `fit` fixes the stages from the initial stiffness, with start-up substeps) against the explicit
  midpoint step at Δt = 0.5/67 = 0.00746 (0.94x its limit 2/ρ₀ = 0.0079, 67 steps per frame); and the
  RKC fit with Levenberg–Marquardt
  (`optimistix.LevenbergMarquardt(rtol=1e-8, atol=1e-8)`, at most `--iterations` steps).

Targets: the RKC fit ≥ 5x less wall time than the explicit one (≤ 300 s) at equal final accuracy (both
within 1%); one gradient ≤ 5x one forward solve. Writes `scripts/results/bench_fit.json`.
Usage: `python scripts/bench/bench_fit.py [--iterations 30] [--repeats 5] [--skip-explicit-fit]` (~15 min).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402
import optimistix as optx  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod._reference.fit_ring import EVERY_T, T_OBS, case, observed  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TRUE = {"a12": 0.3, "a3": 0.2}
START = {"a12": 0.45, "a3": 0.1}
DT_RKC, DT_EXPLICIT = 0.5, 0.5 / 67


def timed(fn, *args):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0


def gradient_cost(obs, stepper, dt, repeats):
    """(forward s, gradient s, ratio, spread of the ratio) for the fit's loss in (log a, log a₃)."""
    Xo = obs.X

    def loss(th):
        sc = case(jnp.exp(th[0]), jnp.exp(th[1]))
        tr = jaxrod.solve(sc, T_OBS, dt, save_every=round(EVERY_T / dt), stepper=stepper, throw=False)
        return jnp.mean(jnp.sum((tr.X - Xo) ** 2, -1))

    fwd, grad = jax.jit(loss), jax.jit(jax.value_and_grad(loss))
    th = jnp.log(jnp.asarray([START["a12"], START["a3"]]))
    timed(fwd, th), timed(grad, th)
    f, g = [], []
    for _ in range(repeats):
        f.append(timed(fwd, th))
        g.append(timed(grad, th))
    r = np.asarray(g) / np.asarray(f)
    return float(np.median(f)), float(np.median(g)), float(np.median(r)), [float(r.min()), float(r.max())]


def gradient_bytes(obs_t1, stepper, dt):
    """XLA's buffers of the compiled gradient for a run to `obs_t1` (frames every 0.5)."""

    def loss(th):
        sc = case(jnp.exp(th[0]), jnp.exp(th[1]))
        tr = jaxrod.solve(sc, obs_t1, dt, save_every=round(EVERY_T / dt), stepper=stepper, throw=False)
        return jnp.mean(jnp.sum(tr.X**2, -1))

    th = jnp.log(jnp.asarray([START["a12"], START["a3"]]))
    m = jax.jit(jax.grad(loss)).lower(th).compile().memory_analysis()
    return int(m.temp_size_in_bytes + m.output_size_in_bytes + m.argument_size_in_bytes)


def run_fit(obs, stepper, dt, iterations, optimizer=None):
    start = case(START["a12"], START["a3"])
    t0 = time.perf_counter()
    res = jaxrod.fit(
        start,
        obs,
        ("a12", "a3"),
        optimizer=optax.lbfgs() if optimizer is None else optimizer,
        steps=iterations,
        dt=dt,
        stepper=stepper,
        uncertainty=False,
    )
    wall = time.perf_counter() - t0
    err = {k: float(np.asarray(res.params[k]) / TRUE[k] - 1) for k in TRUE}
    return {
        "wall_s": wall,
        "iterations": int(len(res.loss) - 1),
        "relative_error": err,
        "loss_first_last": [float(res.loss[0]), float(res.loss[-1])],
        "params": {k: float(np.asarray(v)) for k, v in res.params.items()},
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--skip-explicit-fit", action="store_true")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_fit.json")
    args = p.parse_args()
    t_all = time.perf_counter()
    obs = observed()
    truth = case()
    rkc = jaxrod.RKC().prepare(case(START["a12"], START["a3"]), DT_RKC)
    rho0 = float(jaxrod.chebyshev._rho0(truth, jaxrod.integrate.step.initial_state(truth)))
    print(f"RKC at dt = {DT_RKC}: {rkc.stages} stages, start-up {rkc.startup} halvings; rho0 = {rho0:.1f}")
    out = {
        "machine": machine_info(),
        "case": "ex4 ring, n = 16, 48 nodes, Stokes, modes 2+3 (0.1), observed every 0.5 to t = 6",
        "rkc": {"dt": DT_RKC, "stages": rkc.stages, "startup": rkc.startup},
        "explicit": {"dt": DT_EXPLICIT, "limit_2_over_rho0": 2 / rho0},
        "targets": {"fit_speedup": 5.0, "rkc_fit_wall_s": 300.0, "gradient_over_forward": 5.0},
    }
    for name, stepper, dt in (("rkc", rkc, DT_RKC), ("explicit", jaxrod.Midpoint(), DT_EXPLICIT)):
        f, g, r, spread = gradient_cost(obs, stepper, dt, args.repeats)
        out[name].update(forward_s=f, gradient_s=g, gradient_over_forward=r, ratio_range=spread)
        print(
            f"{name:8}: forward {f:.3f} s, value_and_grad {g:.3f} s, ratio {r:.2f} "
            f"(range {spread[0]:.2f}-{spread[1]:.2f})"
        )
    b6, b12 = gradient_bytes(6.0, rkc, DT_RKC), gradient_bytes(12.0, rkc.prepare(truth, DT_RKC), DT_RKC)
    out["rkc"].update(gradient_bytes_t6=b6, gradient_bytes_t12=b12, memory_ratio_t12_over_t6=b12 / b6)
    print(
        f"RKC gradient buffers: {b6 / 2**20:.1f} MiB to t = 6, {b12 / 2**20:.1f} MiB to t = 12 "
        f"({b12 / b6:.2f}x)"
    )
    out["rkc"]["fit"] = run_fit(obs, jaxrod.RKC(), DT_RKC, args.iterations)
    print("RKC fit:", out["rkc"]["fit"])
    lm = optx.LevenbergMarquardt(rtol=1e-8, atol=1e-8)
    out["rkc"]["fit_levenberg_marquardt"] = run_fit(obs, jaxrod.RKC(), DT_RKC, args.iterations, lm)
    print("RKC fit, Levenberg-Marquardt:", out["rkc"]["fit_levenberg_marquardt"])
    if not args.skip_explicit_fit:
        out["explicit"]["fit"] = run_fit(obs, jaxrod.Midpoint(), DT_EXPLICIT, args.iterations)
        print("explicit fit:", out["explicit"]["fit"])
        out["fit_speedup"] = out["explicit"]["fit"]["wall_s"] / out["rkc"]["fit"]["wall_s"]
        print(f"fit wall time: explicit / RKC = {out['fit_speedup']:.2f}")
    out["wall_s"] = time.perf_counter() - t_all
    write_json(args.out, out)


if __name__ == "__main__":
    main()
