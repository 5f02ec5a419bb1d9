"""Benchmark: the cost of the `Contact` term (`jaxrod/loads/contact.py`), in one process, float64: the
contact table of issue 31 (the Dry step with `Contact` ÷ the same step without), the same through the
driver `jaxrod.solve`, the contact gradient against the elastic gradient, and a long local-drag run.

**Scenes.** ex4's moduli (`Moduli([0.3, 0.3, 0.2], 54)`), `Dry(1, 1)`, `Contact(d, k = 10)` with its
defaults (`method="auto"`, `exclude` and `capacity` from `prepare`), a 12-turn ring of radius 2.5
(`jaxrod.ring(M, 2.5, 12, perturbation=(2, 0.01))`, Michell's threshold is 2.6 turns for these moduli):

* `ring`, the ring before it writhes (circular): d = 0.3 at M = 200, scaled with Δs at other M
  (d = 0.3 · 200/M, i.e. d = 3.82 Δs; `exclude` = 8): no pair within the range r ≈ 1.75 d (checked and
  recorded: `pairs_in_range` 0);
* `writhed`, the ring in self-contact: the 192-node ring run in `Dry` by `writhed_base` (without
  contact to t = 27, while no pair is within range, so the contact run is the same to round-off; then
  with `Contact(0.3, 10)` to t = 30, explicit midpoint at ½ `jaxrod.stable_dt`, ~4 min on 2 loaded CPUs),
  cached in `scripts/results/bench_contact_writhed.npz` (`--make-writhed` redoes it), resampled to M
  nodes (`resample`: periodic trigonometric interpolation of the centerline, the triads' D³ on the new
  chords and D¹ interpolated and made orthonormal to it); d = 0.3 at every M: the same rod, so at
  2 000 nodes d = 38 Δs and each segment has ~10× the partners of the 200-node one (`pairs_in_range`
  in the JSON).

**Tables** (`--tables`, default all but `long`; a run of some tables, or of some scenes, sizes or shapes,
keeps the other rows in the JSON, each with its own load figures):

1. `steps`: a jitted `lax.fori_loop` of N steps of `jaxrod.step` (the explicit midpoint rule, the
   default stepper; N a traced argument, one compile per scene), the scene with `Contact` against the
   same scene without, both at the same Δt = ½ `stable_dt` of the contact scene and the same N; N is
   chosen so that the loop without contact lasts ≥ `--min-s` unless the loop with contact would then
   last more than `--max-s`. Each repeat times both (order alternating); the ratio is taken within the
   repeat: median, min–max and quartiles over `--repeats`. This is the measurement of the issue's 42×
   (a jitted loop of Dry steps).
2. `solve`: the same pairs through the driver, `jaxrod.solve(scene, N Δt, Δt, save_every=N)` after a
   first (compiling) call, interleaved and paired as above (N from the driver's own cost: a plain call
   ≥ 4 `--min-s`, a contact call ≤ `--max-s`, at least the loop's N): a neighbour list that persists
   over the steps lives only inside the drivers' loops, so this table shows it where `steps` cannot.
   `marginal`: the cost of one more step, from calls of N and 2N steps ((T_c(2N) − T_c(N)) ÷ (T_p(2N) −
   T_p(N)) within each repeat), without what a run pays once (its start and the list's first build).
3. `gradient` (JSON key `results`, the table before issue 31, kept): `jaxrod.energy_gradient(rod,
   moduli)` (`elastic`) against it plus `jax.grad` of `Contact.energy` with respect to the rod (X and D)
   with the search forced to `all_pairs` or `cells`, on circular rings of 200 and 2 000 triads with
   d = 1.5 Δs (`ring`), the same ring flattened so that its two sides are 0.7 d apart (`squashed`:
   self-contact all along; issue 31's ×1 264 is its 2 000-node `elastic+cells` row) and the writhed
   ring (`writhed`, d = 0.3). Compile = first call (trace + compile + run); run time = the median over
   the repeats of R back-to-back calls (a repeat lasts ≥ ~50 ms), the kernels interleaved.
4. `long` (only when asked): the 12-turn 192-node ring (d = 0.3) from t = 0 in local drag,
   `jaxrod.solve` with contact to `--long-t1` and without to `--long-t1-plain`, wall time of one call
   each (compile included, as a user meets it); and, as a proxy of the contact phase, `--long-t1`
   from the writhed state with and without contact. Issue 31: 382 s to t = 60 with contact, 17 s to
   t = 100 without (their Δt and stepper are not recorded). The defaults (t = 0.05, 2 × 10³ steps) are a
   proxy that fits in a 3-minute run on the quiet VM; the full figure is `--tables long --long-t1 60
   --long-t1-plain 100` (2.5 × 10⁶ steps with contact: hours with the Dry step with contact of
   milliseconds before issue 31, minutes once it is within a few times the plain step).

Every figure is recorded with the load average before and after its table (`os.getloadavg`). Writes
`scripts/results/bench_contact.json`.

Usage (each < 3 min on 2 loaded CPUs unless said):

    python scripts/bench/bench_contact.py                          # steps, solve, gradient
    python scripts/bench/bench_contact.py --tables steps solve     # the contact table only
    python scripts/bench/bench_contact.py --tables long            # the long-run proxy (t = 0.05)
    python scripts/bench/bench_contact.py --nodes 200 --repeats 5  # one size, fewer repeats

Options: `--nodes 200 2000`, `--scenes ring writhed`, `--repeats 7`, `--min-s 0.05`, `--max-s 2`,
`--sizes 200 2000` and `--shapes ring squashed writhed` (gradient table), `--long-t1 0.05`,
`--long-t1-plain 0.05`, `--make-writhed`, `--out PATH`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

from benchmarking import interleave, machine_info, per_call_time, time_repeat, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.integrate.step import initial_state  # noqa: E402
from jaxrod.loads import contact as contact_module  # noqa: E402
from jaxrod.loads.contact import Contact  # noqa: E402

MIN_REPEAT_S = 0.05
# The size from which method="auto" searches (issue 31 may change or drop it: then not recorded).
ALL_PAIRS_UP_TO = getattr(contact_module, "ALL_PAIRS_UP_TO", None)
RESULTS = ROOT / "scripts" / "results"
WRITHED = RESULTS / "bench_contact_writhed.npz"

EX4 = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)
RADIUS, TWIST, PERTURBATION = 2.5, 12, (2, 0.01)
D_RING_200 = 0.3  # the ring's contact distance at 200 nodes (scaled with Δs at other sizes)
D_WRITHED = 0.3  # the writhed rod's contact distance (the same rod at every size)
STIFFNESS = 10.0
BASE_NODES = 192  # the writhed ring is generated at this size (issue 31's 12-turn ring)
T_APART, T_WRITHED = 27.0, 30.0  # writhed_base: no pair in range until T_APART, contact to T_WRITHED


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


# --------------------------------------------------------------------------------------------------
# Scenes
# --------------------------------------------------------------------------------------------------


def twelve_turn_ring(M):
    return jaxrod.ring(M, RADIUS, TWIST, perturbation=PERTURBATION)


def contact_scene(rod, d):
    return jaxrod.Scene(rod, EX4, jaxrod.Dry(1.0, 1.0), terms=(Contact(d, STIFFNESS),))


def plain_scene(rod):
    return jaxrod.Scene(rod, EX4, jaxrod.Dry(1.0, 1.0))


def _solve_to(scene, t1, dt_max):
    """`jaxrod.solve` to t1 with the largest Δt ≤ dt_max that divides t1; the final rod."""
    steps = math.ceil(t1 / dt_max)
    tr = jaxrod.solve(scene, t1, t1 / steps, save_every=steps)
    return tr.rod(-1), steps


def writhed_base(path=WRITHED):
    """The 12-turn ring of `BASE_NODES` nodes after it writhes into self-contact, in `Dry(1, 1)` with
    `Contact(0.3, 10)`: explicit midpoint at ½ `stable_dt`, without contact to `T_APART` (no pair
    within the range, checked, so the run is that with contact to round-off), then with it to
    `T_WRITHED`. Written to `path` (npz: X, D, ds and how it was made)."""
    rod = twelve_turn_ring(BASE_NODES)
    t0 = time.perf_counter()
    apart, steps0 = _solve_to(plain_scene(rod), T_APART, 0.5 * jaxrod.stable_dt(plain_scene(rod)))
    info0 = pairs_in_range(apart, contact_scene(apart, D_WRITHED).terms[0])
    if info0["pairs_in_range"]:
        raise RuntimeError(f"writhed_base: pairs within range at t = {T_APART}: {info0}")
    scene = contact_scene(apart, D_WRITHED)
    writhed, steps1 = _solve_to(scene, T_WRITHED - T_APART, 0.5 * jaxrod.stable_dt(scene))
    info = pairs_in_range(writhed, contact_scene(writhed, D_WRITHED).terms[0])
    seconds = time.perf_counter() - t0
    made = {
        "nodes": BASE_NODES,
        "radius": RADIUS,
        "twist": TWIST,
        "perturbation": list(PERTURBATION),
        "distance": D_WRITHED,
        "stiffness": STIFFNESS,
        "t_apart": T_APART,
        "t": T_WRITHED,
        "steps": [steps0, steps1],
        "seconds": seconds,
        "writhe": float(jaxrod.topology.writhe(writhed.X)),
        "Lk": float(jaxrod.topology.rod_linking_number(writhed)),
        "at_t_apart": info0,
        "at_t": info,
    }
    np.savez(
        path, X=np.asarray(writhed.X), D=np.asarray(writhed.D), ds=float(writhed.ds), made=json.dumps(made)
    )
    print(f"wrote {path}: {made}", flush=True)
    return writhed


def _trig_interp(f, M_new, offset):
    """Periodic trigonometric interpolation of samples f `(M, ...)` at θ_k = 2π(k + offset)/M onto
    θ_j = 2π(j + offset)/M_new (the same offset in each grid's own spacing)."""
    M = f.shape[0]
    c = np.fft.fft(f, axis=0) / M
    m = np.fft.fftfreq(M, 1.0 / M)
    if M % 2 == 0:  # split the Nyquist mode evenly between ±M/2 so that the interpolant is real
        c = np.concatenate([c, c[M // 2 : M // 2 + 1] / 2], axis=0)
        c[M // 2] /= 2
        m = np.concatenate([m, [M // 2]])
        m[M // 2] = -M // 2
    theta = 2 * np.pi * (np.arange(M_new) + offset) / M_new - 2 * np.pi * offset / M
    E = np.exp(1j * np.outer(theta, m))
    return np.real(np.tensordot(E, c, axes=(1, 0)))


def resample(rod, M_new):
    """The closed rod resampled to `M_new` triads: the centerline (points at s_k + Δs/2) by periodic
    trigonometric interpolation; each triad's D³ along the new chord X[k] − X[k−1], D¹ the interpolated
    D¹ made orthogonal to it and unit, D² = D³ × D¹; Δs scaled by M/M_new."""
    M = rod.D.shape[0]
    if M_new == M:
        return rod
    X = _trig_interp(np.asarray(rod.X), M_new, 0.5)
    D1 = _trig_interp(np.asarray(rod.D[:, 0]), M_new, 0.0)
    t = X - np.roll(X, 1, axis=0)
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    D1 -= np.sum(D1 * t, -1, keepdims=True) * t
    D1 /= np.linalg.norm(D1, axis=-1, keepdims=True)
    D = np.stack([D1, np.cross(t, D1), t], axis=1)
    return jaxrod.Rod(X, D, float(rod.ds) * M / M_new, closed=True)


def writhed_ring(M, remake=False):
    if remake or not WRITHED.exists():
        base = writhed_base()
    else:
        z = np.load(WRITHED)
        base = jaxrod.Rod(z["X"], z["D"], float(z["ds"]), closed=True)
    return resample(base, M)


def writhed_made():
    return json.loads(str(np.load(WRITHED)["made"])) if WRITHED.exists() else None


def make_pair(kind, M):
    """`(with_contact, without, d)` for a scene kind (`ring`, `writhed`) at M nodes."""
    if kind == "ring":
        rod, d = twelve_turn_ring(M), D_RING_200 * 200 / M
    else:
        rod, d = writhed_ring(M), D_WRITHED
    return contact_scene(rod, d), plain_scene(rod), d


# --------------------------------------------------------------------------------------------------
# Pairs in range (independent of the library's search: NumPy, exact segment distances)
# --------------------------------------------------------------------------------------------------


def _segment_distance(P0, P1, Q0, Q1):
    """Distances `(n,)` between the segments [P0, P1] and [Q0, Q1] (each `(n, 3)`): Ericson §5.1.9."""
    d1, d2, w = P1 - P0, Q1 - Q0, P0 - Q0
    a, e, b = np.sum(d1 * d1, -1), np.sum(d2 * d2, -1), np.sum(d1 * d2, -1)
    c, f = np.sum(d1 * w, -1), np.sum(d2 * w, -1)
    den = a * e - b * b
    s = np.where(den > 1e-14 * a * e, np.clip((b * f - c * e) / np.where(den > 0, den, 1), 0, 1), 0)
    t = (b * s + f) / e
    tc = np.clip(t, 0, 1)
    s = np.where(t != tc, np.clip((b * tc - c) / a, 0, 1), s)
    return np.linalg.norm(w + s[:, None] * d1 - tc[:, None] * d2, axis=-1)


def pairs_in_range(rod, term):
    """The non-excluded segment pairs of one closed rod (each counted once) closer than the range r and
    than d, and the smallest such distance, for the prepared `term`'s d, r and `exclude`."""
    term = term.prepare((rod,)) if term.exclude is None else term
    X = np.asarray(rod.X)
    P0, P1 = np.roll(X, 1, axis=0), X  # closed rod: segment k is X[k−1] → X[k]
    M = len(X)
    r, d = float(term.cutoff(X.dtype)), float(term.distance)
    mid, half = (P0 + P1) / 2, np.linalg.norm(P1 - P0, axis=-1).max() / 2
    i, j = np.triu_indices(M, 1)
    k = np.minimum(j - i, M - (j - i))
    keep = k > term.exclude
    i, j = i[keep], j[keep]
    near = np.linalg.norm(mid[i] - mid[j], axis=-1) <= r + 2 * half
    i, j = i[near], j[near]
    dist = _segment_distance(P0[i], P1[i], P0[j], P1[j]) if len(i) else np.zeros(0)
    in_r = dist < r
    per_segment = np.bincount(np.concatenate([i[in_r], j[in_r]]), minlength=M)
    return {
        "pairs_in_range": int(in_r.sum()),
        "pairs_within_d": int((dist < d).sum()),
        "segments_in_contact": int((per_segment > 0).sum()),
        "max_partners_of_a_segment": int(per_segment.max()),
        "min_distance": float(dist.min()) if len(dist) else None,
        "range": r,
        "distance": d,
        "exclude": term.exclude,
    }


# --------------------------------------------------------------------------------------------------
# Tables 1 and 2: the Dry step with and without contact, a jitted loop and jaxrod.solve
# --------------------------------------------------------------------------------------------------


@eqx.filter_jit
def _loop(scene, state, n, dt):
    return jax.lax.fori_loop(0, n, lambda i, s: jaxrod.step(scene, s, dt), state)


def _stats(ratios):
    q = statistics.quantiles(ratios, n=4) if len(ratios) > 1 else [ratios[0]] * 3
    return {
        "median": statistics.median(ratios),
        "min": min(ratios),
        "max": max(ratios),
        "q1": q[0],
        "q3": q[2],
        "all": ratios,
    }


def _pair_row(times, n, extra):
    ratios = [c / p for c, p in zip(times["contact"], times["plain"])]
    return {
        **extra,
        "steps_per_call": n,
        "contact_step_s": statistics.median(times["contact"]) / n,
        "plain_step_s": statistics.median(times["plain"]) / n,
        "ratio": _stats(ratios),
        "contact_call_s": times["contact"],
        "plain_call_s": times["plain"],
    }


def bench_steps(kind, M, repeats, min_s, max_s):
    with_c, without, d = make_pair(kind, M)
    term = with_c.terms[0]
    dt = 0.5 * jaxrod.stable_dt(with_c)
    scenes = {"contact": with_c, "plain": without}
    states = {k: initial_state(s) for k, s in scenes.items()}
    dtype = with_c.rods[0].X.dtype
    dt_a = jnp.asarray(dt, dtype)
    compile_s, per_step = {}, {}
    for k, s in scenes.items():
        t0 = time.perf_counter()
        jax.block_until_ready(_loop(s, states[k], jnp.asarray(1), dt_a))
        compile_s[k] = time.perf_counter() - t0
        per_step[k] = (
            per_call_time(lambda s=s, k=k: _loop(s, states[k], jnp.asarray(4), dt_a), (), 0.02, 1) / 4
        )
    n = max(1, min(math.ceil(min_s / per_step["plain"]), math.floor(max_s / per_step["contact"])))
    n_a = jnp.asarray(n)
    calls = {k: (lambda s=s, k=k: _loop(s, states[k], n_a, dt_a)) for k, s in scenes.items()}
    times = interleave(calls, repeats)
    finite = {k: bool(jnp.all(jnp.isfinite(calls[k]().rod.X))) for k in scenes}
    extra = {
        "scene": kind,
        "M": M,
        "distance": d,
        "distance_over_ds": d / float(with_c.rods[0].ds),
        "exclude": term.exclude,
        "capacity": term.capacity,
        "method": term.method,
        "search": term.method
        if term.method != "auto" or ALL_PAIRS_UP_TO is None
        else ("all_pairs" if M < ALL_PAIRS_UP_TO else "cells"),
        "dt": dt,
        "compile_s": compile_s,
        "finite": finite,
        **pairs_in_range(with_c.rods[0], term),
    }
    return _pair_row(times, n, extra), n, dt


def bench_solve(kind, M, repeats, n, dt, min_s=0.05, max_s=2.0):
    """The `solve` row: N steps per call chosen from the driver's own cost (a plain call ≥ 4 `min_s`, a
    contact call ≤ `max_s`; the loop's N is a floor), and the marginal cost of a step, from calls of N
    and 2N steps: (T_contact(2N) − T_contact(N)) / (T_plain(2N) − T_plain(N)) within each repeat, which
    leaves out what a run pays once (its start, the list's first build, the frames)."""
    with_c, without, d = make_pair(kind, M)
    run = lambda scene, m: lambda: jaxrod.solve(scene, m * dt, dt, save_every=m).X
    first = {}
    for k, scene in (("contact", with_c), ("plain", without)):
        t0 = time.perf_counter()
        jax.block_until_ready(run(scene, n)())
        first[k] = time.perf_counter() - t0
    probe = {
        k: per_call_time(run(sc, n), (), 0.02, 1) / n for k, sc in (("contact", with_c), ("plain", without))
    }
    n = max(n, min(math.ceil(4 * min_s / probe["plain"]), math.floor(max_s / probe["contact"])))
    calls = {"contact": run(with_c, n), "plain": run(without, n)}
    for f in calls.values():  # the new N's programs
        jax.block_until_ready(f())
    times = interleave(calls, repeats)
    row = _pair_row(
        times, n, {"scene": kind, "M": M, "distance": d, "dt": dt, "t1": n * dt, "first_call_s": first}
    )
    twice = {"contact": run(with_c, 2 * n), "plain": run(without, 2 * n)}
    for f in twice.values():
        jax.block_until_ready(f())
    both = interleave(
        {**{k + "1": f for k, f in calls.items()}, **{k + "2": f for k, f in twice.items()}}, repeats
    )
    marginal = [
        (c2 - c1) / (p2 - p1)
        for c1, c2, p1, p2 in zip(both["contact1"], both["contact2"], both["plain1"], both["plain2"])
        if p2 > p1
    ]
    row["marginal"] = {
        **(_stats(marginal) if marginal else {}),
        "contact_step_s": (statistics.median(both["contact2"]) - statistics.median(both["contact1"])) / n,
        "plain_step_s": (statistics.median(both["plain2"]) - statistics.median(both["plain1"])) / n,
    }
    return row


def print_pair(r, what):
    q = r["ratio"]
    print(
        f"  {what:<7} {r['scene']:<8} M = {r['M']:5d}: contact {fmt_t(r['contact_step_s'])}/step, "
        f"plain {fmt_t(r['plain_step_s'])}/step, N = {r['steps_per_call']}: "
        f"×{q['median']:.2f} [{q['min']:.2f}–{q['max']:.2f}]",
        flush=True,
    )
    m = r.get("marginal")
    if m and "median" in m:
        print(f"  {'':<7} {'':<8} marginal step (N → 2N): ×{m['median']:.2f} [{m['min']:.2f}–{m['max']:.2f}]")


# --------------------------------------------------------------------------------------------------
# Table 3: the contact gradient against the elastic gradient (the table before issue 31)
# --------------------------------------------------------------------------------------------------


def make_rod(M, shape):
    """A ring of M triads (twist 2), d = 1.5 Δs: circular (`"ring"`: no pair in contact, the cost of the
    search and of the pairs within the cutoff), or flattened in y so that its two sides are 0.7 d apart
    (`"squashed"`: self-contact all along; its two ends crowd ~M/12 segments into a few cells, the
    worst case of the cell list); or the writhed 12-turn ring (`"writhed"`, d = 0.3)."""
    if shape == "writhed":
        return writhed_ring(M), D_WRITHED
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
    ratios = {  # paired: within each repeat, over the elastic gradient of the same repeat
        name: _stats([x / e for x, e in zip(v, samples["elastic"])]) for name, v in samples.items()
    }
    return {
        "M": M,
        "shape": shape,
        "distance_over_ds": d / float(rod.ds),
        "exclude": terms["cells"].exclude,
        "capacity": terms["cells"].capacity,
        "auto_method": None if ALL_PAIRS_UP_TO is None else ("all_pairs" if M < ALL_PAIRS_UP_TO else "cells"),
        "contact_energy": float(terms["cells"].energy((rod,), 0.0)),
        "inner_calls": n_inner,
        "repeats": repeats,
        "compile_s": compile_s,
        "median_s": med,
        "min_s": {name: min(v) for name, v in samples.items()},
        "ratio_over_elastic": {name: med[name] / med["elastic"] for name in kernels},
        "paired_ratio_over_elastic": ratios,
        "max_rel_diff_all_pairs_vs_cells": agree,
    }


# --------------------------------------------------------------------------------------------------
# Table 4: the long local-drag run
# --------------------------------------------------------------------------------------------------


def bench_long(t1, t1_plain):
    rod = twelve_turn_ring(BASE_NODES)
    with_c, without = contact_scene(rod, D_WRITHED), plain_scene(rod)
    dt_c, dt_p = 0.5 * jaxrod.stable_dt(with_c), 0.5 * jaxrod.stable_dt(without)
    out = {
        "nodes": BASE_NODES,
        "distance": D_WRITHED,
        "dt_contact": dt_c,
        "dt_plain": dt_p,
        "runs_are": "start_*: from t = 0; writhed_*: from the cached writhed state (at the contact dt)",
        "runs": {},
    }
    z = writhed_ring(BASE_NODES)
    runs = (
        ("start_contact", with_c, t1, dt_c),
        ("start_plain", without, t1_plain, dt_p),
        ("writhed_contact", contact_scene(z, D_WRITHED), t1, dt_c),
        ("writhed_plain", plain_scene(z), t1, dt_c),
    )
    for name, scene, T, dt in runs:
        t0 = time.perf_counter()
        _, steps = _solve_to(scene, T, dt)
        s = time.perf_counter() - t0
        out["runs"][name] = {"t1": T, "steps": steps, "wall_s": s, "load_after": load()}
        print(f"  long: {name:<16} to t = {T:g}: {steps} steps, {s:.1f} s (compile included)", flush=True)
    return out


# --------------------------------------------------------------------------------------------------


def _merge(old, new, keys):
    """The rows `new`, after the rows of `old` whose `keys` no row of `new` has (a run of some scenes or
    sizes keeps the others' rows; their load and date are those of their own run)."""
    have = {tuple(r[k] for k in keys) for r in new}
    return [r for r in old if tuple(r.get(k) for k in keys) not in have] + new


def fmt_t(s):
    return f"{s * 1e6:9.1f} µs" if s < 1e-3 else f"{s * 1e3:9.3f} ms"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--tables",
        nargs="+",
        default=["steps", "solve", "gradient"],
        choices=["steps", "solve", "gradient", "long"],
    )
    p.add_argument("--nodes", type=int, nargs="+", default=[200, 2000], help="steps and solve tables")
    p.add_argument("--scenes", nargs="+", default=["ring", "writhed"], choices=["ring", "writhed"])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--min-s", type=float, default=0.05, help="least duration of a loop without contact")
    p.add_argument("--max-s", type=float, default=2.0, help="most duration of a loop with contact")
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2000], help="gradient table")
    p.add_argument(
        "--shapes",
        nargs="+",
        default=["ring", "squashed", "writhed"],
        choices=["ring", "squashed", "writhed"],
    )
    p.add_argument("--long-t1", type=float, default=0.05, help="long run with contact to this t")
    p.add_argument("--long-t1-plain", type=float, default=0.05, help="long run without contact to this t")
    p.add_argument("--make-writhed", action="store_true", help="(re)make the cached writhed ring, then stop")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_contact.json")
    args = p.parse_args(argv)
    if args.make_writhed:
        writhed_base()
        return 0
    info = machine_info()
    print(f"# {info['cpu_model'] or info['machine']}, {info['nproc']} CPUs, jax {info['jax']}, float64")
    data = json.loads(args.out.read_text()) if args.out.exists() else {}
    data.update(
        {
            "benchmark": "Contact: the Dry step with and without (jitted loop, jaxrod.solve), the contact "
            "gradient against the elastic gradient, the long local-drag run",
            "dtype": "float64",
            "machine": info,
            "command": "python scripts/bench/bench_contact.py "
            + " ".join(sys.argv[1:] if argv is None else argv),
        }
    )
    if "steps" in args.tables or "solve" in args.tables:
        if "writhed" in args.scenes:
            if not WRITHED.exists():
                writhed_base()
            data["writhed"] = writhed_made()
        setup = {}
        for table in ("steps", "solve"):
            if table in args.tables:
                kept = data.get(table, {}).get("rows", [])
                data[table] = {"load_before": load(), "repeats": args.repeats, "rows": [], "kept": kept}
        print("Dry step with Contact ÷ without (paired, median [min–max])", flush=True)
        for kind in args.scenes:
            for M in args.nodes:
                row, n, dt = bench_steps(kind, M, args.repeats, args.min_s, args.max_s)
                setup[kind, M] = n, dt
                if "steps" in args.tables:
                    row["load_after"] = load()
                    data["steps"]["rows"].append(row)
                    print_pair(row, "loop")
                if "solve" in args.tables:
                    row = bench_solve(kind, M, args.repeats, n, dt, args.min_s, args.max_s)
                    row["load_after"] = load()
                    data["solve"]["rows"].append(row)
                    print_pair(row, "solve")
        for table in ("steps", "solve"):
            if table in args.tables:
                data[table]["load_after"] = load()
                data[table]["rows"] = _merge(data[table].pop("kept"), data[table]["rows"], ("scene", "M"))
        data["steps_method"] = (
            "steps: jitted lax.fori_loop of N jaxrod.step (explicit midpoint) calls, N traced; solve: "
            "jaxrod.solve(scene, N dt, dt, save_every=N) after its first call; both: the scene with "
            "Contact and without at the same dt (1/2 stable_dt with contact) and N, interleaved, the ratio "
            "within each repeat (median, min, max, quartiles)"
        )
    if "gradient" in args.tables:
        lb = load()
        rows = []
        for shape in args.shapes:
            for M in args.sizes:
                rows.append({**bench_size(M, args.repeats, shape), "load_after": load()})
        for r in rows:
            print(
                f"gradient {r['shape']} M = {r['M']} (exclude {r['exclude']}, capacity {r['capacity']}, "
                f"auto: {r['auto_method']}):"
            )
            for name, t in r["median_s"].items():
                print(
                    f"  {name:<18} {fmt_t(t)}  ×{r['ratio_over_elastic'][name]:6.2f}   "
                    f"compile {r['compile_s'][name]:.2f} s"
                )
            print(f"  all_pairs vs cells: max rel diff {r['max_rel_diff_all_pairs_vs_cells']:.1e}")
        data["results"] = _merge(data.get("results", []), rows, ("shape", "M"))
        data["gradient"] = {
            "what": "jaxrod.energy_gradient with and without jax.grad of Contact.energy",
            "rod": "closed ring, twist 2, d = 1.5 ds; circular ('ring') or flattened to self-contact, sides "
            "0.7 d apart ('squashed'); the writhed 12-turn ring, d = 0.3 ('writhed')",
            "timing": (
                "median over repeats of (wall time of inner_calls back-to-back jitted calls, blocked at the "
                "end) / inner_calls; kernels interleaved; compile = first call incl. run"
            ),
            "load_before": lb,
            "load_after": load(),
        }
        # The keys of the file before issue 31, read by docs/performance.md.
        data["rod"], data["timing"] = data["gradient"]["rod"], data["gradient"]["timing"]
    if "long" in args.tables:
        lb = load()
        data["long"] = {**bench_long(args.long_t1, args.long_t1_plain), "load_before": lb}
    write_json(args.out, data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
