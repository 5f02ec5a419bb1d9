"""Memory and time of the gradient through `jaxrod.solve`, against the forward run, in one run.

The scene is the `michell-stokes` preset (quasi-static Stokes, n = 32, 96-node twisted ring, ex4's moduli)
with the explicit step at Δt = 0.0015 = 0.81 `stable_dt` (the preset's own stepper is RKC), integrated
for 400 and 4 000 steps with a frame every 10 steps. The loss is the mean squared
centerline displacement over the saved frames plus the final elastic energy; the gradient is taken with
respect to the whole scene (moduli, μ, the initial rod) by `eqx.filter_grad`.

For each number of steps and for checkpoint segments of each `--checkpoint-every` K (and of all the steps,
no checkpointing, up to `--no-checkpoint-upto` steps), in a fresh process each:

- **peak memory** while running the compiled function: the kernel's high-water mark (VmHWM, reset through
  `/proc/self/clear_refs` after compiling) minus the resident memory at the call; and XLA's own account
  of the compiled function's buffers (`memory_analysis()`: temporaries + outputs + arguments);
- **time**: forward solve and gradient, jitted, timed after compilation, interleaved over `--repeats`
  repeats; the ratio is the median of the per-repeat ratios.

Targets (issue 5): memory at 4 000 steps ≤ 3× that at 400; gradient ≤ 5× the forward run's time.
Writes `scripts/results/bench_grad.json`.

Usage: `python scripts/bench/bench_grad.py [--steps 400 4000] [--repeats 3] [--checkpoint-every 1 4 16]`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import presets  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DT, SAVE_EVERY = 0.0015, 10


def scene():
    return presets.build(presets.config("michell-stokes"))


def make(sc, steps, K):
    """Jitted forward loss and its gradient, as functions of the scene's array leaves."""
    static = eqx.partition(sc, eqx.is_array)[1]

    def loss(params):
        tr = jaxrod.solve(
            eqx.combine(params, static), steps * DT, DT, save_every=SAVE_EVERY, checkpoint_every=K
        )
        return jnp.mean(jnp.sum((tr.X - tr.X[0]) ** 2, -1)) + tr.energy[-1]

    return jax.jit(loss), jax.jit(jax.grad(loss))


def xla_bytes(fn, params):
    """XLA's account of a compiled function's buffers: temporaries + outputs + arguments (bytes)."""
    m = fn.lower(params).compile().memory_analysis()
    if m is None:  # pragma: no cover (backends without the analysis)
        return None
    return int(m.temp_size_in_bytes + m.output_size_in_bytes + m.argument_size_in_bytes)


def _vm(key):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024  # kB
    raise RuntimeError(f"no {key} in /proc/self/status")


def peak_during(fn, *args):
    """Peak resident memory above the resident memory at the call, while running `fn(*args)` (bytes):
    the kernel's high-water mark VmHWM, reset first through /proc/self/clear_refs (Linux)."""
    Path("/proc/self/clear_refs").write_text("5")
    base = _vm("VmRSS")
    jax.block_until_ready(fn(*args))
    return _vm("VmHWM") - base


def measure(steps, K, repeats):
    full = scene()
    sc = eqx.filter(full, eqx.is_array)
    fwd, grad = make(full, steps, K)
    jax.block_until_ready(fwd(sc))  # compile and warm up both
    jax.block_until_ready(grad(sc))
    row = {
        "steps": steps,
        "checkpoint_every": K,
        "peak_forward_bytes": peak_during(fwd, sc),
        "peak_gradient_bytes": peak_during(grad, sc),
        "xla_forward_bytes": xla_bytes(fwd, sc),
        "xla_gradient_bytes": xla_bytes(grad, sc),
    }
    tf, tg = [], []
    for r in range(repeats):
        for which in ("f", "g") if r % 2 == 0 else ("g", "f"):
            t0 = time.perf_counter()
            jax.block_until_ready(fwd(sc) if which == "f" else grad(sc))
            (tf if which == "f" else tg).append(time.perf_counter() - t0)
    return row | {
        "forward_s": statistics.median(tf),
        "gradient_s": statistics.median(tg),
        "gradient_over_forward": statistics.median(g / f for g, f in zip(tg, tf)),
        "forward_samples_s": tf,
        "gradient_samples_s": tg,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, nargs="+", default=[400, 4000])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--checkpoint-every", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument(
        "--no-checkpoint-upto", type=int, default=400, help="also run without checkpoints up to this"
    )
    p.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_grad.json")
    args = p.parse_args()
    if args.worker is not None:
        print(json.dumps(measure(args.worker, args.checkpoint_every[0], args.repeats)))
        return
    rows = []
    mb = lambda b: f"{b / 2**20:7.1f} MiB"
    for steps in args.steps:
        for K in [*args.checkpoint_every, *([steps] if steps <= args.no_checkpoint_upto else [])]:
            cmd = [sys.executable, __file__, "--worker", str(steps), "--repeats", str(args.repeats)]
            res = subprocess.run(
                cmd + ["--checkpoint-every", str(K)], check=True, capture_output=True, text=True
            )
            rows.append(json.loads(res.stdout.strip().splitlines()[-1]))
            r = rows[-1]
            print(
                f"{steps:>5} steps, K = {K:>5}: forward {r['forward_s']:6.2f} s, "
                f"gradient {r['gradient_s']:6.2f} s (ratio {r['gradient_over_forward']:.2f}); peak memory "
                f"forward {mb(r['peak_forward_bytes'])}, gradient {mb(r['peak_gradient_bytes'])}; "
                f"XLA buffers of the gradient {mb(r['xla_gradient_bytes'])}",
                flush=True,
            )
    out = {
        "machine": machine_info(),
        "scene": "michell-stokes preset: Stokes, n = 32, 96 nodes, dt = 0.002, frame every 10 steps",
        "method": f"fresh process per step count; {args.repeats} interleaved repeats; medians",
        "targets": {"memory_ratio_4000_over_400": 3.0, "gradient_over_forward": 5.0},
        "results": rows,
    }
    for K in args.checkpoint_every:
        ck = [r for r in rows if r["checkpoint_every"] == K]
        if len(ck) >= 2:
            a, b = ck[0], ck[-1]
            out[f"memory_ratio_peak_K{K}"] = b["peak_gradient_bytes"] / a["peak_gradient_bytes"]
            out[f"memory_ratio_xla_K{K}"] = b["xla_gradient_bytes"] / a["xla_gradient_bytes"]
            print(
                f"K = {K}: memory ratio {b['steps']}/{a['steps']} steps: peak "
                f"{out[f'memory_ratio_peak_K{K}']:.2f}, XLA buffers {out[f'memory_ratio_xla_K{K}']:.2f}"
            )
    write_json(args.out, out)


if __name__ == "__main__":
    main()
