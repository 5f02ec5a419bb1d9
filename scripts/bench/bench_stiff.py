"""Stiff b: time to t = 100 of the Stokes Michell ring, explicit midpoint against RKC (issue 6 §2).

The scene of the issue: the `michell` preset in Stokes at n = 16 with 48 nodes (IBAMR ex4 moduli,
b = 54, μ = 0.01, twist 5, mode-2 perturbation 0.01). Runs, each compiled ahead and timed once:

- the **reference** growth rate σ: explicit midpoint at 0.41× `stable_dt` to t = 12;
- **explicit midpoint to t = 100** at the measured linear stability limit (from
  `scripts/results/stability_limits.json`, bisection on the untwisted ring; `stable_dt` when absent)
  and at 0.9, 0.7, 0.5× it: whether the run stays finite with a non-increasing energy, and when it
  blows up (the buckled strands approach each other and the spectral radius ρ grows, so the linear limit
  does not carry a run through the buckling);
- **RKC** as users call it, `jaxrod.solve(scene, t1, dt, stepper=jaxrod.RKC())` (the stage count
  fixed from the initial stiffness ρ₀, the start-up substeps of the first step and the stiffness
  guard included), to t = 100 at Δt = 0.1 … 3.2: σ (fitted to frames every max(Δt, 0.25) up to
  t = 16), the final energy and the final centerline against the Δt = 0.1 run, the number of rate
  evaluations (s + 1 per step: the stages and the guard's power iteration; the start-up; 10 warm-up
  iterations), the stage count, ρ₀ and the guard's warnings.

Every run goes through `jaxrod.solve` (the explicit ones with `stepper=jaxrod.Midpoint()`), called
twice: the first call compiles, the second is timed.

The speed-up is the wall time of the explicit run at the limit over that of the largest RKC Δt whose σ
is within 1% of the reference; those two runs are then timed again in `--repeats` interleaved pairs
(order reversed every other pair; the explicit run is the largest Δt that reaches t = 100), and the
median ratio with its min–max is the figure (`paired`).
`--stiff` adds b = 540 (explicit limit 10× smaller), where the explicit
time to t = 100 is extrapolated from a run to t = 10 (labelled so in the JSON).
Writes `scripts/results/bench_stiff.json`. Usage: `python scripts/bench/bench_stiff.py [--stiff] [--small]`
(~10 min; `--small` is a check that the script runs: t = 4, two Δt each, to `--out`).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import chebyshev, presets  # noqa: E402
from jaxrod.integrate.step import State  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
T_END, T_FIT = 100.0, 16.0


def scene_for(b):
    return presets.build(presets.config("michell", model="stokes", n=16, nodes=48, b=b))


def measured_limit(b, fallback):
    path = ROOT / "scripts" / "results" / "stability_limits.json"
    if path.exists():
        for r in json.loads(path.read_text())["results"]:
            if (r["model"], r["n"], r["nodes"], r["b"], r["a"], r["mu"]) == ("stokes", 16, 48, b, 0.3, 0.01):
                return r["measured"], "bisection (stability_limits.json)"
    return fallback, "stable_dt (no bisection on record)"


def mode2(X):
    return jaxrod.diagnostics.mode_series(X, (2,))[:, 0]


def stepper_for(scene, dt, method):
    """The stepper as a user passes it to `jaxrod.solve`, and the one `solve` runs (for RKC: the stage
    count and start-up that `RKC.check(..., differentiate=True)` fixes from the initial stiffness)."""
    if method == "rkc":
        st = jaxrod.RKC()
        return st, st.check(scene, dt, "bench_stiff", differentiate=True)
    return jaxrod.Midpoint(), jaxrod.Midpoint()


def evaluations(ran, steps: int) -> int:
    """Rate evaluations of `steps` steps of the stepper `solve` ran: 2 per midpoint step; for RKC with s
    fixed stages, s + 1 per step (the stages and the guard's power iteration), the start-up substeps of
    the first step (each its stages and a power iteration) and the 10 warm-up iterations of `init`."""
    if ran.name != "rkc" or not steps:
        return 2 * steps
    k = (
        ran.startup
        if ran.startup is not None
        else chebyshev._halvings(chebyshev.beta(ran.stages, ran.damping) / ran.safety)
    )
    first = sum(chebyshev.substep_stages(ran.stages, f) + 1 for f in chebyshev.startup_fractions(k))
    return 10 + first + (steps - 1) * (ran.stages + 1)


def run(scene, dt, t_end, method):
    """Frames (t, X, E) every max(dt, 0.25) up to t_end from `jaxrod.solve(scene, t_end, dt,
    stepper=...)` as a user calls it, and the wall time of its second call (the first compiles); for
    RKC also the rate evaluations, the stage count `solve` fixed and ρ₀. `throw=False`: a run that
    blows up (explicit beyond the limit) returns its non-finite frames, and a stiffness-guard
    verdict is a warning, recorded."""
    every = max(1, round(0.25 / dt))
    steps = round(t_end / dt) // every * every
    given, ran = stepper_for(scene, dt, method)
    call = lambda: jax.block_until_ready(
        jaxrod.solve(scene, steps * dt, dt, save_every=every, throw=False, stepper=given)
    )
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        call()  # compiles
        t0 = time.perf_counter()
        tr = call()
        wall = time.perf_counter() - t0
    guard = sorted({str(w.message) for w in record if issubclass(w.category, jaxrod.StabilityWarning)})
    t, X = np.asarray(tr.t), np.asarray(tr.X)
    E = np.asarray(tr.energy)
    rho0 = (
        float(chebyshev.spectral_radius(scene, State(scene.rod, None), iters=30)[0])
        if ran.name == "rkc"
        else 0
    )
    return dict(
        t=t, X=X, E=E, wall=wall, evals=evaluations(ran, steps), smax=getattr(ran, "stages", 0) or 0,
        rho=rho0, stepper=str(ran), guard=guard, call=call,
    )  # fmt: skip


def paired(explicit_call, rkc_call, repeats: int) -> dict:
    """The wall-time ratio explicit / RKC from `repeats` interleaved pairs of calls (compiled already),
    the order within a pair reversed every other repeat so that drift cancels: the median ratio, its
    min–max, and each method's median wall time."""
    ex, rk, ratio = [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(repeats):
            order = ((ex, explicit_call), (rk, rkc_call))
            for times, call in order if i % 2 == 0 else order[::-1]:
                t0 = time.perf_counter()
                call()
                times.append(time.perf_counter() - t0)
            ratio.append(ex[-1] / rk[-1])
    return {
        "repeats": repeats,
        "wall_ratio_median": float(np.median(ratio)),
        "wall_ratio_min": float(np.min(ratio)),
        "wall_ratio_max": float(np.max(ratio)),
        "explicit_wall_median_s": float(np.median(ex)),
        "rkc_wall_median_s": float(np.median(rk)),
    }


def summarize(r, t_end):
    t, X, E = r["t"], r["X"], r["E"]
    finite = np.isfinite(E) & np.all(np.isfinite(X), axis=(1, 2))
    rise = np.nonzero(~(np.diff(E) <= 1e-9 * abs(E[0])) | ~finite[1:])[0]
    bad_t = float(t[rise[0] + 1]) if rise.size else None
    fit = t <= T_FIT
    sigma = (
        jaxrod.diagnostics.growth_rate(t[fit], mode2(X[fit]), upto=0.3, skip=0.3)
        if finite[fit].all()
        else None
    )
    return {
        "reached_t_end": bad_t is None and bool(finite.all()),
        "energy_rises_or_nonfinite_at_t": bad_t,
        "sigma": sigma,
        "E_end": float(E[-1]),
        "wall_s": r["wall"],
        "evals": r["evals"],
        "stages": r["smax"] or None,
        "rho0": r["rho"] or None,
        "stepper": r["stepper"],
        "guard_warnings": r["guard"],
        "t_end": t_end,
    }


def case(b, dts_rkc, explicit_t_end, fractions=(1.0, 0.9, 0.7, 0.5), repeats=5):
    scene = scene_for(b)
    est = jaxrod.stable_dt(scene)
    lim, lim_src = measured_limit(b, est)
    out = {"b": b, "stable_dt": est, "explicit_limit": lim, "explicit_limit_source": lim_src}
    ref_dt = 0.41 * est
    ref_dt = T_FIT / round(T_FIT / ref_dt)
    ref = summarize(run(scene, ref_dt, T_FIT, "midpoint"), T_FIT)
    out["reference"] = {"dt": ref_dt, **ref}
    print(f"b = {b}: stable_dt {est:.4g}, limit {lim:.4g}; reference σ = {ref['sigma']:.5f}", flush=True)
    out["explicit"] = []
    calls = {}
    for f in fractions:
        dt = f * lim
        dt = explicit_t_end / round(explicit_t_end / dt)
        raw = run(scene, dt, explicit_t_end, "midpoint")
        calls[("explicit", f)] = raw["call"]
        r = summarize(raw, explicit_t_end)
        r["dt"], r["fraction_of_limit"] = dt, f
        if explicit_t_end < T_END:
            r["wall_to_t100_extrapolated_s"] = r["wall_s"] * T_END / explicit_t_end
        out["explicit"].append(r)
        print(
            f"  explicit {f:.1f}x limit (dt {dt:.4g}): reached {r['reached_t_end']}, "
            f"bad at {r['energy_rises_or_nonfinite_at_t']}, wall {r['wall_s']:.1f} s",
            flush=True,
        )
    out["rkc"] = []
    base = None
    for dt in dts_rkc:
        raw = run(scene, dt, T_END, "rkc")
        calls[("rkc", dt)] = raw["call"]
        r = summarize(raw, T_END)
        if base is None:
            base = raw["X"][-1]
        r["dt"], r["dt_over_limit"] = dt, dt / lim
        r["sigma_rel_err"] = abs(r["sigma"] / ref["sigma"] - 1) if r["sigma"] else None
        r["X_end_err_vs_first"] = float(np.max(np.linalg.norm(raw["X"][-1] - base, axis=-1)))
        out["rkc"].append(r)
        print(
            f"  rkc dt {dt}: σ err {r['sigma_rel_err']}, reached {r['reached_t_end']}, E_end "
            f"{r['E_end']:.5g}, wall {r['wall_s']:.2f} s, evals {r['evals']}, s = {r['stages']}, "
            f"ρ₀ = {r['rho0']:.0f}{', guard: ' + r['guard_warnings'][0] if r['guard_warnings'] else ''}",
            flush=True,
        )
    ok = [
        r
        for r in out["rkc"]
        if r["reached_t_end"] and r["sigma_rel_err"] is not None and r["sigma_rel_err"] <= 0.01
    ]
    if ok:
        best = max(ok, key=lambda r: r["dt"])
        ex = out["explicit"][0]
        ex_wall = ex.get("wall_to_t100_extrapolated_s", ex["wall_s"])
        surv = [e for e in out["explicit"] if e["reached_t_end"]]
        out["speedup"] = {
            "rkc_dt": best["dt"],
            "explicit_at_limit_wall_to_t100_s": ex_wall,
            "rkc_wall_s": best["wall_s"],
            "wall_ratio": ex_wall / best["wall_s"],
            "evals_ratio": ex["evals"] * (T_END / ex["t_end"]) / best["evals"],
            "explicit_at_limit_reached_t100": ex["reached_t_end"],
        }
        if surv:
            e = max(surv, key=lambda e: e["dt"])
            w = e.get("wall_to_t100_extrapolated_s", e["wall_s"])
            out["speedup"]["largest_explicit_dt_reaching_t_end"] = e["dt"]
            out["speedup"]["wall_ratio_vs_that"] = w / best["wall_s"]
        if repeats and explicit_t_end == T_END:
            # against the largest explicit Δt that reaches t = 100 (the headline's ratio), else the limit
            f = max(surv, key=lambda e: e["dt"])["fraction_of_limit"] if surv else fractions[0]
            pair = calls[("explicit", f)], calls[("rkc", best["dt"])]
            out["speedup"]["paired"] = {"explicit_fraction_of_limit": f, **paired(*pair, repeats)}
        print(
            f"  speed-up at ≤1% σ error (rkc dt {best['dt']}): wall {out['speedup']['wall_ratio']:.1f}x, "
            f"evaluations {out['speedup']['evals_ratio']:.1f}x",
            flush=True,
        )
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stiff", action="store_true", help="also b = 540 (explicit extrapolated from t = 10)")
    p.add_argument("--small", action="store_true", help="a quick check that it runs (t = 4, few Δt)")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_stiff.json")
    p.add_argument("--repeats", type=int, default=5, help="interleaved pairs timing the speed-up (default 5)")
    args = p.parse_args()
    if args.small:
        global T_END, T_FIT
        T_END, T_FIT = 4.0, 4.0
        cases = [case(54.0, [0.4, 0.8], T_END, fractions=(1.0, 0.5), repeats=args.repeats)]
        write_json(args.out, {"machine": machine_info(), "small": True, "cases": cases})
        print(f"wrote {args.out}")
        return
    cases = [case(54.0, [0.1, 0.2, 0.4, 0.8, 1.6, 3.2], T_END, repeats=args.repeats)]
    if args.stiff:
        cases.append(case(540.0, [0.1, 0.4, 1.6], 10.0, repeats=args.repeats))
    write_json(
        args.out, {"machine": machine_info(), "scene": "michell, stokes, n = 16, 48 nodes", "cases": cases}
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
