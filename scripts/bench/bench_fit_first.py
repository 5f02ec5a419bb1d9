"""The first `fit` of a process (issue 28: ≤ 10 s): the 16-node Dry ring of `tests/inverse/test_fit.py`,
fitted from 50% off in (a12, a3, b) with 30 Adam steps, in a fresh process.

**Protocol.** Fresh processes, interleaved over `--repeats` rounds (the VM is shared and loaded: what
runs next to a process slows it, so each round runs the variants back to back):

1. `baseline`: `import jaxrod` and the observed run, `jaxrod.solve(scene(A, A3, B), T1, DT,
   save_every=EVERY)` (the part of a user's script before the fit);
2. `fit`: the same, then `jaxrod.fit(scene(1.5A, 0.5A3, 0.5B), observed, ("a12", "a3", "b"),
   steps=30)` (with its uncertainties) timed, then the same fit again (every program in memory: its
   time over 30 is the cost of an iteration);
3. `reference` (with `--reference DIR`): the `fit` process with the jaxrod of another tree first on the
   path (e.g. the code before this change: `git archive COMMIT jaxrod | tar -x -C DIR`).

Each process reports the wall and CPU (`time.process_time`, all threads) time of each part, the XLA
compilations of the first fit (`jax.monitoring` events `/jax/core/compile/backend_compile_duration`: their
count, sum and the programs by name), the tracing time, and the 1-minute load average at its start. The
summary gives the medians over the rounds with the range (min–max), and the median of the per-round
ratio reference/fit. Target: the first fit ≤ 10 s (≤ 8 s for margin) on the 2-CPU VM. Writes
`scripts/results/bench_fit_first.json`.

Usage: `python scripts/bench/bench_fit_first.py [--repeats 3] [--reference DIR]` (~1–2 min).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COMPILE = "/jax/core/compile/backend_compile_duration"
TRACE = "/jax/core/compile/jaxpr_trace_duration"
STEPS = 30
TARGET_S = 10.0


def worker(mode: str) -> dict:
    """One process: the import and the observed run, and for `mode` "fit" the two fits."""
    load = os.getloadavg()[0]
    w0, c0 = time.perf_counter(), time.process_time()
    import jax

    jax.config.update("jax_enable_x64", True)
    from jax import monitoring

    events = []
    monitoring.register_event_duration_secs_listener(
        lambda event, seconds, **kw: events.append((event, seconds, kw.get("fun_name", "?")))
    )
    import jaxrod

    # The Dry ring of tests/inverse/test_fit.py, from this tree's jaxrod/_reference/fit_ring.py (loaded
    # by path: a reference tree's jaxrod need not have it; it uses the public API only).
    spec = importlib.util.spec_from_file_location("fit_ring_case", ROOT / "jaxrod/_reference/fit_ring.py")
    case = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(case)
    A3, DT, EVERY, T1, A, B, scene = case.A3, case.DT, case.EVERY, case.T1, case.A, case.B, case.dry_scene

    observed = jaxrod.solve(scene(A, A3, B), T1, DT, save_every=EVERY)
    jax.block_until_ready(observed.X)
    w1, c1 = time.perf_counter(), time.process_time()
    out = {
        "jaxrod": str(Path(jaxrod.__file__).parent),
        "load_start": load,
        "import_solve_s": w1 - w0,
        "import_solve_cpu_s": c1 - c0,
    }
    if mode == "baseline":
        return out
    n0 = len(events)
    start = scene(1.5 * A, 0.5 * A3, 0.5 * B)
    res = jaxrod.fit(start, observed, ("a12", "a3", "b"), steps=STEPS)
    jax.block_until_ready(res.loss)
    w2, c2 = time.perf_counter(), time.process_time()
    first = events[n0:]
    compiles = [(name, s) for e, s, name in first if e == COMPILE]
    programs: dict = {}
    for name, s in compiles:
        programs[name] = programs.get(name, 0.0) + s
    again = jaxrod.fit(start, observed, ("a12", "a3", "b"), steps=STEPS)
    jax.block_until_ready(again.loss)
    w3 = time.perf_counter()
    out.update(
        fit_s=w2 - w1,
        fit_cpu_s=c2 - c1,
        compiles=len(compiles),
        compile_s=sum(s for _, s in compiles),
        trace_s=sum(s for e, s, _ in first if e == TRACE),
        programs={k: round(v, 3) for k, v in sorted(programs.items(), key=lambda kv: -kv[1])},
        second_fit_s=w3 - w2,
        iteration_s=(w3 - w2) / STEPS,
        final_loss=float(res.loss[-1]),
        params={k: float(v) if v.ndim == 0 else [float(x) for x in v] for k, v in res.params.items()},
    )
    return out


def run(mode: str, path: str | None = None) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (path, str(ROOT), env.get("PYTHONPATH")) if p)
    cmd = [sys.executable, __file__, "--worker", mode]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _summary(rows: list[dict], key: str) -> dict:
    vals = [r[key] for r in rows]
    return {"median": statistics.median(vals), "min": min(vals), "max": max(vals)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--reference", help="a tree whose jaxrod the reference processes import")
    ap.add_argument("--reference-label", default="reference")
    ap.add_argument("--out", default=str(ROOT / "scripts" / "results" / "bench_fit_first.json"))
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker)))
        return
    from benchmarking import machine_info, write_json

    rounds = []
    for r in range(args.repeats):
        row = {"baseline": run("baseline"), "fit": run("fit")}
        if args.reference:
            row["reference"] = run("fit", args.reference)
        rounds.append(row)
        f = row["fit"]
        ref = f", reference fit {row['reference']['fit_s']:.2f} s" if args.reference else ""
        print(
            f"round {r}: import+solve {row['baseline']['import_solve_s']:.2f} s, "
            f"first fit {f['fit_s']:.2f} s (cpu {f['fit_cpu_s']:.2f} s, {f['compiles']} compilations, "
            f"{f['compile_s']:.2f} s){ref}; "
            f"load {row['baseline']['load_start']:.1f}",
            flush=True,
        )
    summary = {
        "baseline_import_solve_s": _summary([r["baseline"] for r in rounds], "import_solve_s"),
        "first_fit_s": _summary([r["fit"] for r in rounds], "fit_s"),
        "first_fit_cpu_s": _summary([r["fit"] for r in rounds], "fit_cpu_s"),
        "first_fit_compile_s": _summary([r["fit"] for r in rounds], "compile_s"),
        "first_fit_compiles": _summary([r["fit"] for r in rounds], "compiles"),
        "iteration_s": _summary([r["fit"] for r in rounds], "iteration_s"),
        "load_start": _summary([r["baseline"] for r in rounds], "load_start"),
        "target_s": TARGET_S,
    }
    summary["meets_target"] = summary["first_fit_s"]["median"] <= TARGET_S
    if args.reference:
        refs = [r["reference"] for r in rounds]
        summary[f"{args.reference_label}_first_fit_s"] = _summary(refs, "fit_s")
        summary[f"{args.reference_label}_first_fit_cpu_s"] = _summary(refs, "fit_cpu_s")
        summary[f"{args.reference_label}_compiles"] = _summary(refs, "compiles")
        summary[f"{args.reference_label}_iteration_s"] = _summary(refs, "iteration_s")
        ratio = [r["reference"]["fit_s"] / r["fit"]["fit_s"] for r in rounds]
        summary[f"{args.reference_label}_over_fit_first_fit"] = statistics.median(ratio)
        it = [r["reference"]["iteration_s"] / r["fit"]["iteration_s"] for r in rounds]
        summary[f"{args.reference_label}_over_fit_iteration"] = statistics.median(it)
    print(json.dumps(summary, indent=1))
    write_json(
        args.out,
        {
            "benchmark": "bench_fit_first",
            "description": __doc__.split("\n\n")[0],
            "machine": machine_info(),
            "repeats": args.repeats,
            "reference": args.reference,
            "summary": summary,
            "rounds": rounds,
        },
    )


if __name__ == "__main__":
    main()
