"""Step cost of the energy terms and of several rods, against the same step without them, in one run.

ex4's twisted ring (L = 10, μ = 0.01, a = 0.3, a₃ = 0.2, b = 54, R = 2.5, twist 5) in Stokes on an n³ grid
(c = h) and in Dry, at 200 nodes; in Dry also at 2 000 nodes. Variants:

* `none`: the scene of eq. (70) alone (the baseline of each group);
* `tether+motor`: a point `Tether` and a `Motor` on triad 0;
* `body force`: `BodyForce`;
* `contact`: `Contact(d, k = 10)` with d = 7.6 Δs (0.6 at 200 nodes: about 2h at n = 32; the search chosen
  by `method="auto"`: all pairs at 200 nodes, the cell list at 2 000), the ring circular (no pair within
  range: the cost of the search and of the pairs near the cutoff);
* `two rods`: the ring and a second ring of the same size beside it, without terms (the step of 2 × the
  nodes in one field).

Each variant is a jitted `lax.fori_loop` of `--steps` steps of `jaxrod.step`, timed after compilation;
variants are interleaved repeat by repeat, and the ratio to `none` of the same repeat is reported
(median, min–max). Writes `scripts/results/bench_terms.json`.

Usage: `python scripts/bench/bench_terms.py [--n 32] [--steps 20] [--repeats 9]`.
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

ROOT = Path(__file__).resolve().parents[2]

from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.integrate.step import initial_state  # noqa: E402

L = 10.0
EX4 = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)


def scenes(fluid, nodes):
    rod = jaxrod.scene.centered(jaxrod.ring(nodes, 2.5, 5, perturbation=(2, 0.01)), L)
    other = jaxrod.Rod(rod.X + jnp.asarray([0.0, 0.0, 1.5]), rod.D, rod.ds)
    tether = jaxrod.Tether((0,), rod_at=rod, stiffness=10.0)
    out = {
        "none": jaxrod.Scene(rod, EX4, fluid),
        "tether+motor": jaxrod.Scene(rod, EX4, fluid, terms=(tether, jaxrod.Motor(0, 1.0, 5.0, rod_at=rod))),
        "body force": jaxrod.Scene(rod, EX4, fluid, terms=(jaxrod.BodyForce([0.0, 0.0, -0.1]),)),
        "contact": jaxrod.Scene(rod, EX4, fluid, terms=(jaxrod.Contact(0.6 * 200 / nodes, 10.0),)),
        "two rods": jaxrod.Scene((rod, other), EX4, fluid),
    }
    return out


def runner(scene, steps, dt):
    @eqx.filter_jit
    def run(scene, state):
        return jax.lax.fori_loop(0, steps, lambda i, s: jaxrod.step(scene, s, dt), state)

    return run


def bench_group(name, fluid, nodes, steps, repeats):
    sc = scenes(fluid, nodes)
    dt = 0.5 * jaxrod.stable_dt(sc["none"])
    runs, compile_s = {}, {}
    for k, s in sc.items():
        f = runner(s, steps, dt)
        st = initial_state(s)
        t0 = time.perf_counter()
        jax.block_until_ready(f(s, st))
        compile_s[k] = time.perf_counter() - t0
        runs[k] = (f, s, st)
    times = {k: [] for k in sc}
    for r in range(repeats):
        order = list(sc) if r % 2 == 0 else list(reversed(sc))
        for k in order:
            f, s, st = runs[k]
            t0 = time.perf_counter()
            jax.block_until_ready(f(s, st))
            times[k].append((time.perf_counter() - t0) / steps)
    out = {}
    for k in sc:
        ratios = [a / b for a, b in zip(times[k], times["none"])]
        out[k] = {
            "step_s": statistics.median(times[k]),
            "ratio_to_none": statistics.median(ratios),
            "ratio_min": min(ratios),
            "ratio_max": max(ratios),
            "compile_s": compile_s[k],
        }
        print(
            f"{name:>22} {k:>14}: {1e3 * out[k]['step_s']:8.3f} ms/step  ×{out[k]['ratio_to_none']:.2f} "
            f"[{min(ratios):.2f}–{max(ratios):.2f}]  compile {compile_s[k]:.1f} s",
            flush=True,
        )
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=32)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeats", type=int, default=9)
    args = p.parse_args()
    result = {"machine": machine_info(), "args": vars(args), "groups": {}}
    groups = (
        (f"stokes n={args.n}, 200 nodes", jaxrod.Stokes(jaxrod.Grid(args.n, L), 0.01), 200),
        ("dry, 200 nodes", jaxrod.Dry(), 200),
        ("dry, 2000 nodes", jaxrod.Dry(), 2000),
    )
    for name, fluid, nodes in groups:
        result["groups"][name] = bench_group(name, fluid, nodes, args.steps, args.repeats)
    write_json(ROOT / "scripts" / "results" / "bench_terms.json", result)


if __name__ == "__main__":
    main()
