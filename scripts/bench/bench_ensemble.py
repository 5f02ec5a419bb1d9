"""Throughput of `jaxrod.ensemble` against a loop of single runs, in one run.

The scene is the `michell-stokes` preset (quasi-static Stokes, n = 32, 96-node twisted ring, ex4's moduli)
with the explicit midpoint step at Δt = 0.0015 (`--dt`; below `jaxrod.stable_dt`, 0.00185 for the member
κ₃ = −0.3: at 0.002 that member's energy rises and `solve` refuses it); members differ in excess twist
(κ₃ evenly in [−0.3, 0.3]). For B = 1, 4, 16 members, `--steps` steps each, the same runs three ways:

- `loop`: B calls of `jaxrod.solve` (one compiled function, called member by member), the whole call as
  a user makes it (host checks included);
- `ensemble`: one `jaxrod.ensemble` call with its default `batch_size` (on CPU: 1, the members one after
  the other inside the compiled call, a `lax.scan` of the unbatched run);
- `ensemble_vmap_all`: one `jaxrod.ensemble` call with all members in one `vmap` (`batch_size=B`).

Each is compiled (one untimed call) before the timing; then `--repeats` repeats, the three interleaved
within each repeat in an order that alternates (forward, reversed). Reported: median and min–max of
each one's time, member-steps per second of the median, and the paired ratios loop time ÷ ensemble
time within each repeat (median and min–max over the repeats; > 1 means the ensemble is faster).
The 1-minute load average before and after is recorded (the 2-CPU VM is shared: medians of paired
ratios are what to compare).

Target (issue 31): on CPU an ensemble of B = 4 and 16 takes ≤ 1.0× the loop's time
(`loop_over_ensemble` ≥ 1). With several devices (GPUs, or
`XLA_FLAGS=--xla_force_host_platform_device_count=N` on a CPU) the ensemble is sharded over them.
Writes `scripts/results/bench_ensemble.json` (or `--out`).

Usage: `python scripts/bench/bench_ensemble.py [--members 1 4 16] [--steps 50] [--repeats 7]`.
"""

from __future__ import annotations

import argparse
import os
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


def spread(xs) -> dict:
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs)}


def measure(fns: dict, repeats: int) -> dict:
    """Seconds of each competitor per repeat, interleaved (alternating order), after one untimed call."""
    for f in fns.values():
        jax.block_until_ready(f())  # compile
    names = list(fns)
    times = {k: [] for k in names}
    for r in range(repeats):
        for k in names if r % 2 == 0 else reversed(names):
            t0 = time.perf_counter()
            jax.block_until_ready(fns[k]())
            times[k].append(time.perf_counter() - t0)
    return times


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--dt", type=float, default=0.0015)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--dtype", choices=["float32", "float64"], default="float64")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_ensemble.json")
    args = p.parse_args()
    dtype = getattr(jnp, args.dtype)
    load_before = os.getloadavg()[0]
    t_start = time.perf_counter()
    scene = presets.build(presets.config("michell-stokes"), dtype=dtype)
    dt, steps = args.dt, args.steps
    t1 = steps * dt
    rows = []
    for B in args.members:
        k3 = jnp.linspace(-0.3, 0.3, B).astype(dtype)
        members = [jaxrod.set_parameter(scene, "kappa3", k) for k in k3]
        run = lambda bs: jaxrod.ensemble(scene, {"kappa3": k3}, t1, dt, save_every=steps, batch_size=bs).X
        fns = {
            "loop": lambda: [jaxrod.solve(m, t1, dt, save_every=steps).X for m in members],
            "ensemble": lambda: run(None),  # the default: on CPU a scan over the members
            "ensemble_vmap_all": lambda: run(B),  # every member in one vmap
        }
        times = measure(fns, args.repeats)
        row = {"members": B}
        for k, ts in times.items():
            row[f"{k}_s"] = statistics.median(ts)
            row[f"{k}_s_spread"] = spread(ts)
            row[f"{k}_member_steps_per_s"] = B * steps / statistics.median(ts)
        for k in ("ensemble", "ensemble_vmap_all"):
            r = spread([b / a for a, b in zip(times[k], times["loop"])])
            row[f"loop_over_{k}"] = r["median"]
            row[f"loop_over_{k}_spread"] = r
        rows.append(row)
        e, v = row["loop_over_ensemble_spread"], row["loop_over_ensemble_vmap_all_spread"]
        print(
            f"B = {B:>3}: member-steps/s: ensemble {row['ensemble_member_steps_per_s']:7.1f}, one vmap "
            f"{row['ensemble_vmap_all_member_steps_per_s']:7.1f}, "
            f"loop {row['loop_member_steps_per_s']:7.1f}; "
            f"loop/ens. {e['median']:.3f} [{e['min']:.3f}, {e['max']:.3f}], loop/one-vmap "
            f"{v['median']:.3f} [{v['min']:.3f}, {v['max']:.3f}]",
            flush=True,
        )
    write_json(
        args.out,
        {
            "machine": machine_info(),
            "devices": [str(d) for d in jax.devices()],
            "scene": (
                f"michell-stokes preset: Stokes, n = 32, 96 nodes, explicit midpoint, dt = {dt}; members "
                "differ in kappa3 (evenly in [-0.3, 0.3])"
            ),
            "steps": steps,
            "dt": dt,
            "repeats": args.repeats,
            "dtype": args.dtype,
            "method": (
                f"{args.repeats} interleaved repeats (alternating order) after one untimed call each; "
                "medians with min-max; ratio = median of the per-repeat ratios loop / ensemble"
            ),
            "load_1min": {"before": load_before, "after": os.getloadavg()[0]},
            "wall_s": time.perf_counter() - t_start,
            "target": "on CPU an ensemble of B = 4 and 16 takes <= 1.0x the loop (loop_over_ensemble >= 1)",
            "results": rows,
        },
    )


if __name__ == "__main__":
    main()
