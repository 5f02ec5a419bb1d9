"""Benchmark: the cost of the `Contact` term (`jaxrod/loads/contact.py`) on top of the elastic energy
gradient (`jaxrod.energy_gradient`, eq. 70), jitted, float64.

Closed rings of M = 200 and 2 000 triads (`jaxrod.ring`), d = 1.5 Δs, circular (no contact: the cost of
the search) and flattened into a long loop whose two sides are 0.7 d apart (self-contact along the whole
loop, `make_rod`). Kernels:

* `elastic`: `jaxrod.energy_gradient(rod, moduli)`;
* `elastic+all_pairs`, `elastic+cells`: the same plus `jax.grad` of `Contact.energy` with respect to the
  rod (X and D), with the search forced to one method.

Timing as in `scripts/bench/bench_rod_loads.py`: compile = first call (trace + compile + run); run time = the
median over R repeats of N back-to-back calls (a repeat lasts ≥ ~50 ms), the kernels interleaved.
Writes `scripts/results/bench_contact.json`.

Usage: `python scripts/bench/bench_contact.py [--sizes 200 2000] [--repeats 7] [--shapes ring squashed]
[--out PATH]`.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

from benchmarking import machine_info, per_call_time, time_repeat, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.loads.contact import ALL_PAIRS_UP_TO, Contact  # noqa: E402

MIN_REPEAT_S = 0.05


def make_rod(M, shape):
    """A ring of M triads (twist 2), d = 1.5 Δs: circular (`"ring"`: no pair in contact, the cost of the
    search and of the pairs within the cutoff), or flattened in y so that its two sides are 0.7 d apart
    (`"squashed"`: self-contact all along; its two ends crowd ~M/12 segments into a few cells, the
    worst case of the cell list)."""
    rod = jaxrod.ring(M, 1.0, 2)
    d = 1.5 * float(rod.ds)
    if shape == "ring":
        return rod, d
    X = np.array(rod.X)
    X[:, 1] *= 0.35 * d  # the sides at y = ±0.35 d
    return jaxrod.Rod(X, rod.D, rod.ds, closed=True), d


def make_kernels(rod, d, moduli):
    def elastic(rod):
        return jaxrod.energy_gradient(rod, moduli)

    kernels = {"elastic": jax.jit(elastic)}
    terms = {}
    for method in ("all_pairs", "cells"):
        term = Contact(d, 1.0, method=method).prepare((rod,))
        terms[method] = term

        def with_contact(rod, term=term):
            gX, torque = elastic(rod)
            g = jax.grad(lambda r: term.energy((r,), 0.0))(rod)
            # The same (δX, δΩ) coordinates as energy_gradient: torque Σᵢ Dⁱ × ∂E/∂Dⁱ (zero for contact).
            return gX + g.X, torque + jnp.sum(jnp.cross(rod.D, g.D), axis=-2)

        kernels[f"elastic+{method}"] = jax.jit(with_contact)
    return kernels, terms


def bench_size(M, repeats, shape):
    rod, d = make_rod(M, shape)
    kernels, terms = make_kernels(rod, d, jaxrod.Moduli(1.0, 100.0))
    compile_s, outs = {}, {}
    for name, k in kernels.items():
        t0 = time.perf_counter()
        outs[name] = jax.block_until_ready(k(rod))
        compile_s[name] = time.perf_counter() - t0
    # The two searches must give the same gradient (else comparing their times is meaningless).
    a, c = outs["elastic+all_pairs"][0], outs["elastic+cells"][0]
    agree = float(jnp.abs(a - c).max() / jnp.abs(a).max())
    per_call = {name: per_call_time(k, (rod,), MIN_REPEAT_S, 2) for name, k in kernels.items()}
    n_inner = {name: max(1, math.ceil(1.5 * MIN_REPEAT_S / t)) for name, t in per_call.items()}
    samples = {name: [] for name in kernels}
    order = list(kernels)
    for r in range(repeats):
        for name in order if r % 2 == 0 else order[::-1]:
            samples[name].append(time_repeat(kernels[name], (rod,), n_inner[name]) / n_inner[name])
    med = {name: statistics.median(v) for name, v in samples.items()}
    return {
        "M": M,
        "shape": shape,
        "distance_over_ds": 1.5,
        "exclude": terms["cells"].exclude,
        "capacity": terms["cells"].capacity,
        "auto_method": "all_pairs" if M < ALL_PAIRS_UP_TO else "cells",
        "contact_energy": float(terms["cells"].energy((rod,), 0.0)),
        "inner_calls": n_inner,
        "repeats": repeats,
        "compile_s": compile_s,
        "median_s": med,
        "min_s": {name: min(v) for name, v in samples.items()},
        "ratio_over_elastic": {name: med[name] / med["elastic"] for name in kernels},
        "max_rel_diff_all_pairs_vs_cells": agree,
    }


def fmt_t(s):
    return f"{s * 1e6:9.1f} µs" if s < 1e-3 else f"{s * 1e3:9.3f} ms"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2000])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--shapes", nargs="+", default=["ring", "squashed"], choices=["ring", "squashed"])
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_contact.json")
    args = p.parse_args(argv)
    info = machine_info()
    print(f"# {info['cpu_model'] or info['machine']}, {info['nproc']} CPUs, jax {info['jax']}, float64")
    rows = [bench_size(M, args.repeats, shape) for shape in args.shapes for M in args.sizes]
    for r in rows:
        print(
            f"{r['shape']} M = {r['M']} (exclude {r['exclude']}, capacity {r['capacity']}, "
            f"auto: {r['auto_method']}):"
        )
        for name, t in r["median_s"].items():
            print(
                f"  {name:<18} {fmt_t(t)}  ×{r['ratio_over_elastic'][name]:6.2f}   "
                f"compile {r['compile_s'][name]:.2f} s"
            )
        print(f"  all_pairs vs cells: max rel diff {r['max_rel_diff_all_pairs_vs_cells']:.1e}")
    write_json(
        args.out,
        {
            "benchmark": "jaxrod.energy_gradient with and without jax.grad of Contact.energy",
            "dtype": "float64",
            "rod": "closed ring, twist 2, d = 1.5 ds; circular ('ring') or flattened to self-contact, sides "
            "0.7 d apart ('squashed')",
            "timing": (
                "median over repeats of (wall time of inner_calls back-to-back jitted calls, blocked at the "
                "end) / inner_calls; kernels interleaved; compile = first call incl. run"
            ),
            "machine": info,
            "results": rows,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
