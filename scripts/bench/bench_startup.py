"""Start-up time of the command line (issue 28: `jaxrod --help` and `jaxrod presets` answer in ≤ 1 s).

**Protocol.** Each command runs in a fresh process, with this tree's jaxrod first on `PYTHONPATH`:
`python -c pass` (the interpreter's own start, the baseline), `python -c "import jaxrod"`, and the command
lines `--help`, `--version`, `run --help`, `presets` and `presets michell` (as `python -m jaxrod ...`, and
`--help` also through the installed `jaxrod` script, which imports `jaxrod.frontends.cli` the same way).
With `--compare DIR`, the same commands of another checkout (e.g. the tree before a change) run in the
same rounds. The commands run in rounds, each round every command once in a new random order
(interleaved, so that a change of the machine's load falls on all of them alike); `--repeats` rounds
(default 9, at least 7). For each command: the median wall time of its processes, their min and max, the
median minus the baseline's (what jaxrod adds to the interpreter's start) and the ratio of medians to
the baseline's. The 1-minute load average at the start and the end is recorded (the VM is shared: a load
above its CPUs slows every figure). Writes `scripts/results/bench_startup.json`.

Usage: `python scripts/bench/bench_startup.py [--repeats 9] [--compare /path/to/other/tree]` (about
`repeats × (commands) × 0.1–3 s`: ~1 min with a comparison against a tree that imports JAX at start-up).
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TARGET_S = 1.0  # issue 28: --help and presets in ≤ 1 s

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "import jaxrod": ["-c", "import jaxrod"],
    "jaxrod --help": ["-m", "jaxrod", "--help"],
    "jaxrod --version": ["-m", "jaxrod", "--version"],
    "jaxrod run --help": ["-m", "jaxrod", "run", "--help"],
    "jaxrod presets": ["-m", "jaxrod", "presets"],
    "jaxrod presets michell": ["-m", "jaxrod", "presets", "michell"],
}
SCRIPT = Path(sys.executable).parent / "jaxrod"  # the installed console script


def _argv(name: str) -> list[str]:
    if name == "script jaxrod --help":
        return [sys.executable, str(SCRIPT), "--help"]
    return [sys.executable, *COMMANDS[name]]


def _time(argv: list[str], tree: Path) -> float:
    """Wall time of one process of `argv` with `tree`'s jaxrod first on the path (its output discarded;
    a failure is an error of the benchmark)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, (str(tree), os.environ.get("PYTHONPATH")))),
    }
    t0 = time.perf_counter()
    p = subprocess.run(
        argv, env=env, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=300
    )
    seconds = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} (PYTHONPATH={tree}) failed: {p.stderr.decode()[-2000:]}")
    return seconds


def _summary(times: list[float], base: float) -> dict:
    med = statistics.median(times)
    return {
        "median_s": med,
        "min_s": min(times),
        "max_s": max(times),
        "over_baseline_s": med - base,
        "ratio_to_baseline": med / base,
        "times_s": times,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=9)
    p.add_argument("--compare", type=Path, default=None, metavar="DIR", help="another tree, timed alike")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_startup.json")
    args = p.parse_args()
    if args.repeats < 7:
        p.error("--repeats must be ≥ 7")
    names = list(COMMANDS) + (["script jaxrod --help"] if SCRIPT.exists() else [])
    trees = {"this": ROOT} | ({"compare": args.compare.resolve()} if args.compare else {})
    jobs = [
        (tree, name) for tree in trees for name in names if not (tree != "this" and name == "python -c pass")
    ]
    times = {job: [] for job in jobs}
    load_start, t_start = os.getloadavg()[0], time.perf_counter()
    rng = random.Random(0)
    for _ in range(args.repeats):
        for job in rng.sample(jobs, len(jobs)):
            times[job].append(_time(_argv(job[1]), trees[job[0]]))
    base = statistics.median(times[("this", "python -c pass")])
    results = {
        tree: {name: _summary(times[(tree, name)], base) for name in names if (tree, name) in times}
        for tree in trees
    }
    from benchmarking import machine_info, write_json  # after the timings: it imports JAX

    this = results["this"]
    data = {
        "benchmark": "bench_startup",
        "protocol": __doc__.split("**Protocol.** ", 1)[1].split("\n\nUsage")[0].replace("\n", " "),
        "repeats": args.repeats,
        "trees": {k: str(v) for k, v in trees.items()},
        "target_s": TARGET_S,
        "meets_target": all(
            this[n]["median_s"] <= TARGET_S for n in this if n.startswith(("jaxrod", "script"))
        ),
        "load_average_start": load_start,
        "load_average_end": os.getloadavg()[0],
        "cpus": os.cpu_count(),
        "wall_s": time.perf_counter() - t_start,
        "machine": machine_info(),
        "results": results,
    }
    write_json(args.out, data)
    for tree, rows in results.items():
        for name, row in rows.items():
            print(
                f"{tree:8s} {name:26s} median {row['median_s']:.3f} s  "
                f"[{row['min_s']:.3f}, {row['max_s']:.3f}]  +{row['over_baseline_s']:.3f} s over the baseline"
            )
    print(f"load average {load_start:.2f} -> {data['load_average_end']:.2f}; wrote {args.out}")


if __name__ == "__main__":
    main()
