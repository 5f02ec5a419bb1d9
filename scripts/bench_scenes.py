"""Step cost of each scene variant, in one run: what each static switch saves.

Variants (ex4's twisted ring, 200 nodes, L = 10, μ = 0.01, ρ = 1, c = h): Navier–Stokes with and without
advection (unsteady Stokes) and with and without couple exchange; quasi-static Stokes with and without
couples; Dry. Each is a jitted `lax.scan` of `--steps` steps of `jaxrod.step.step`, timed after
compilation; the variants are interleaved repeat by repeat and the median per step is reported, with
the ratio to the full NS step of the same repeat (paired medians). Also times the bare fluid solve each
variant needs (one NS step; two Stokes solves) for reference. Writes `scripts/results/bench_scenes.json`.

Usage: `python scripts/bench_scenes.py [--n 32 64] [--steps 20] [--repeats 7]`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import presets  # noqa: E402
from jaxrod.scene import centered  # noqa: E402
from jaxrod.step import State, step  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def variants(n, nodes):
    g = jaxrod.Grid(n, 10.0)
    rod = centered(jaxrod.ring(nodes, 2.5, 5, perturbation=(2, 0.01)), 10.0)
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
    @eqx.filter_jit
    def run(scene, state):
        return jax.lax.fori_loop(0, steps, lambda i, s: step(scene, s, dt), state)

    return lambda: run(scene, State(scene.rod, scene.u))


def bench(n, nodes, steps, repeats):
    g, rod, scenes = variants(n, nodes)
    # Each variant at half its estimated stability limit (the cost of a step does not depend on Δt, but
    # a blown-up state would time NaN arithmetic).
    fns = {k: runner(sc, steps, 0.5 * jaxrod.stable_dt(sc)) for k, sc in scenes.items()}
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
    compile_s = {}
    for k, f in fns.items():
        t0 = time.perf_counter()
        jax.block_until_ready(f())
        compile_s[k] = time.perf_counter() - t0
    samples = {k: [] for k in fns}
    keys = list(fns)
    for r in range(repeats):
        for k in keys if r % 2 == 0 else reversed(keys):
            t0 = time.perf_counter()
            jax.block_until_ready(fns[k]())
            samples[k].append((time.perf_counter() - t0) / steps)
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
    cfg = presets.config(preset)
    scene, dt, k = presets.build(cfg), cfg["dt"], cfg["save_every"]
    run = lambda: jaxrod.simulate(scene, k * dt, dt, save_every=k, progress=False)
    t0 = time.perf_counter()
    run()
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    run()
    return first - (time.perf_counter() - t0)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[32, 64])
    p.add_argument("--nodes", type=int, default=200)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_scenes.json")
    args = p.parse_args()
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
    write_json(args.out, out)


if __name__ == "__main__":
    main()
