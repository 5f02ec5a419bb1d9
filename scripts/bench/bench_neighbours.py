"""Benchmark: the neighbour list of `jaxrod.Contact` reused over the steps of a run
(`Contact.refresh`, `jaxrod/loads/contact.py`) against the fresh search at every energy evaluation, and
against JAX MD's `partition.neighbor_list` (when the `jax_md` package imports with this JAX), in a Dry
run, float64.

Scenes: closed rings of M = 200 and 2 000 nodes (`jaxrod.ring`, twist 2, d = 1.5 Δs, k = 1, moduli
a = 1, a₃ = 100, `Dry()`), circular (`ring`: no pair in range, the ring before it writhes) and flattened
so that its two sides are 0.7 d apart (`squashed`: self-contact along the whole loop, which relaxes
and moves, so the list is rebuilt). Δt = ½ `jaxrod.stable_dt` of the scene with contact, for every
variant. Variants, each a jitted loop of `--steps` Midpoint steps (`jaxrod.integrate.engine.advance`):

* `plain`: the scene without `Contact`;
* `fresh`: `Contact(d)`, the default, in a run without a list: all pairs below 512 segments (the
  default keeps no list there), the candidate search at every evaluation above (the cell list from
  1 024), as a run did before lists;
* `list`: `Contact(d, method="cells")` with the run's neighbour list (the engine's caches; skin
  `SKIN` × d unless `--skins`), the number of builds over the loop recorded: from 512 segments on
  what the default does in a run;
* `jax_md`: JAX MD's cell-list neighbour list (`partition.neighbor_list`, format `Dense`, the same
  r + skin, the same rebuild rule `update` applies) on the segments' midpoints, reused the same way;
  the partners are the list's, filtered by the exclusion and the bounding-sphere test, so that the
  pair evaluation is the same (only when `jax_md` imports; otherwise the reason is recorded);
* `list_jax_md_width`: the own list with `capacity` = the width JAX MD allocated (1.25 × the initial
  occupancy, against the default 4 × the need): the same pair cost, so the lists themselves compare
  (below `CELLS_FROM` segments, where the own capacity counts partners, not a cell list's 27 cells).

JAX MD is not a dependency of jaxrod: run this script in an environment that has `jax-md` too, e.g.
`python3 -m venv /tmp/jaxmd && /tmp/jaxmd/bin/pip install jax==<this JAX> jaxlib==<this JAX> jax-md`
and jaxrod's own requirements, then `PYTHONPATH=. /tmp/jaxmd/bin/python scripts/bench/bench_neighbours.py`.

Timing: per variant the wall time of one call of the loop (blocked), repeats interleaved; the ratios
to `plain` are formed per repeat (paired, same run) and their median and range reported. The end
states of `fresh` and `list` must agree to round-off (recorded as `max_diff_list_vs_fresh`).
Writes `scripts/results/bench_neighbours.json`.

Usage: `python scripts/bench/bench_neighbours.py [--sizes 200 2000] [--shapes ring squashed]
[--steps 200] [--repeats 7] [--skins 0.5] [--lists-only] [--out PATH]` (`--lists-only`: `plain` and
`list` alone, for a scan of skins: `--skins 0.1 0.25 0.5 1 --lists-only`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

from bench_contact import make_rod  # noqa: E402  (the ring and the squashed ring, d = 1.5 Δs)
from benchmarking import interleave, machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.integrate import engine  # noqa: E402
from jaxrod.integrate.step import initial_state  # noqa: E402
from jaxrod.loads import contact  # noqa: E402
from jaxrod.loads.contact import SKIN, Contact  # noqa: E402

try:  # JAX MD, measured only where it imports with this JAX
    from jax_md import partition, space

    JAX_MD = None
except Exception as e:  # noqa: BLE001  (record why, whatever it is)
    partition = space = None
    JAX_MD = f"{type(e).__name__}: {e}"


class JaxMDContact(Contact):
    """`Contact` whose run-time list is JAX MD's neighbour list of the segments' midpoints (a benchmark
    variant, not part of jaxrod): `fn` the `partition.neighbor_list` function (cutoff r + the longest
    segment, `dr_threshold` the skin: JAX MD's list holds the midpoints within cutoff + skin and its
    `update` rebuilds when a midpoint has moved more than skin/2), `seed` the list `allocate` sized on
    the host; `refresh` keeps `(list, builds)`, `partners` reads its dense `idx` rows (each pair in both
    rows) filtered by the exclusion and the bounding-sphere test at r + skin, as `_search` does."""

    fn: object = eqx.field(static=True)
    seed: object
    shift: jax.Array

    def __init__(self, distance, stiffness=1.0, *, fn=None, seed=None, shift=None, **kw):
        super().__init__(distance, stiffness, **kw)
        self.fn, self.seed, self.shift = fn, seed, shift

    def _mid(self, rods):
        P0, P1, _ = contact._segments(rods, self._chosen(rods))
        return jax.lax.stop_gradient(0.5 * (P0 + P1)) + self.shift

    def refresh(self, rods, cache=None):
        mid = self._mid(rods)
        if cache is None:
            return self.fn.update(mid, self.seed), jnp.zeros((), jnp.int32)
        nbrs, builds = cache
        new = self.fn.update(mid, nbrs)
        rebuilt = jnp.any(new.reference_position != nbrs.reference_position)
        return new, builds + rebuilt.astype(jnp.int32)

    def partners(self, P0, P1, labels, r):
        if self.neighbours is None:
            return super().partners(P0, P1, labels, r)
        nbrs = self.neighbours[0]
        S = P0.shape[0]
        j = jnp.minimum(nbrs.idx, S - 1).astype(jnp.int32)
        i = jnp.arange(S, dtype=jnp.int32)[:, None]
        mid, half = contact._bounds(P0, P1)
        radius = r + self.list_skin(P0.dtype)
        near = contact._near(
            tuple(m[:, None] for m in mid), half[:, None], tuple(m[j] for m in mid), half[j], radius
        )
        keep = (nbrs.idx < S) & (j != i) & ~contact._excluded(labels, i, j, self.exclude) & near
        return eqx.error_if(j, nbrs.did_buffer_overflow, "JAX MD's neighbour list overflowed"), keep

    def with_cache(self, cache):
        if cache is None:
            return self
        return eqx.tree_at(lambda t: t.neighbours, self, cache, is_leaf=lambda x: x is None)


def jax_md_term(term: Contact, rod):
    """The `JaxMDContact` of the prepared `term`: JAX MD's dense neighbour list of the midpoints in free
    space, in a box that holds the scene with a margin (per axis, so that the cells of a flat ring are
    few), allocated on the host at the rod's midpoints."""
    P0, P1, _ = contact._segments((rod,), (0,))
    dtype = P0.dtype
    mid = np.asarray(0.5 * (P0 + P1))
    longest = float(jnp.max(jnp.linalg.norm(P1 - P0, axis=-1)))
    skin = float(term.list_skin(dtype))
    cutoff = float(term.cutoff(dtype)) + longest
    margin = 0.25 * (mid.max(0) - mid.min(0)).max() + 2 * (cutoff + skin)
    box = jnp.asarray(mid.max(0) - mid.min(0) + 2 * margin)
    shift = jnp.asarray(margin - mid.min(0))
    disp, _ = space.free()
    fn = partition.neighbor_list(
        disp, box, cutoff, dr_threshold=skin, capacity_multiplier=1.25,
        format=partition.NeighborListFormat.Dense,
    )  # fmt: skip
    seed = fn.allocate(jnp.asarray(mid) + shift)
    return JaxMDContact(
        term.distance, term.stiffness, exclude=term.exclude, capacity=term.capacity, skin=term.skin,
        fn=fn, seed=seed, shift=shift,
    )  # fmt: skip


def loop(stepper, scene, dt, steps, cached: bool):
    """A jitted loop of `steps` steps from the scene's initial state: with the engine's caches
    (`cached`, the run's neighbour list) or without (a fresh search at every evaluation)."""
    step = engine.advance(stepper, scene, dt)

    @jax.jit
    def run(rod):
        state = initial_state(eqx.tree_at(lambda s: s.rods, scene, (rod,)))
        if cached:
            sc = engine.start(stepper, scene, state, dt)
        else:
            sc = (state, stepper.init(scene, state, dt), jnp.zeros((), jnp.int32))
        sc = jax.lax.fori_loop(0, steps, lambda _, c: step(c), sc)
        caches = sc[0].caches
        if caches is None:
            return sc[0].rods[0].X, jnp.zeros((), jnp.int32)
        return sc[0].rods[0].X, caches[0][1] if isinstance(caches[0], tuple) else caches[0].builds

    return run


def bench(M, shape, steps, repeats, skin_frac, lists_only=False):
    rod, d = make_rod(M, shape)
    moduli = jaxrod.Moduli(1.0, 100.0)
    fluid = jaxrod.Dry()
    stepper = jaxrod.Midpoint()
    skin = skin_frac * d
    fresh = jaxrod.Scene(rod, moduli, fluid, terms=(Contact(d, 1.0, skin=skin),))
    with_contact = jaxrod.Scene(rod, moduli, fluid, terms=(Contact(d, 1.0, skin=skin, method="cells"),))
    scenes = {"plain": jaxrod.Scene(rod, moduli, fluid), "fresh": fresh, "list": with_contact}
    dt = 0.5 * float(jaxrod.stable_dt(with_contact))
    if lists_only:
        del scenes["fresh"]
    variants = {name: loop(stepper, sc, dt, steps, name != "fresh") for name, sc in scenes.items()}
    widths = {"list": with_contact.terms[0].capacity}
    if JAX_MD is None and not lists_only:
        jm = jax_md_term(with_contact.terms[0], rod)
        jm_scene = eqx.tree_at(lambda s: s.terms, with_contact, (jm,))
        variants["jax_md"] = loop(stepper, jm_scene, dt, steps, True)
        width = int(jm.seed.idx.shape[1])
        widths["jax_md"] = width
        if M < contact.CELLS_FROM:  # the cell list's capacity counts its 27 cells: not comparable
            # the own list at JAX MD's width (its allocation: 1.25 × the initial occupancy)
            terms = (Contact(d, 1.0, skin=skin, capacity=width, method="cells"),)
            narrow = jaxrod.Scene(rod, moduli, fluid, terms=terms)
            variants["list_jax_md_width"] = loop(stepper, narrow, dt, steps, True)
            widths["list_jax_md_width"] = width
    compile_s, outs = {}, {}
    for name, f in variants.items():
        t0 = time.perf_counter()
        outs[name] = jax.block_until_ready(f(rod))
        compile_s[name] = time.perf_counter() - t0
    ref = outs["list" if lists_only else "fresh"][0]
    diffs = {name: float(jnp.max(jnp.abs(o[0] - ref))) for name, o in outs.items() if name != "plain"}
    samples = interleave({name: (lambda f=f: f(rod)) for name, f in variants.items()}, repeats)
    ratios = {
        name: [t / p for t, p in zip(v, samples["plain"])] for name, v in samples.items() if name != "plain"
    }
    term = with_contact.terms[0]
    return {
        "M": M,
        "shape": shape,
        "steps": steps,
        "dt": dt,
        "skin_over_d": skin_frac,
        "capacity": term.capacity,
        "widths": widths,
        "exclude": term.exclude,
        "builds": {name: int(o[1]) for name, o in outs.items()},
        "moved_max": float(jnp.max(jnp.linalg.norm(ref - rod.X, axis=-1))),
        "compile_s": compile_s,
        "median_step_s": {name: statistics.median(v) / steps for name, v in samples.items()},
        "ratio_over_plain": {name: statistics.median(v) for name, v in ratios.items()},
        "ratio_range": {name: [min(v), max(v)] for name, v in ratios.items()},
        "max_diff_vs_fresh": diffs,
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2000])
    p.add_argument("--shapes", nargs="+", default=["ring", "squashed"], choices=["ring", "squashed"])
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--skins", type=float, nargs="+", default=[SKIN], help="skins, as fractions of d")
    p.add_argument("--lists-only", action="store_true", help="plain and list only (for a scan of skins)")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_neighbours.json")
    args = p.parse_args(argv)
    info = machine_info()
    print(f"# {info['cpu_model'] or info['machine']}, {info['nproc']} CPUs, jax {info['jax']}, float64")
    print(f"# jax_md: {'imported' if JAX_MD is None else 'not measured: ' + JAX_MD}")
    rows = []
    for skin in args.skins:
        for shape in args.shapes:
            for M in args.sizes:
                r = bench(M, shape, args.steps, args.repeats, skin, args.lists_only)
                rows.append(r)
                print(
                    f"{shape} M = {M}, skin {skin:g} d (widths {r['widths']}, builds {r['builds']}, "
                    f"moved {r['moved_max']:.3g}):"
                )
                for name, t in r["median_step_s"].items():
                    ratio = r["ratio_over_plain"].get(name)
                    lo_hi = r["ratio_range"].get(name)
                    extra = f"  ×{ratio:7.2f} [{lo_hi[0]:.2f}, {lo_hi[1]:.2f}]" if ratio else ""
                    print(
                        f"  {name:<12} {t * 1e6:10.1f} µs/step{extra}  compile {r['compile_s'][name]:.2f} s"
                    )
                print(f"  max |X − X_fresh|: {r['max_diff_vs_fresh']}")
    write_json(
        args.out,
        {
            "benchmark": "Dry Midpoint steps with Contact: neighbour list reused vs fresh search vs JAX MD",
            "dtype": "float64",
            "jax_md": "imported" if JAX_MD is None else f"not measured: {JAX_MD}",
            "timing": "wall time of one jitted loop of `steps` steps, repeats interleaved; ratios to plain "
            "per repeat (paired), median and range",
            "machine": info,
            "results": rows,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
