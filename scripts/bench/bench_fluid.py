"""Benchmark of the fluid kernels against the FFTs they need, in one run.

For n = 32, 64, 128 and float32/float64: a Stokes solve (`jaxrod.stokes_solve`), a Navier–Stokes step
(`jaxrod.navier_stokes_step`), and spread + interpolate of 200 and 2 000 points (Peskin 4-point, c = h),
each next to the bare cost of 3 forward + 3 inverse `rfftn` on the same arrays. Jitted calls are timed
after compilation, the FFT, Stokes, NS and spread + interpolate timings interleaved repeat by repeat;
each ratio is the median over repeats of the ratio *within* a repeat (paired, so that the machine's
drifts cancel), and the whole measurement runs in several fresh processes (`--processes`, default 3):
the verdict uses the median over processes. Writes `scripts/results/bench_fluid.json`.
(The NS step is timed on a random, not divergence-free, field: the cost does not depend on it.) The
viscosity is a traced argument, as in a `Scene` (before 2026-12-15 it was the Python constant 0.01, so
NumPy computed the Stokes solve's 1/(μλ) table while tracing and the program read a constant table).
Each row also records the minor page faults per call. XLA allocates every call's output and temporary
buffers anew, and whether glibc returns pages already mapped or fresh ones (faulted in on first
write) depends on its malloc settings: the worker processes inherit the environment, so
`GLIBC_TUNABLES=... python scripts/bench/bench_fluid.py --out ...` measures another setting (the result
records it under `machine.environment`).

Targets (issue 3): Stokes solve ≤ 1.2× its FFTs; spread + interpolate of 200 points ≤ 10% of a Stokes
solve at n = 64.  Usage: `python scripts/bench/bench_fluid.py [--sizes 32 64 128] [--repeats 15]
[--processes 3]`.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _calibrate(fn, args, min_s):
    jax.block_until_ready(fn(*args))
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            out = fn(*args)
        jax.block_until_ready(out)
        if time.perf_counter() - t0 >= min_s:
            return n
        n *= 2


def _minor_faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def timeit_many(fns, args, repeats, min_s=0.02):
    """Timings of each function, interleaved repeat by repeat (alternating order) so that drifts of a
    noisy machine hit them alike. Returns `(medians, samples, faults)`: the median seconds per call of
    each function, the per-repeat samples (for paired ratios), and the minor page faults per call of
    the process while that function ran (first touches of freshly mapped memory: XLA allocates each
    call's buffers anew, and how often glibc hands back fresh pages depends on its malloc settings)."""
    inner = [_calibrate(fn, a, min_s) for fn, a in zip(fns, args)]
    samples = [[] for _ in fns]
    faults = [0] * len(fns)
    for r in range(repeats):
        order = range(len(fns)) if r % 2 == 0 else reversed(range(len(fns)))
        for i in order:
            f0 = _minor_faults()
            t0 = time.perf_counter()
            for _ in range(inner[i]):
                out = fns[i](*args[i])
            jax.block_until_ready(out)
            samples[i].append((time.perf_counter() - t0) / inner[i])
            faults[i] += _minor_faults() - f0
    per_call = [f / (repeats * k) for f, k in zip(faults, inner)]
    return [statistics.median(s) for s in samples], samples, per_call


def paired(num, den):
    """Median over repeats of the ratio of two interleaved sample lists."""
    return statistics.median(a / b for a, b in zip(num, den))


def bench(n, dtype, repeats):
    grid = jaxrod.Grid(n, 10.0, dtype=dtype)
    delta = jaxrod.Delta(grid.h)
    key = jax.random.PRNGKey(n)
    f = jax.random.normal(key, (3, n, n, n), dtype)
    u = jaxrod.stokes_solve(grid, f, 1.0)  # a divergence-free field for interpolation
    mu = jnp.asarray(0.01, dtype)  # traced, as the viscosity of a Scene is
    ffts = jax.jit(lambda a: jnp.fft.irfftn(jnp.fft.rfftn(a, axes=(1, 2, 3)), s=(n, n, n), axes=(1, 2, 3)))
    stokes = jax.jit(lambda a, mu: jaxrod.stokes_solve(grid, a, mu))
    ns = jax.jit(lambda a, mu: jaxrod.navier_stokes_step(grid, a, 1.0, mu, 0.01))
    fns, args, names = [ffts, stokes, ns], [(f,), (f, mu), (f, mu)], ["ffts", "stokes", "ns_step"]
    for P in (200, 2000):
        pts = jax.random.uniform(jax.random.PRNGKey(P), (P, 3), dtype) * grid.length
        F = jax.random.normal(jax.random.PRNGKey(P + 1), (P, 3), dtype)

        def si(a, pts, F):
            s = jaxrod.support(grid, delta, pts)
            return jaxrod.spread(grid, delta, pts, F, supp=s), jaxrod.interpolate(grid, delta, a, pts, supp=s)

        fns.append(jax.jit(si))
        args.append((u, pts, F))
        names.append(f"spread_interp_{P}")
    med, samples, faults = timeit_many(fns, args, repeats)
    row = {"n": n, "dtype": jnp.dtype(dtype).name}
    for name, m, nf in zip(names, med, faults):
        row[name + "_s"] = m
        row[name + "_faults_per_call"] = nf
    S = dict(zip(names, samples))
    row["stokes_over_ffts"] = paired(S["stokes"], S["ffts"])
    row["ns_over_ffts"] = paired(S["ns_step"], S["ffts"])
    row["spread_interp_200_over_stokes"] = paired(S["spread_interp_200"], S["stokes"])
    return row


def worker(sizes, repeats, out):
    rows = []
    for n in sizes:
        for dtype in (jnp.float32, jnp.float64):
            rows.append(bench(n, dtype, repeats))
    Path(out).write_text(json.dumps(rows))


RATIOS = ("stokes_over_ffts", "ns_over_ffts", "spread_interp_200_over_stokes")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128])
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--processes", type=int, default=3)
    p.add_argument("--worker", type=Path, default=None, help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_fluid.json")
    args = p.parse_args()
    if args.worker is not None:
        return worker(args.sizes, args.repeats, args.worker)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.processes):
            path = Path(tmp) / f"run{i}.json"
            cmd = [sys.executable, __file__, "--worker", str(path), "--repeats", str(args.repeats)]
            subprocess.run(cmd + ["--sizes", *map(str, args.sizes)], check=True)
            runs.append(json.loads(path.read_text()))
            print(f"process {i + 1}/{args.processes} done", flush=True)
    rows = []
    print(
        f"{'n':>4} {'dtype':>8} {'3+3 FFT':>10} {'Stokes':>10} {'ratio':>6} {'NS step':>10} "
        f"{'s+i 200':>10} {'s+i 2000':>10} {'s+i200/Stokes':>13} {'faults/call FFT, Stokes':>24}"
        "   (medians over processes)"
    )
    for k, first in enumerate(runs[0]):
        row = {"n": first["n"], "dtype": first["dtype"]}
        for key in first:
            if key.endswith("_s") or key.endswith("_faults_per_call") or key in RATIOS:
                vals = [run[k][key] for run in runs]
                row[key] = statistics.median(vals)
                if key in RATIOS:
                    row[key + "_per_process"] = vals
        rows.append(row)
        ms = lambda x: f"{x * 1e3:8.2f}ms"
        print(
            f"{row['n']:>4} {row['dtype']:>8} {ms(row['ffts_s']):>10} {ms(row['stokes_s']):>10} "
            f"{row['stokes_over_ffts']:>6.2f} {ms(row['ns_step_s']):>10} "
            f"{ms(row['spread_interp_200_s']):>10} {ms(row['spread_interp_2000_s']):>10} "
            f"{row['spread_interp_200_over_stokes']:>13.3f} "
            f"{row['ffts_faults_per_call']:>11.0f}, {row['stokes_faults_per_call']:>10.0f}",
            flush=True,
        )
    out = {
        "machine": machine_info(),
        "method": f"{args.processes} processes x {args.repeats} interleaved repeats; paired ratios",
        "targets": {"stokes_over_ffts": 1.2, "spread_interp_200_over_stokes_at_n64": 0.10},
        "results": rows,
    }
    write_json(args.out, out)


if __name__ == "__main__":
    main()
