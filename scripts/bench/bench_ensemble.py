"""Throughput of `jaxrod.ensemble` against a loop of single runs, in one run.

The scene is the `michell-stokes` preset (quasi-static Stokes, n = 32, 96-node twisted ring, ex4's moduli,
Δt = 0.002); members differ in excess twist (κ₃). For B = 1, 4, 16 members, `--steps` steps each: one
`jaxrod.ensemble` call against B calls of `jaxrod.solve` (one compiled function, called member by
member), timed after compilation and interleaved over `--repeats` repeats; the ensemble both with its
default `batch_size` (on CPU: members one after the other inside the compiled call) and with all members
in one `vmap` (`batch_size=B`). Reported: member-steps per second of each, and the ratio loop time /
ensemble time (median of the per-repeat ratios; > 1 means the ensemble is faster). Target (issue 5): on
CPU the ensemble is not slower than the loop. With several devices (GPUs, or
`XLA_FLAGS=--xla_force_host_platform_device_count=N` on a CPU) the ensemble is sharded over them.
Writes `scripts/results/bench_ensemble.json` (or `--out`).

Usage: `python scripts/bench/bench_ensemble.py [--members 1 4 16] [--steps 50] [--repeats 5]`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import presets  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DT = 0.002


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--dtype", choices=["float32", "float64"], default="float64")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_ensemble.json")
    args = p.parse_args()
    dtype = getattr(jnp, args.dtype)
    scene = presets.build(presets.config("michell-stokes"), dtype=dtype)
    t1 = args.steps * DT
    rows = []
    for B in args.members:
        k3 = jnp.linspace(-0.3, 0.3, B).astype(dtype)
        members = [jaxrod.set_parameter(scene, "kappa3", k) for k in k3]
        run = lambda bs: (
            jaxrod.ensemble(scene, {"kappa3": k3}, t1, DT, save_every=args.steps, batch_size=bs).X
        )
        fns = {
            "ensemble": lambda: run(None),  # the default: lax.map over members on CPU
            "ensemble_vmap_all": lambda: run(B),  # every member in one vmap
            "loop": lambda: [jaxrod.solve(m, t1, DT, save_every=args.steps).X for m in members],
        }
        for f in fns.values():
            jax.block_until_ready(f())  # compile
        times = {k: [] for k in fns}
        for r in range(args.repeats):
            for k in list(fns) if r % 2 == 0 else reversed(list(fns)):
                t0 = time.perf_counter()
                jax.block_until_ready(fns[k]())
                times[k].append(time.perf_counter() - t0)
        row = {"members": B}
        for k, ts in times.items():
            row[f"{k}_s"] = statistics.median(ts)
            row[f"{k}_member_steps_per_s"] = B * args.steps / statistics.median(ts)
        for k in ("ensemble", "ensemble_vmap_all"):
            row[f"loop_over_{k}"] = statistics.median(b / a for a, b in zip(times[k], times["loop"]))
        rows.append(row)
        e, v, lp = (row[f"{k}_member_steps_per_s"] for k in ("ensemble", "ensemble_vmap_all", "loop"))
        print(
            f"B = {B:>3}: member-steps/s: ensemble {e:7.1f}, one vmap {v:7.1f}, loop {lp:7.1f}; loop/ens. "
            f"{row['loop_over_ensemble']:.2f}, loop/one-vmap {row['loop_over_ensemble_vmap_all']:.2f}",
            flush=True,
        )
    write_json(
        args.out,
        {
            "machine": machine_info(),
            "devices": [str(d) for d in jax.devices()],
            "scene": "michell-stokes preset: Stokes, n = 32, 96 nodes, dt = 0.002; members differ in kappa3",
            "steps": args.steps,
            "dtype": args.dtype,
            "method": f"{args.repeats} interleaved repeats; medians; ratio = median of per-repeat ratios",
            "target": "on CPU the ensemble is not slower than the loop (loop_over_ensemble >= 1)",
            "results": rows,
        },
    )


if __name__ == "__main__":
    main()
