"""Compile time of every preset (issues 19, 28 and 31): what the first `jaxrod run PRESET` of a process
spends compiling, and what a second process spends with the persistent compilation cache.

**Protocol.** For each preset of `jaxrod.presets.PRESETS` (and each variant of `VARIANTS`: a preset with
other settings, e.g. `method=adaptive`), three fresh processes, one after the other, each running the
command line in-process (`jaxrod.frontends.cli.main`) twice:
`jaxrod run PRESET --set t1=T --out FILE.h5 --no-progress`, with T = `--frames` (default 2) frames of
the preset (T = frames × save_every × dt; the preset's own n, nodes, dt, method, float64; a preset
whose save_every exceeds `--max-steps-per-frame` (default 100) runs with that save_every instead,
`--set save_every=…`: the same programs, a different constant, and a shorter run):

1. `no_cache`: with `--no-cache`, the compile time of a fresh process (the figure of the targets:
   ≤ 20 s per preset in issue 19, ≤ 8 s in issue 28);
2. `cache_cold`: with `--cache-dir` in a new temporary folder: the same, plus the writing of the cache;
3. `cache_warm`: with the same `--cache-dir`: a second process that loads its programs from the cache
   (target ≤ 1 s compiling).

Measured in each process with `jax.monitoring` listeners: `compile_s`, the sum of the durations of the
`/jax/core/compile/backend_compile_duration` events of the first call (every XLA compilation, or load from
the persistent cache, records one), their count, the programs above 0.1 s, the tracing
(`jaxpr_trace_duration`) and lowering (`jaxpr_to_mlir_module_duration`) time, and the cache hits and
misses (`uncached`: compilations that were neither: programs JAX does not look up because they call
back to the host, or compiled before the command line opened the cache; `retrieval_s`, the time of the loads,
`/jax/compilation_cache/cache_retrieval_time_sec`); `first_call_cpu_s`, the process's CPU time in the
first call (less sensitive to other work on the VM than the wall times); the size of each cache entry
(`cache_files`: name and bytes, what a second process reads and deserializes); `first_call_s` and
`second_call_s`, the wall time of the two calls (the second has every program in memory:
`first_call_s − second_call_s` is the first-call overhead), `compiles_second_call` (0 expected),
`import_s` (importing jaxrod), the process's wall time and the 1-minute load average at its start and
end (the VM is shared: a load above its 2 CPUs slows every figure). Writes
`scripts/results/bench_compile.json`. Usage: `python scripts/bench/bench_compile.py [--frames 2]
[--presets NAME ...] [--max-steps-per-frame 100]` (~4 min on the quiet 2-CPU VM).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COMPILE = "/jax/core/compile/backend_compile_duration"
TRACE = "/jax/core/compile/jaxpr_trace_duration"
LOWER = "/jax/core/compile/jaxpr_to_mlir_module_duration"
RETRIEVAL = "/jax/compilation_cache/cache_retrieval_time_sec"
TARGET_COMPILE_S, TARGET_WARM_S = 8.0, 1.0  # issues 28 and 31; issue 19's was 20 s
# Variants: a preset run with other settings (`--set KEY=VALUE`), named PRESET+WHAT.
VARIANTS = {"relax+adaptive": ("relax", ["method=adaptive"])}


def worker(name: str, frames: int, cache: str | None, max_steps_per_frame: int) -> dict:
    """One process: two runs of the preset (or variant) through the command line; the figures of the module
    docstring."""
    t_process, load = time.perf_counter(), os.getloadavg()[0]
    from jax import monitoring

    stats = {
        "compile_s": 0.0, "compiles": 0, "trace_s": 0.0, "lower_s": 0.0, "hits": 0, "misses": 0,
        "retrieval_s": 0.0,
    }  # fmt: skip
    programs = []

    def duration(event, seconds, **kw):
        if event == COMPILE:
            stats["compile_s"] += seconds
            stats["compiles"] += 1
            programs.append((kw.get("fun_name", "?"), seconds))
        elif event == TRACE:
            stats["trace_s"] += seconds
        elif event == LOWER:
            stats["lower_s"] += seconds
        elif event == RETRIEVAL:
            stats["retrieval_s"] += seconds

    def count(event, **kw):
        if event == "/jax/compilation_cache/cache_hits":
            stats["hits"] += 1
        elif event == "/jax/compilation_cache/cache_misses":
            stats["misses"] += 1

    monitoring.register_event_duration_secs_listener(duration)
    monitoring.register_event_listener(count)
    t0 = time.perf_counter()
    from jaxrod.frontends import cli, presets

    import_s = time.perf_counter() - t0
    preset, sets = VARIANTS.get(name, (name, []))
    cfg = presets.config(preset)
    every = min(cfg["save_every"], max_steps_per_frame)
    t1 = frames * every * cfg["dt"]
    sets = [*sets, f"t1={t1!r}"] + ([f"save_every={every}"] if every != cfg["save_every"] else [])
    options = ["--no-cache"] if cache is None else ["--cache-dir", cache]
    for kv in sets:
        options += ["--set", kv]
    with tempfile.TemporaryDirectory() as tmp:

        def call(name):
            argv = ["run", preset, "--out", f"{tmp}/{name}.h5", "--no-progress"]
            start, cpu = time.perf_counter(), time.process_time()
            rc = cli.main([*argv, *options])
            if rc != 0:
                raise SystemExit(f"jaxrod run {preset} {' '.join(options)} failed with status {rc}")
            return time.perf_counter() - start, time.process_time() - cpu

        first, first_cpu = call("first")
        first_stats = dict(stats)
        first_stats["uncached"] = first_stats["compiles"] - first_stats["hits"] - first_stats["misses"]
        top = sorted(((n, round(s, 3)) for n, s in programs if s > 0.1), key=lambda p: -p[1])
        second, _ = call("second")
    return {
        **first_stats,
        "compiles_second_call": stats["compiles"] - first_stats["compiles"],
        "programs_over_0.1s": top,
        "first_call_s": first,
        "first_call_cpu_s": first_cpu,
        "second_call_s": second,
        "first_call_overhead_s": first - second,
        "import_s": import_s,
        "process_wall_s": time.perf_counter() - t_process,
        "load_average_1min": [load, os.getloadavg()[0]],  # at the start and the end: other work on the VM
        "t1": t1,
        "save_every": every,
        "settings": sets,
        "frames": frames,
    }


def in_fresh_process(preset: str, frames: int, cache: str | None, max_steps_per_frame: int) -> dict:
    argv = [sys.executable, __file__, "--worker", preset, "--frames", str(frames)]
    argv += ["--max-steps-per-frame", str(max_steps_per_frame)]
    argv += [] if cache is None else ["--cache", cache]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        raise SystemExit(f"the worker for {preset} failed:\n{proc.stderr}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["subprocess_wall_s"] = time.perf_counter() - t0  # with the interpreter's start
    return result


def folder_size(path: Path) -> tuple[int, int, list]:
    """The cache folder's entries: their count, total bytes, and (name, bytes) of each, largest first."""
    files = sorted((p for p in path.rglob("*") if p.is_file()), key=lambda p: -p.stat().st_size)
    sizes = [(str(p.relative_to(path)), p.stat().st_size) for p in files]
    return len(files), sum(b for _, b in sizes), sizes


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=2, help="frames of each run (t1 = frames × save_every × dt)")
    p.add_argument("--presets", nargs="*", default=None, help="default: every preset and variant")
    p.add_argument("--max-steps-per-frame", type=int, default=100, help="cap on a preset's save_every")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_compile.json")
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--cache", default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.frames, args.cache, args.max_steps_per_frame)))
        return

    import jax

    jax.config.update("jax_enable_x64", True)
    from benchmarking import machine_info, write_json

    import jaxrod

    names = [*jaxrod.presets.PRESETS, *VARIANTS] if args.presets is None else args.presets
    t_all = time.perf_counter()
    results = {}
    for name in names:
        cap = args.max_steps_per_frame
        row = {"no_cache": in_fresh_process(name, args.frames, None, cap)}
        with tempfile.TemporaryDirectory() as cache:
            row["cache_cold"] = in_fresh_process(name, args.frames, cache, cap)
            row["cache_entries"], row["cache_bytes"], row["cache_files"] = folder_size(Path(cache))
            row["cache_warm"] = in_fresh_process(name, args.frames, cache, cap)
        row["meets_compile_target"] = row["no_cache"]["compile_s"] <= TARGET_COMPILE_S
        row["meets_warm_target"] = row["cache_warm"]["compile_s"] <= TARGET_WARM_S
        results[name] = row
        n, c, w = row["no_cache"], row["cache_cold"], row["cache_warm"]
        print(
            f"{name:15s} no cache: compile {n['compile_s']:5.2f} s ({n['compiles']} programs; "
            f"{n['programs_over_0.1s'][:2]}), trace {n['trace_s']:.2f} s, lower {n['lower_s']:.2f} s, "
            f"first call {n['first_call_s']:.2f} s, second {n['second_call_s']:.2f} s | cold cache: compile "
            f"{c['compile_s']:.2f} s | warm cache: compile {w['compile_s']:.2f} s ({w['hits']} hits, "
            f"{w['misses']} misses, {w['uncached']} uncached; {w['programs_over_0.1s'][:2]}), first call "
            f"{w['first_call_s']:.2f} s | cache {row['cache_entries']} files, "
            f"{row['cache_bytes'] / 2**20:.2f} MiB (largest {row['cache_files'][:1]}) | load "
            f"{n['load_average_1min'][0]:.1f}",
            flush=True,
        )
    out = {
        "machine": machine_info(),
        "protocol": __doc__.split("**Protocol.**", 1)[1].split("Writes", 1)[0].strip(),
        "targets": {"compile_s_per_preset": TARGET_COMPILE_S, "warm_compile_s": TARGET_WARM_S},
        "frames": args.frames,
        "max_steps_per_frame": args.max_steps_per_frame,
        "results": results,
        "wall_s": time.perf_counter() - t_all,
    }
    write_json(args.out, out)
    print(f"wall time {out['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
