"""Benchmark: `jaxrod.rod_loads` (automatic differentiation of the energy, eq. 70) against the
hand-written eqs. (84)–(89) of `jaxrod/_reference/hand_loads.py::hand_rod_loads`, both jitted, in float64.

Closed rings (`jaxrod._reference.problems.random_rod`: a ring with random twist, jittered points, randomly
rotated triads) at M = 200, 2 000, 20 000 triads, in one run:

* compile time of each kernel: the first call (trace + compile + one run), to `block_until_ready`;
* run time: the median over R ≥ 7 repeats of N back-to-back calls each (N chosen so that a repeat
  lasts ≥ ~50 ms), blocking once at the end of each repeat; the repeats of the two kernels are
  interleaved (A B, B A, A B, …) so that slow drifts of the machine hit both alike.

Prints a table with the ratio autodiff / hand and writes `scripts/results/bench_rod_loads.json`
(with the machine: processor, number of CPUs, jax version, device). Target: ratio ≤ 1.25 at every M.

Usage: `python scripts/bench/bench_rod_loads.py [--sizes 200 2000 20000] [--repeats 11] [--processes 5]
[--out PATH]`. By default the measurement is repeated in 5 fresh processes and the verdict uses the
median ratio over them: at M = 2000 the ratio varied from 1.06 to 1.41 between processes (thread
scheduling of XLA's CPU runtime on 2 cores) while the repeats within one process agree closely.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

from benchmarking import machine_info, per_call_time, time_repeat, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod._reference.hand_loads import hand_rod_loads  # noqa: E402
from jaxrod._reference.problems import random_moduli, random_rod  # noqa: E402

TARGET = 1.25
MIN_REPEAT_S = 0.05


def make_kernel(loads):
    """A jitted kernel of plain arrays (the same thin wrapper for both implementations, so the
    pytree handling of `Rod`/`Moduli` at dispatch costs them the same)."""

    @jax.jit
    def kernel(X, D, ds, a, b, kappa):
        rod = jaxrod.Rod(X, D, ds, closed=True)
        return loads(rod, jaxrod.Moduli(a, b, kappa))

    return kernel


def bench_size(M, repeats, seed=0):
    key_rod, key_mod = jax.random.split(jax.random.PRNGKey(seed + M))
    rod = random_rod(key_rod, M, closed=True, noise=0.1)
    mod = random_moduli(key_mod, kappa=True)
    args = (rod.X, rod.D, rod.ds, mod.a, mod.b, mod.kappa)
    kernels = {"autodiff": make_kernel(jaxrod.rod_loads), "hand": make_kernel(hand_rod_loads)}

    compile_s, outs = {}, {}
    for name, k in kernels.items():
        t0 = time.perf_counter()
        outs[name] = jax.block_until_ready(k(*args))
        compile_s[name] = time.perf_counter() - t0
    # The two kernels must compute the same thing (else the timing comparison is meaningless).
    agree = max(
        float(jnp.abs(x - y).max() / jnp.abs(y).max()) for x, y in zip(outs["autodiff"], outs["hand"])
    )

    # Calibrate N on the faster kernel, after a warm-up: double n until one repeat itself lasts
    # ≥ MIN_REPEAT_S, then take 50% more (the machine may be noisy), so that every repeat of either
    # kernel lasts ≥ ~50 ms.
    per_call = {name: per_call_time(k, args, MIN_REPEAT_S, 3) for name, k in kernels.items()}
    n_inner = max(1, math.ceil(1.5 * MIN_REPEAT_S / min(per_call.values())))

    samples = {name: [] for name in kernels}
    order = list(kernels)
    for r in range(repeats):
        for name in order if r % 2 == 0 else order[::-1]:
            samples[name].append(time_repeat(kernels[name], args, n_inner) / n_inner)
    med = {name: statistics.median(v) for name, v in samples.items()}
    shortest = min(min(v) for v in samples.values()) * n_inner
    if shortest < MIN_REPEAT_S:
        print(f"warning: M = {M}: a repeat lasted only {shortest * 1e3:.1f} ms", file=sys.stderr)
    return {
        "M": M,
        "inner_calls": n_inner,
        "repeats": repeats,
        "shortest_repeat_s": shortest,
        "compile_s": compile_s,
        "median_s": med,
        "min_s": {name: min(v) for name, v in samples.items()},
        "samples_s": samples,
        "ratio_autodiff_over_hand": med["autodiff"] / med["hand"],
        "max_rel_diff": agree,
    }


def fmt_t(s):
    return f"{s * 1e6:9.1f} µs" if s < 1e-3 else f"{s * 1e3:9.3f} ms"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2000, 20000])
    p.add_argument("--repeats", type=int, default=11)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_rod_loads.json")
    p.add_argument(
        "--processes",
        type=int,
        default=5,
        help="independent runs in fresh processes (default 5); the verdict uses the median ratio "
        "over them, since the ratio at M = 2000 varies more between processes than within one",
    )
    args = p.parse_args(argv)
    if args.repeats < 7:
        p.error("--repeats must be ≥ 7")
    if args.processes > 1:
        return _many_processes(args)

    info = machine_info()
    print(
        f"# {info['cpu_model'] or info['machine']}, {info['nproc']} CPUs, jax {info['jax']}, "
        f"device {info['device']} ({info['device_kind']}), float64"
    )
    rows = [bench_size(M, args.repeats) for M in args.sizes]

    head = (
        f"{'M':>6} | {'compile AD':>10} | {'compile hand':>12} | {'autodiff':>12} | "
        f"{'hand':>12} | {'AD/hand':>7} | {'N x R':>10} | {'max rel diff':>12}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        c, m = r["compile_s"], r["median_s"]
        print(
            f"{r['M']:>6} | {c['autodiff']:>9.3f}s | {c['hand']:>11.3f}s | "
            f"{fmt_t(m['autodiff']):>12} | {fmt_t(m['hand']):>12} | "
            f"{r['ratio_autodiff_over_hand']:>7.3f} | {r['inner_calls']:>5} x {r['repeats']:<3}| "
            f"{r['max_rel_diff']:>12.1e}"
        )
    ok = all(r["ratio_autodiff_over_hand"] <= TARGET for r in rows)
    missed = [r["M"] for r in rows if r["ratio_autodiff_over_hand"] > TARGET]
    verdict = "met at every M" if ok else f"NOT met at M = {', '.join(map(str, missed))}"
    print(f"target autodiff/hand ≤ {TARGET}: {verdict}")

    result = {
        "benchmark": "jaxrod.rod_loads (autodiff) vs jaxrod/_reference/hand_loads.py::hand_rod_loads",
        "dtype": "float64",
        "rod": "closed ring, random twist, jittered points (0.1 ds), rotated triads (0.1 rad)",
        "timing": (
            "median over repeats of (wall time of inner_calls back-to-back jitted calls, blocked "
            "at the end) / inner_calls; kernels interleaved; compile = first call incl. run"
        ),
        "target_ratio": TARGET,
        "target_met": ok,
        "target_missed_at_M": missed,
        "machine": info,
        "results": rows,
    }
    write_json(args.out, result)
    return 0


def _many_processes(args):
    """Run this script `args.processes` times in fresh processes and aggregate their JSON."""
    import subprocess
    import tempfile

    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.processes):
            out = Path(tmp) / f"run{i}.json"
            cmd = [sys.executable, __file__, "--processes", "1", "--repeats", str(args.repeats)]
            cmd += ["--out", str(out), "--sizes", *map(str, args.sizes)]
            print(f"--- process {i + 1}/{args.processes}", flush=True)
            subprocess.run(cmd, check=True)
            runs.append(json.loads(out.read_text()))
    print(f"\n# AD/hand over {args.processes} processes (median [min, max]):")
    summary = []
    for j, M in enumerate(args.sizes):
        ratios = [r["results"][j]["ratio_autodiff_over_hand"] for r in runs]
        med = statistics.median(ratios)
        summary.append({"M": M, "ratios": ratios, "median_ratio": med})
        print(f"{M:>6}: {med:.3f} [{min(ratios):.3f}, {max(ratios):.3f}]")
    missed = [row["M"] for row in summary if row["median_ratio"] > TARGET]
    verdict = "met at every M" if not missed else f"NOT met at M = {', '.join(map(str, missed))}"
    print(f"target median autodiff/hand ≤ {TARGET}: {verdict}")
    result = {
        "benchmark": runs[0]["benchmark"],
        "processes": args.processes,
        "target_ratio": TARGET,
        "target_met": not missed,
        "target_missed_at_M": missed,
        "summary": summary,
        "machine": runs[0]["machine"],
        "runs": runs,
    }
    write_json(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
