"""Benchmark and measurements of the contact pair energy (`jaxrod/loads/contact.py`, The energy): the
barrier integrated along both segments (Gauss–Legendre points, `quadrature` per segment) against the
segment-distance energy of before, k Σ φ(Δ_ab).

Parts (`--parts`, default all):

* `timing`: the contact gradient (`jax.grad` of `Contact.energy` in the rod, jitted) before and after, on
  the rings of `scripts/bench/bench_contact.py` (M = 200 and 2 000 triads, d = 1.5 Δs, `"squashed"`:
  self-contact all along), with all pairs and with the cell list. Kernels: `old` (the segment distance,
  plain AD: reverse mode scatters the partners' cotangents), `new-plain` (the quadrature energy, plain
  AD, `plain_pair_sum`), `new` (the library: the quadrature energy with the row-gradient rule, no
  scatter), paired and interleaved in one process; the medians of R repeats and the ratios to `old`
  with their spread (min–max over the repeats of the per-repeat ratio).
* `corrugation`: (max − min)/mean of the energy of one segment against a straight strand sliding past
  it over one spacing, parallel and crossing, at gaps 0.5, 0.8, 0.95 d and Δs/d = 0.25 … 2, for the old
  energy and Q = 1 … 4 points: the choice of the default `quadrature`.
* `distance`: the effective contact distance: the separation at which two parallel strands (a force
  per length f) and two crossing strands (a force F) pressed together settle, old against new, at the
  loads at which the old energy settles at 0.9 d and at 0.7 d (the energy averaged over the sliding).

Writes `scripts/results/bench_contact_pairs.json`.

Usage: `python scripts/bench/bench_contact_pairs.py [--parts timing corrugation distance]
[--sizes 200 2000] [--repeats 7] [--out PATH]`.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from benchmarking import machine_info, per_call_time, time_repeat, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.loads import contact  # noqa: E402
from jaxrod.loads.contact import Contact  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MIN_REPEAT_S = 0.05


def old_pair_sum(P0, P1, j, keep, d, b, r):
    """The energy of before (issue 31): ½ Σ rows φ(Δ_ab), Δ the segment–segment distance, plain AD."""
    A0, A1 = P0.T, P1.T
    delta = contact._distance(tuple(A0[:, :, None]), tuple(A1[:, :, None]), tuple(A0[:, j]), tuple(A1[:, j]))
    phi = (jax.nn.softplus(b * (d - delta)) / b) ** 2
    return 0.5 * jnp.sum(jnp.where(keep & (delta < r), phi, 0))


def contact_energy(term, rods, pair_sum):
    """`Contact.energy` with the pair sum replaced (the lists, parameters and segments as the library's)."""
    P0, P1, labels = contact._segments(rods, term._chosen(rods))
    dtype = P0.dtype
    d, k, b = (jnp.asarray(v, dtype) for v in (term.distance, term.stiffness, term.beta()))
    r = term.cutoff(dtype).astype(dtype)
    j, keep = term.partners(P0, P1, labels, r)
    return k * pair_sum(P0, P1, j, keep, d, b, r)


def squashed(M):
    """The self-contact ring of `bench_contact.py` ("squashed"): sides 0.7 d apart, d = 1.5 Δs."""
    rod = jaxrod.ring(M, 1.0, 2)
    d = 1.5 * float(rod.ds)
    X = np.array(rod.X)
    X[:, 1] *= 0.35 * d
    return jaxrod.Rod(X, rod.D, rod.ds, closed=True), d


def part_timing(sizes, repeats):
    out = {}
    for M in sizes:
        rod, d = squashed(M)
        for method in ("all_pairs", "cells"):
            term = Contact(d, 1.0, method=method).prepare((rod,))
            sums = {
                "old": old_pair_sum,
                "new-plain": lambda *a, q=term.quadrature: contact.plain_pair_sum(*a, q),
                "new": lambda *a, q=term.quadrature: contact.symmetric_pair_sum(*a, q),
            }
            kernels = {
                name: jax.jit(
                    jax.grad(
                        lambda X, f=f, term=term: contact_energy(
                            term, (eqx.tree_at(lambda r: r.X, rod, X),), f
                        )
                    )
                )
                for name, f in sums.items()
            }
            n = {}
            for name, kern in kernels.items():
                jax.block_until_ready(kern(rod.X))
                n[name] = max(1, round(MIN_REPEAT_S / per_call_time(kern, (rod.X,), MIN_REPEAT_S / 4, 1)))
            times = {name: [] for name in kernels}
            for _ in range(repeats):
                for name, kern in kernels.items():  # interleaved: one repeat of each in turn
                    times[name].append(time_repeat(kern, (rod.X,), n[name]) / n[name])
            row = {name: statistics.median(t) * 1e3 for name, t in times.items()}
            ratios = {
                name: sorted(a / b for a, b in zip(times[name], times["old"]))
                for name in kernels
                if name != "old"
            }
            out[f"{M}/{method}"] = {
                "ms": row,
                "ratio_to_old": {k: statistics.median(v) for k, v in ratios.items()},
                "ratio_spread": {k: [v[0], v[-1]] for k, v in ratios.items()},
            }
            print(M, method, {k: f"{v:.3f} ms" for k, v in row.items()}, out[f"{M}/{method}"]["ratio_spread"])
    return out


def _strand_pair(h, ds, u, d, cross, n):
    """The central segment of strand A (along x, at the origin) and 2n + 1 segments of strand B (along x
    at y = h, or along y at z = h when `cross`), B shifted by u along itself."""
    k = np.arange(-n, n + 1)
    A0 = np.broadcast_to(np.array([-ds / 2, 0.0, 0.0]), (len(k), 3))
    A1 = np.broadcast_to(np.array([ds / 2, 0.0, 0.0]), (len(k), 3))
    along = np.array([0.0, 1.0, 0.0]) if cross else np.array([1.0, 0.0, 0.0])
    off = np.array([0.0, 0.0, 1.0]) if cross else np.array([0.0, 1.0, 0.0])
    B0 = (k * ds + u)[:, None] * along - ds / 2 * along
    return A0, A1, B0, B0 + ds * along, off


def _segment_energy(A0, A1, B0, B1, d, b, r, quadrature):
    c = [tuple(jnp.asarray(P[..., i]) for i in range(3)) for P in (A0, A1, B0, B1)]
    if quadrature == 0:  # the old energy
        delta = contact._distance(*c)
        return jnp.sum(jnp.where(delta < r, (jax.nn.softplus(b * (d - delta)) / b) ** 2, 0))
    return jnp.sum(contact.pair_energy(*c, d, b, r, quadrature))


def part_corrugation():
    d, b = 1.0, contact.SHARPNESS
    r = float(Contact(d).cutoff())
    out = {}
    for cross in (False, True):
        for h in (0.5, 0.8, 0.95):
            for ds in (0.25, 0.5, 1.0, 2.0):
                n = int(np.ceil(3 * r / ds)) + 2
                row = {}
                for q in (0, 1, 2, 3, 4):
                    e = []
                    for u in np.linspace(0, ds, 41)[:-1]:
                        A0, A1, B0, B1, off = _strand_pair(0.0, ds, u, d, cross, n)
                        e.append(float(_segment_energy(A0, A1, B0 + h * off, B1 + h * off, d, b, r, q)))
                    e = np.asarray(e)
                    row["old" if q == 0 else f"Q={q}"] = float((e.max() - e.min()) / e.mean())
                key = f"{'crossing' if cross else 'parallel'}/h={h}d/ds={ds}d"
                out[key] = row
                print(key, {k: f"{v:.2e}" for k, v in row.items()})
    return out


def part_distance():
    """Force–separation laws, averaged over the sliding: parallel, −d(E/L)/dh, E/L the energy of one
    segment of A against strand B per length Δs; crossing, −dE/dh of two long crossing strands (every
    segment of each within range), averaged over shifts of both along themselves."""
    d, b = 1.0, contact.SHARPNESS
    r = float(Contact(d).cutoff())
    q = contact.QUADRATURE
    out = {}
    for ds in (0.25, 0.5, 1.0):
        n = int(np.ceil(r / ds)) + 2
        shifts = np.linspace(0, ds, 9)[:-1]
        for cross in (False, True):
            A0, A1, B0, B1 = [], [], [], []
            for u in shifts:
                a0, a1, b0, b1, off = _strand_pair(0.0, ds, u, d, cross, n)
                if not cross:
                    A0, A1, B0, B1 = A0 + [a0], A1 + [a1], B0 + [b0], B1 + [b1]
                    continue
                for v in shifts:  # every segment of A, shifted by v, against every one of B
                    s = (np.arange(-n, n + 1) * ds + v)[:, None, None] * np.array([1.0, 0.0, 0.0])
                    A0.append((a0[None] + s).reshape(-1, 3))
                    A1.append((a1[None] + s).reshape(-1, 3))
                    B0.append(
                        np.broadcast_to(b0[:, None], (len(b0), len(s), 3)).transpose(1, 0, 2).reshape(-1, 3)
                    )
                    B1.append(
                        np.broadcast_to(b1[:, None], (len(b1), len(s), 3)).transpose(1, 0, 2).reshape(-1, 3)
                    )
            A0, A1, B0, B1 = (np.concatenate(x) for x in (A0, A1, B0, B1))
            per = len(shifts) * (len(shifts) if cross else ds)  # average over shifts (per length, parallel)

            def energy(h, quad, A0=A0, A1=A1, B0=B0, B1=B1, off=off, per=per):
                return _segment_energy(A0, A1, B0 + h * off, B1 + h * off, d, b, r, quad) / per

            force = {quad: jax.jit(jax.grad(lambda h, quad=quad: -energy(h, quad))) for quad in (0, q)}

            def settle(load, quad):
                lo, hi = 0.5 * d, r  # the force decreases with h over this range
                for _ in range(50):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if float(force[quad](mid)) > load else (lo, mid)
                return 0.5 * (lo + hi)

            name = f"{'crossing' if cross else 'parallel'}/ds={ds}d"
            grid = np.linspace(0.02, 1.0, 50) * d
            strength = {quad: max(float(force[quad](h)) for h in grid) for quad in (0, q)}
            out[f"{name}/largest force over k"] = {"old": strength[0], "new": strength[q]}
            print(name, "largest force / k", out[f"{name}/largest force over k"])
            for h_old in (0.9, 0.7):
                load = float(force[0](h_old * d))
                key = f"{name}/old settles at {h_old}d"
                h_new = (
                    settle(load, q) / d if load < strength[q] else None
                )  # None: no balance, pushed through
                out[key] = {"load_over_k": load, "h_old": h_old, "h_new": h_new}
                print(key, out[key])
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", nargs="+", default=["timing", "corrugation", "distance"])
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2000])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_contact_pairs.json")
    a = p.parse_args()
    res = {"machine": machine_info(), "quadrature": contact.QUADRATURE}
    if "timing" in a.parts:
        res["timing"] = part_timing(a.sizes, a.repeats)
    if "corrugation" in a.parts:
        res["corrugation"] = part_corrugation()
    if "distance" in a.parts:
        res["distance"] = part_distance()
    write_json(a.out, res)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
