"""Benchmark of the fluid kernels against the FFTs they need, in one run.

For n = 32, 64, 128 and float32/float64: a Stokes solve (`jaxrod.stokes_solve`), a Navier–Stokes step
(`jaxrod.navier_stokes_step`), and spread + interpolate of 200 and 2 000 points (Peskin 4-point, c = h),
each next to the bare cost of 3 forward + 3 inverse `rfftn` on the same arrays. Medians of repeats of
jitted calls after compilation, the FFT, Stokes and NS timings interleaved repeat by repeat; writes
`scripts/results/bench_fluid.json`. (The NS step is timed on a random, not divergence-free, field: the
cost does not depend on it.)

Targets (issue 3): Stokes solve ≤ 1.2× its FFTs; spread + interpolate of 200 points ≤ 10% of a Stokes
solve at n = 64.  Usage: `python scripts/bench_fluid.py [--sizes 32 64 128] [--repeats 7]`.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402

import jaxrod  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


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


def timeit_many(fns, args, repeats, min_s=0.05):
    """Medians of `repeats` timings of each function, the functions interleaved repeat by repeat so
    that drifts of a noisy machine hit them alike (the ratios are what the targets are about)."""
    inner = [_calibrate(fn, args, min_s) for fn in fns]
    samples = [[] for _ in fns]
    for r in range(repeats):
        order = range(len(fns)) if r % 2 == 0 else reversed(range(len(fns)))
        for i in order:
            t0 = time.perf_counter()
            for _ in range(inner[i]):
                out = fns[i](*args)
            jax.block_until_ready(out)
            samples[i].append((time.perf_counter() - t0) / inner[i])
    return [statistics.median(s) for s in samples]


def bench(n, dtype, repeats):
    grid = jaxrod.Grid(n, 10.0, dtype=dtype)
    delta = jaxrod.Delta(grid.h)
    key = jax.random.PRNGKey(n)
    f = jax.random.normal(key, (3, n, n, n), dtype)
    u = jaxrod.stokes_solve(grid, f, 1.0)  # a divergence-free field for interpolation
    ffts = jax.jit(lambda a: jnp.fft.irfftn(jnp.fft.rfftn(a, axes=(1, 2, 3)), s=(n, n, n), axes=(1, 2, 3)))
    stokes = jax.jit(lambda a: jaxrod.stokes_solve(grid, a, 0.01))
    ns = jax.jit(lambda a: jaxrod.navier_stokes_step(grid, a, 1.0, 0.01, 0.01))
    row = {"n": n, "dtype": jnp.dtype(dtype).name}
    row["ffts_s"], row["stokes_s"], row["ns_step_s"] = timeit_many([ffts, stokes, ns], (f,), repeats)
    for P in (200, 2000):
        pts = jax.random.uniform(jax.random.PRNGKey(P), (P, 3), dtype) * grid.length
        F = jax.random.normal(jax.random.PRNGKey(P + 1), (P, 3), dtype)

        def si(a, pts=pts, F=F):
            s = jaxrod.support(grid, delta, pts)
            return jaxrod.spread(grid, delta, pts, F, supp=s), jaxrod.interpolate(grid, delta, a, pts, supp=s)

        row[f"spread_interp_{P}_s"] = timeit_many([jax.jit(si)], (u,), repeats)[0]
    row["stokes_over_ffts"] = row["stokes_s"] / row["ffts_s"]
    row["ns_over_ffts"] = row["ns_step_s"] / row["ffts_s"]
    row["spread_interp_200_over_stokes"] = row["spread_interp_200_s"] / row["stokes_s"]
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_fluid.json")
    args = p.parse_args()
    rows = []
    print(
        f"{'n':>4} {'dtype':>8} {'3+3 FFT':>10} {'Stokes':>10} {'ratio':>6} {'NS step':>10} "
        f"{'s+i 200':>10} {'s+i 2000':>10} {'s+i200/Stokes':>13}"
    )
    for n in args.sizes:
        for dtype in (jnp.float32, jnp.float64):
            r = bench(n, dtype, args.repeats)
            rows.append(r)
            ms = lambda x: f"{x * 1e3:8.2f}ms"
            print(
                f"{n:>4} {r['dtype']:>8} {ms(r['ffts_s']):>10} {ms(r['stokes_s']):>10} "
                f"{r['stokes_over_ffts']:>6.2f} {ms(r['ns_step_s']):>10} {ms(r['spread_interp_200_s']):>10} "
                f"{ms(r['spread_interp_2000_s']):>10} {r['spread_interp_200_over_stokes']:>13.3f}",
                flush=True,
            )
    out = {
        "machine": {"platform": platform.platform(), "jax": jax.__version__, "device": str(jax.devices()[0])},
        "results": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
