"""Step cost of each scene variant, in one run: what each static switch saves.

Variants (ex4's twisted ring, 200 nodes, L = 10, μ = 0.01, ρ = 1, c = h): Navier–Stokes with and without
advection (unsteady Stokes) and with and without couple exchange; quasi-static Stokes with and without
couples; Dry. Each is a jitted `lax.fori_loop` of `--steps` steps of `jaxrod.step`, timed after
compilation; the variants are interleaved repeat by repeat and the median per step is reported, with
the ratio to the full NS step of the same repeat (paired medians). Also times the bare fluid solve each
variant needs (one NS step; two Stokes solves) for reference. Writes `scripts/results/bench_scenes.json`.

Usage: `python scripts/bench/bench_scenes.py [--n 32 64] [--steps 20] [--repeats 7]`.

Comparing two source trees (before and after a refactor, in the same run):

    python scripts/bench/bench_scenes.py --baseline-tree /tmp/before [--n 32 64] [--steps 20] [--repeats 7]

starts two persistent worker processes with the same interpreter, each running this script in its
(internal) `--worker` mode: one with `PYTHONPATH=<baseline tree>`, one with `PYTHONPATH=<current tree>`
(`--current-tree`, by default this repository's root). Each reports the `jaxrod.__file__` it imported,
which must lie in its own tree (PYTHONPATH comes before the editable install), builds and compiles every
variant once (the baseline first; the current worker runs at the baseline's Δt, so both trees time the
same steps), and then answers one JSON request a line on stdin ("time variant V": the seconds per step of
one call) on stdout. The parent interleaves them: each repeat, each variant, baseline then current, the
order of the trees and of the variants reversed every other repeat, so only one worker computes at a time
and drift cancels. For each variant it reports each tree's median per-step time and the paired ratio
current / baseline of each repeat: its median, min–max and interquartile range (a ratio whose min–max
holds 1 is within noise; the spread of one tree against itself, below, is the noise of the machine).
Writes `scripts/results/bench_scenes_refactor.json` with both trees' `jaxrod.__file__` (and commit). Uses
only the public API the two trees share (`jaxrod.step`, `State`, `Scene`, `Grid`, `ring`, `Moduli`,
`NavierStokes`, `Stokes`, `Dry`, `stokes_solve`, `navier_stokes_step`, `scene.centered`; `stable_dt` in
the baseline only); the michell compile time (`presets`, `simulate`) is the single-tree mode's only. A
check of the method: `--baseline-tree /tmp/before --current-tree /tmp/before` times one tree against
itself (ratios ≈ 1, the spread is the noise).
"""

from __future__ import annotations

import argparse
import json
import os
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

# jaxrod is imported inside the functions: the parent of a tree comparison never imports it (each worker
# imports its own tree's).

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "scripts" / "results"


def variants(n, nodes):
    import jaxrod

    g = jaxrod.Grid(n, 10.0)
    rod = jaxrod.scene.centered(jaxrod.ring(nodes, 2.5, 5, perturbation=(2, 0.01)), 10.0)
    mod = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)
    ns = lambda advect: jaxrod.NavierStokes(g, 1.0, 0.01, advect=advect)
    return (
        g,
        rod,
        {
            "navier-stokes": jaxrod.Scene(rod, mod, ns(True)),
            "navier-stokes, no couples": jaxrod.Scene(rod, mod, ns(True), couples=False),
            "unsteady stokes (no advection)": jaxrod.Scene(rod, mod, ns(False)),
            "unsteady stokes, no couples": jaxrod.Scene(rod, mod, ns(False), couples=False),
            "stokes": jaxrod.Scene(rod, mod, jaxrod.Stokes(g, 0.01)),
            "stokes, no couples": jaxrod.Scene(rod, mod, jaxrod.Stokes(g, 0.01), couples=False),
            "dry": jaxrod.Scene(rod, mod, jaxrod.Dry(1.0, 1.0)),
        },
    )


def runner(scene, steps, dt):
    import jaxrod

    @eqx.filter_jit
    def run(scene, state):
        return jax.lax.fori_loop(0, steps, lambda i, s: jaxrod.step(scene, s, dt), state)

    return lambda: run(scene, jaxrod.State(scene.rod, scene.u))


def build(n, nodes, steps, dts=None):
    """The timed callables (each variant, then the bare fluid solves), each called once: `(fns, dts,
    first_call_s)`. `dts` maps a variant to its Δt; by default half its `jaxrod.stable_dt`."""
    import jaxrod

    g, rod, scenes = variants(n, nodes)
    # Each variant at half its estimated stability limit (the cost of a step does not depend on Δt, but
    # a blown-up state would time NaN arithmetic).
    if dts is None:
        dts = {k: 0.5 * float(jaxrod.stable_dt(sc)) for k, sc in scenes.items()}
    fns = {k: runner(sc, steps, dts[k]) for k, sc in scenes.items()}
    u = jax.random.normal(jax.random.PRNGKey(0), (3, n, n, n))
    ns_fluid = jax.jit(
        lambda u: jax.lax.fori_loop(
            0, steps, lambda i, v: jaxrod.navier_stokes_step(g, v, 1.0, 0.01, 0.002), u
        )
    )
    stokes2 = jax.jit(
        lambda f: jax.lax.fori_loop(0, 2 * steps, lambda i, v: jaxrod.stokes_solve(g, v, 0.01), f)
    )
    fns["bare: NS fluid step"] = lambda: ns_fluid(u)
    fns["bare: 2 Stokes solves"] = lambda: stokes2(u)
    first_call_s = {}
    for k, f in fns.items():
        t0 = time.perf_counter()
        jax.block_until_ready(f())
        first_call_s[k] = time.perf_counter() - t0
    return fns, dts, first_call_s


def time_call(f, steps):
    """Seconds per step of one call of a compiled callable of `steps` steps."""
    t0 = time.perf_counter()
    jax.block_until_ready(f())
    return (time.perf_counter() - t0) / steps


def bench(n, nodes, steps, repeats):
    fns, _, compile_s = build(n, nodes, steps)
    samples = {k: [] for k in fns}
    keys = list(fns)
    for r in range(repeats):
        for k in keys if r % 2 == 0 else reversed(keys):
            samples[k].append(time_call(fns[k], steps))
    ref = samples["navier-stokes"]
    pair = lambda a, b: statistics.median(x / y for x, y in zip(samples[a], samples[b]))
    targets = {
        # issue 6 §4: coupled Stokes step ≤ 1.3× its two bare solves; NS step ≤ 1.5× the Stokes step
        "stokes_step_over_2_solves": pair("stokes", "bare: 2 Stokes solves"),
        "ns_step_over_stokes_step": pair("navier-stokes", "stokes"),
        "ns_step_over_bare_ns_fluid_step": pair("navier-stokes", "bare: NS fluid step"),
    }
    rows = []
    for k in keys:
        rows.append(
            {
                "variant": k,
                "step_s": statistics.median(samples[k]),
                "ratio_to_ns": statistics.median(a / b for a, b in zip(samples[k], ref)),
                "first_call_s": compile_s[k],
            }
        )
    return rows, targets


def compile_time(preset="michell"):
    """Seconds of the first `simulate` call of a preset beyond the same call once compiled (one chunk of
    `save_every` steps): the compile time a user waits for."""
    import jaxrod

    presets = jaxrod.presets
    cfg = presets.config(preset)
    scene, dt, k = presets.build(cfg), cfg["dt"], cfg["save_every"]
    run = lambda: jaxrod.simulate(scene, k * dt, dt, save_every=k, progress=False)
    t0 = time.perf_counter()
    run()
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    run()
    return first - (time.perf_counter() - t0)


def single(args):
    results = {}
    for n in args.n:
        rows, targets = bench(n, args.nodes, args.steps, args.repeats)
        results[str(n)] = rows
        results[f"{n}_targets"] = targets
        print(f"n = {n}, {args.nodes} nodes (per step, median of {args.repeats}; ratio to the full NS step)")
        for r in rows:
            print(f"  {r['variant']:32s} {r['step_s'] * 1e3:9.3f} ms  {r['ratio_to_ns']:6.3f}")
        for k, v in targets.items():
            print(f"  {k:40s} {v:6.3f}  (paired median)")
    comp = compile_time("michell")
    print(f"compile time of the michell preset (first simulate call minus a compiled one): {comp:.2f} s")
    out = {
        "machine": machine_info(),
        "dtype": str(jnp.result_type(float)),
        "dt": "each variant at 0.5 * jaxrod.stable_dt(scene)",
        "results": results,
        "compile_michell_s": comp,
    }
    write_json(args.out or RESULTS / "bench_scenes.json", out)


# ---------------------------------------------------------------------------------------------------------
# Tree comparison: the worker (one per tree) and the parent that interleaves the two.


def worker(args):
    """Serve timings of one tree on stdin / stdout, one JSON object a line. Sends `{"hello": ...}` once
    jaxrod is imported; on `{"dts": ...}` compiles every variant and sends `{"ready": ...}`; then
    answers `{"variant": V}` with `{"step_s": seconds per step}` until `{"op": "quit"}` or the end of
    stdin."""
    # The protocol owns the real stdout; anything else printed (by jax, jaxrod or C code) goes to stderr.
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    send = lambda obj: proto.write(json.dumps(obj) + "\n")

    import jaxrod

    send(
        {
            "hello": True,
            "jaxrod_file": jaxrod.__file__,
            "jaxrod_version": getattr(jaxrod, "__version__", None),
            "dtype": str(jnp.result_type(float)),
            "pid": os.getpid(),
        }
    )
    # The time steps: {"dts": {variant: Δt}} (or {"dts": null}: half each variant's stable_dt).
    line = sys.stdin.readline()
    msg = json.loads(line) if line.strip() else {}
    if "dts" not in msg:  # told to quit (or the parent is gone)
        return
    fns, dts, first_call_s = build(args.n[0], args.nodes, args.steps, msg["dts"])
    send({"ready": True, "variants": list(fns), "dts": dts, "first_call_s": first_call_s})
    for line in sys.stdin:
        if not line.strip():
            continue
        req = json.loads(line)
        if req.get("op") == "quit":
            break
        k = req.get("variant")
        if k not in fns:
            send({"error": f"unknown variant {k!r}"})
            continue
        send({"step_s": time_call(fns[k], args.steps)})


class Worker:
    """A worker process of this script importing jaxrod from `tree`."""

    def __init__(self, name, tree, n, args):
        self.name, self.tree = name, Path(tree).resolve()
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--n", str(n)]
        cmd += ["--nodes", str(args.nodes), "--steps", str(args.steps)]
        env = dict(os.environ, PYTHONPATH=str(self.tree))
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1, env=env
        )

    def receive(self, key):
        line = self.proc.stdout.readline()
        if not line:
            rc = self.proc.wait()
            raise RuntimeError(
                f"the {self.name} worker ({self.tree}) exited with status {rc} before answering "
                "(its traceback is above)"
            )
        reply = json.loads(line)
        if key not in reply:
            raise RuntimeError(f"the {self.name} worker answered {reply}")
        return reply

    def hello(self):
        """The worker's first message, once it imported jaxrod, which must be its tree's."""
        reply = self.receive("hello")
        file = Path(reply["jaxrod_file"]).resolve()
        if not file.is_relative_to(self.tree):
            raise RuntimeError(f"the {self.name} worker imported jaxrod from {file}, not from {self.tree}")
        return reply

    def build(self, dts=None):
        """Have the worker compile every variant at `dts` (by default its own half stable_dt)."""
        self.proc.stdin.write(json.dumps({"dts": dts}) + "\n")
        return self.receive("ready")

    def time(self, variant):
        self.proc.stdin.write(json.dumps({"variant": variant}) + "\n")
        return self.receive("step_s")["step_s"]

    def close(self):
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(json.dumps({"op": "quit"}) + "\n")
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()


def tree_info(tree):
    """The commit of a checkout and the paths under jaxrod/ that differ from it (None outside git)."""
    tree = Path(tree).resolve()
    git = lambda *a: (
        subprocess.run(
            ["git", "-C", str(tree), *a],
            capture_output=True,
            text=True,
            check=True,
            # no index refresh: another process may be working in the same checkout
            env=dict(os.environ, GIT_OPTIONAL_LOCKS="0"),
        ).stdout
    )
    try:
        commit = git("rev-parse", "HEAD").strip()
        changed = git("status", "--porcelain", "--", "jaxrod").splitlines()
    except (OSError, subprocess.CalledProcessError):
        return {"dir": str(tree), "commit": None, "changed_under_jaxrod": None}
    return {"dir": str(tree), "commit": commit, "changed_under_jaxrod": len(changed)}


def spread(ratios):
    q = statistics.quantiles(ratios, n=4, method="inclusive") if len(ratios) > 1 else [ratios[0]] * 3
    return {
        "ratio": statistics.median(ratios),
        "ratio_min": min(ratios),
        "ratio_max": max(ratios),
        "ratio_q1": q[0],
        "ratio_q3": q[2],
    }


def compare_n(n, args, trees):
    """Interleaved timings of the two trees at grid size `n`: the rows and each tree's hello message."""
    workers, hellos = {}, {}
    try:
        # Both import jaxrod at once (a tree that fails to import fails here, before any compiling), then
        # compile one after the other: the current tree at the baseline's Δt (the same steps in both, and
        # no need of stable_dt in the current tree).
        for t in trees:
            workers[t] = Worker(t, trees[t], n, args)
        for t in trees:
            hellos[t] = workers[t].hello()
        ready_b = workers["baseline"].build()
        ready_c = workers["current"].build(ready_b["dts"])
        keys = ready_b["variants"]
        if ready_c["variants"] != keys:
            raise RuntimeError(f"the workers' variants differ: {keys} and {ready_c['variants']}")
        samples = {t: {k: [] for k in keys} for t in workers}
        for r in range(args.repeats):
            order = ("baseline", "current") if r % 2 == 0 else ("current", "baseline")
            for k in keys if r % 2 == 0 else reversed(keys):
                for t in order:
                    samples[t][k].append(workers[t].time(k))
    finally:
        for w in workers.values():
            w.close()
    rows = []
    for k in keys:
        b, c = samples["baseline"][k], samples["current"][k]
        ratios = [y / x for x, y in zip(b, c)]
        rows.append(
            {
                "variant": k,
                "baseline_step_s": statistics.median(b),
                "current_step_s": statistics.median(c),
                **spread(ratios),
                "ratios": ratios,
                "baseline_samples_s": b,
                "current_samples_s": c,
                "baseline_first_call_s": ready_b["first_call_s"][k],
                "current_first_call_s": ready_c["first_call_s"][k],
                "dt": ready_b["dts"].get(k),
            }
        )
    return rows, hellos


def compare(args):
    trees = {"baseline": args.baseline_tree.resolve(), "current": args.current_tree.resolve()}
    for t, d in trees.items():
        if not (d / "jaxrod" / "__init__.py").is_file():
            sys.exit(f"--{t}-tree {d}: no jaxrod/__init__.py there")
    if trees["baseline"] == trees["current"]:
        print(f"note: both trees are {trees['baseline']} (a check of the method: ratios ≈ 1)")
    info = {t: tree_info(d) for t, d in trees.items()}
    results = {}
    for n in args.n:
        try:
            rows, hellos = compare_n(n, args, trees)
        except RuntimeError as e:
            sys.exit(f"bench_scenes: {e}")
        results[str(n)] = rows
        for t, h in hellos.items():
            info[t].update(jaxrod_file=h["jaxrod_file"], jaxrod_version=h["jaxrod_version"], dtype=h["dtype"])
        print(
            f"n = {n}, {args.nodes} nodes, {args.steps} steps a call, {args.repeats} interleaved repeats: "
            "median per step; ratio current / baseline of each repeat: median [min – max] (IQR)"
        )
        print(
            f"  {'variant':32s} {'baseline':>11s} {'current':>11s}   ratio  [  min –   max]  (   q1 –    q3)"
        )
        for r in rows:
            print(
                f"  {r['variant']:32s} {r['baseline_step_s'] * 1e3:8.3f} ms"
                f" {r['current_step_s'] * 1e3:8.3f} ms"
                f"  {r['ratio']:6.3f}  [{r['ratio_min']:5.3f} – {r['ratio_max']:5.3f}]"
                f"  ({r['ratio_q1']:5.3f} – {r['ratio_q3']:5.3f})"
            )
    for t in trees:
        print(f"{t}: jaxrod from {info[t].get('jaxrod_file')} (commit {info[t]['commit']})")
    out = {
        "machine": machine_info(),
        "dtype": info["baseline"].get("dtype"),
        "dt": "each variant at 0.5 * jaxrod.stable_dt(scene) of the baseline tree; the same in both",
        "nodes": args.nodes,
        "steps_per_call": args.steps,
        "repeats": args.repeats,
        "method": "two persistent workers, one per tree, interleaved: each repeat, each variant, both "
        "trees, the order of the trees and of the variants reversed every other repeat; ratio = current / "
        "baseline of the same repeat",
        "trees": info,
        "results": results,
    }
    write_json(args.out or RESULTS / "bench_scenes_refactor.json", out)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[32, 64])
    p.add_argument("--nodes", type=int, default=200)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="result file (default scripts/results/bench_scenes.json, or bench_scenes_refactor.json "
        "with --baseline-tree)",
    )
    p.add_argument(
        "--baseline-tree",
        type=Path,
        metavar="DIR",
        help="compare against the jaxrod of this checkout (see the module docstring)",
    )
    p.add_argument(
        "--current-tree",
        type=Path,
        metavar="DIR",
        default=ROOT,
        help="with --baseline-tree: the checkout compared to it (default: this repository's root)",
    )
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        worker(args)
    elif args.baseline_tree is not None:
        compare(args)
    else:
        single(args)


if __name__ == "__main__":
    main()
