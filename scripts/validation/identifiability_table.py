"""The identifiability table of issue 32: what a fit recovers of a (`"a12"`) and a₃ from which data.

**Scene** (`jaxrod._reference.microscope_table`): IBAMR ex4's twisted ring (`fit_ring.case`: n = 16,
48 nodes, R = 2.5, Lk = 5, a = 0.3, a₃ = 0.2, b = 54, modes 2 and 3 out of plane) in three models —
`Stokes` (μ = 0.01), `NavierStokes` (ρ = 1, μ = 0.01) and `Dry` (ζ = ζ_r = 0.1, whose buckling grows
at about the Stokes rate) — observed every 0.5 from t = 0 to 6 (13 frames). The observations come
from another step than the fits': Stokes and NS from the explicit midpoint step at Δt = 0.002, Dry from
RKC at Δt = 0.01; the fits use RKC at Δt = 0.5 (Stokes, Dry) and the explicit midpoint step at Δt = 0.01
(NS).

**Data** (`jaxrod.observe`, 30 points per frame evenly spaced in arclength, independent Gaussian noise
σ = 1% of R on every recorded coordinate, seed 0 … seeds − 1):

- `3d`: the 3-D points in the scene's frame;
- `2d`: the points seen along an oblique optical axis — the scene turned by the rotation vector
  `TILT` (≈ 40° about an in-plane axis, so that the ring appears as an ellipse and its out-of-plane
  buckling shows in the image) and projected on x, y (`project` = P·R, a known (2, 3) matrix).

**Twist** known: the fit's initial rod is the scene's (centerline and triads), frames 1 … 12 compared.
Twist unknown: `initial=jaxrod.InitialState(depth=K_DEPTH (2-D only), twist=K_TWIST, lk="fit",
lk_start=5)`: the initial rod is built from the first observed (noisy) frame, its twist is the
Bishop frame turned so that the linking number is the fitted continuous `"initial.lk"` plus K_TWIST
periodic twist coefficients; for 2-D it is lifted with K_DEPTH fitted depth coefficients (started by
`depth_guess`); frames 1 … 12 compared.

**Fit**: a12 and a₃ (b, μ or the drags known), Gauss–Newton (`optimistix.GaussNewton(rtol=1e-6,
atol=1e-8)`, at most 15 iterations; `--optimizer lm`: `optimistix.LevenbergMarquardt` with the same
tolerances, whose damping ramp needs 11–12 iterations from the truth where Gauss–Newton needs a few)
**from the truth** (and Lk from 5): a statistical-identifiability table — the question is the scatter
of the estimates over noise samples and whether the reported standard errors match it, not
convergence from far (the convergence case below is that). σ is estimated from the residuals
(`noise` not given).

**Per cell** and parameter: the mean fitted value, the mean |relative error|, the mean reported
relative standard error, the spread (standard deviation over seeds, relative to the truth) and
stderr/spread; failures (exceptions, fits that hit the iteration cap, RuntimeWarnings: a₃–Lk not
separately identifiable with the correlation, ill-conditioned covariance).

**Convergence case** (`--convergence`, validation 3): Stokes, 2-D, 30 points, 1% noise, the lab frame
an unknown rigid motion (irrelevant with `initial=`: the rod is built in the lab frame), twist unknown
with Lk scanned as an integer (`lk="scan"`, candidates 0 … 10), from 30% off (a × 1.3, a₃ × 0.7).

Writes (merging cell by cell) `scripts/results/identifiability_table.json`. Usage:
`python scripts/validation/identifiability_table.py --models dry stokes ns --data 3d 2d --twist known
unknown --seeds 10 [--convergence] [--only-convergence]`.
"""

from __future__ import annotations

import argparse
import json
import time
import traceback
import warnings
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import optimistix as optx  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod._reference import microscope_table as mt  # noqa: E402
from jaxrod._reference.results import machine_info  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "scripts" / "results" / "identifiability_table.json"
NAMES = ("a12", "a3")


OPTIMIZER = "gn"


def _patch_prepare() -> str | None:
    """The 2-D fits with `initial=` stop in `jaxrod.inverse.experiment.prepare` on `Lab(P and
    exp.project, ...)` (P a NumPy matrix: its truth value is ambiguous). Until that line reads
    `Lab(exp.project, ...)`, this process runs `prepare` with that one change (recorded in the JSON)."""
    import inspect
    import textwrap

    from jaxrod.inverse import experiment

    src = textwrap.dedent(inspect.getsource(experiment.prepare))
    bad = "Lab(P and exp.project,"
    if bad not in src:
        return None
    ns = {}
    exec(compile(src.replace(bad, "Lab(exp.project,"), experiment.__file__, "exec"), experiment.__dict__, ns)
    experiment.prepare = ns["prepare"]
    return "experiment.prepare: Lab(P and exp.project, ...) -> Lab(exp.project, ...), in-process"


PATCHED = _patch_prepare()


def solver():
    """The least-squares solver (`--optimizer`): Gauss–Newton by default (from the truth the undamped
    step converges in a few iterations, where LM's damping ramp took 11–12 on the Stokes/3-D/known cell)."""
    if OPTIMIZER == "lm":
        return optx.LevenbergMarquardt(rtol=1e-6, atol=1e-8)
    return optx.GaussNewton(rtol=1e-6, atol=1e-8)


def one_fit(model, data, twist, seed, start=None, lk="fit", steps=mt.STEPS):
    """One fit of the cell (model, data, twist) at noise seed `seed`; a row of the JSON."""
    truth = mt.scene(model)
    scene = truth if start is None else mt.scene(model, **start)
    obs = mt.observations(model, data, twist, seed)
    initial = mt.initial_state(data, lk) if twist == "unknown" else None
    kw = mt.fit_settings(model)
    row = {"seed": seed}
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            res = jaxrod.fit(scene, obs, NAMES, optimizer=solver(), steps=steps, initial=initial, **kw)
        except Exception as e:  # a refusal or a failure is a result of the table
            row["error"] = f"{type(e).__name__}: {e}".splitlines()[0][:400]
            row["traceback"] = traceback.format_exc().splitlines()[-3:]
            row["wall_s"] = time.perf_counter() - t0
            return row
    row["wall_s"] = time.perf_counter() - t0
    row["iterations"] = int(len(res.loss) - 1)
    row["capped"] = row["iterations"] >= steps
    row["warnings"] = [str(w.message).splitlines()[0][:400] for w in caught]
    row["params"] = {k: np.asarray(v).tolist() for k, v in res.params.items()}
    row["stderr"] = {k: np.asarray(v).tolist() for k, v in res.stderr.items()}
    row["noise_used"] = float(np.asarray(res.noise))
    row["loss"] = float(res.loss[-1])
    names = list(res.params)
    C = np.asarray(res.correlation)
    row["correlation_names"] = names
    row["correlation"] = C.tolist()
    if res.initial is not None:
        info = {}
        for k in ("lk", "lk_mode", "writhe", "moment", "moment_stderr", "correlation_a3_lk"):
            if k in res.initial:
                v = res.initial[k]
                info[k] = v if isinstance(v, str) else float(np.asarray(v))
        if "lk_scan" in res.initial:
            info["lk_scan"] = {str(k): float(v) for k, v in dict(res.initial["lk_scan"]).items()}
        row["initial"] = info
    return row


def summarize(rows):
    ok = [r for r in rows if "error" not in r]
    out = {"seeds": len(rows), "fitted": len(ok)}
    out["failures"] = {
        "errors": [f"seed {r['seed']}: {r['error']}" for r in rows if "error" in r],
        "capped": [r["seed"] for r in ok if r["capped"]],
        "warnings": sorted({w for r in ok for w in r["warnings"]}),
        "warned_seeds": [r["seed"] for r in ok if r["warnings"]],
    }
    if len(ok) < 2:
        return out
    for k in NAMES:
        true = mt.TRUE[k]
        fitted = np.asarray([r["params"][k] for r in ok], np.float64)
        se = np.asarray([r["stderr"][k] for r in ok], np.float64) / true
        spread = float(np.std(fitted, ddof=1) / true)
        out[k] = {
            "true": true,
            "mean": float(np.mean(fitted)),
            "error_mean": float(np.mean(np.abs(fitted / true - 1))),
            "bias": float(np.mean(fitted) / true - 1),
            "stderr_mean": float(np.mean(se)),
            "spread": spread,
            "stderr_over_spread": float(np.mean(se) / spread) if spread > 0 else None,
        }
    i = ok[0]["correlation_names"]
    a, b = i.index("a12"), i.index("a3")
    out["correlation_a12_a3_mean"] = float(np.mean([r["correlation"][a][b] for r in ok]))
    if "initial.lk" in i:
        j = i.index("initial.lk")
        lk = np.asarray([r["params"]["initial.lk"] for r in ok], np.float64)
        out["lk"] = {
            "true": mt.LK,
            "mean": float(np.mean(lk)),
            "spread": float(np.std(lk, ddof=1)),
            "stderr_mean": float(np.mean([r["stderr"]["initial.lk"] for r in ok])),
            "correlation_a3_lk_mean": float(np.mean([r["correlation"][b][j] for r in ok])),
            "correlation_a3_lk_max_abs": float(np.max([abs(r["correlation"][b][j]) for r in ok])),
        }
        mom = [r["initial"].get("moment") for r in ok if r.get("initial")]
        if mom and all(m is not None for m in mom):
            out["moment"] = {"mean": float(np.mean(mom)), "spread": float(np.std(mom, ddof=1))}
    out["wall_s_median"] = float(np.median([r["wall_s"] for r in rows]))
    return out


def load(path):
    return json.loads(path.read_text()) if path.exists() else {}


def save(path, key, value):
    """Merge `value` under `key` into the JSON at `path` (re-read first: cells run in other processes)."""
    doc = load(path)
    doc.setdefault("protocol", __doc__.split("\n\n", 1)[1].rsplit("\n\nWrites", 1)[0])
    doc.setdefault("settings", mt.settings())
    doc["machine"] = machine_info()
    if PATCHED and (key == "convergence" or "unknown" in key):
        value["patched"] = PATCHED
    doc.setdefault("cells", {})
    if key == "convergence":
        doc["convergence"] = value
    else:
        doc["cells"][key] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + "\n")


def convergence(path, seeds):
    """Validation 3's case: Stokes, 2-D, twist unknown with Lk scanned, from 30% off; against the
    spread of the table's Stokes/2-D/unknown cell (if measured)."""
    start = {"a": mt.TRUE["a12"] * 1.3, "a3": mt.TRUE["a3"] * 0.7}
    rows = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        r = one_fit("stokes", "2d", "unknown", seed, start=start, lk="scan", steps=mt.STEPS_FAR)
        rows.append(r)
        print(f"convergence seed {seed}: {time.perf_counter() - t0:.0f} s {_line(r)}", flush=True)
    out = {"start": start, "rows": rows}
    cell = load(path).get("cells", {}).get("stokes/2d/unknown")
    ok = [r for r in rows if "error" not in r]
    checks = []
    for r in ok:
        c = {"seed": r["seed"], "lk": r.get("initial", {}).get("lk"), "lk_right": None}
        c["lk_right"] = c["lk"] is not None and round(c["lk"]) == mt.LK
        for k in NAMES:
            z = (r["params"][k] - mt.TRUE[k]) / r["stderr"][k]
            c[f"{k}_z"] = float(z)
            c[f"{k}_within_2sigma"] = bool(abs(z) <= 2)
            if cell and k in cell:
                ratio = (r["stderr"][k] / mt.TRUE[k]) / cell[k]["spread"]
                c[f"{k}_stderr_over_table_spread"] = float(ratio)
                c[f"{k}_stderr_within_1p5"] = bool(1 / 1.5 <= ratio <= 1.5)
        checks.append(c)
    out["checks"] = checks
    save(path, "convergence", out)


def _line(r):
    if "error" in r:
        return "ERROR " + r["error"][:200]
    s = " ".join(f"{k}={r['params'][k]:.5f}±{r['stderr'][k]:.5f}" for k in NAMES)
    if "initial.lk" in r["params"]:
        s += f" lk={r['params']['initial.lk']:.4f}±{r['stderr']['initial.lk']:.4f}"
    if r.get("initial", {}).get("lk_mode") == "scan":
        s += f" lk(scan)={r['initial']['lk']}"
    return s + f" it={r['iterations']}" + (f" WARN {r['warnings']}" if r["warnings"] else "")


def markdown(path) -> str:
    """The docs table from the JSON: one row per measured cell."""
    doc = load(path)
    cols = ["model", "data", "twist", "seeds fitted"]
    for k in ("a", "a₃"):
        cols += [f"{k}: mean", f"{k}: mean \\|error\\|", f"{k}: stderr", f"{k}: spread"]
        cols.append(f"{k}: stderr/spread")
    cols += ["ρ(a, a₃)", "Lk: mean ± spread (stderr), ρ(a₃, Lk)", "failures"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    order = [
        f"{m}/{d}/{t}" for m in ("dry", "stokes", "ns") for d in ("3d", "2d") for t in ("known", "unknown")
    ]
    order += sorted(k for k in doc.get("cells", {}) if k not in order)
    for key in order:
        c = doc.get("cells", {}).get(key)
        if c is None:
            continue
        m, d, t = key.split("/")
        t, _, extra = t.partition("+")
        t = t + (f" ({extra})" if extra else "")
        name = {"dry": "Dry", "stokes": "Stokes", "ns": "NavierStokes"}[m]
        row = [name, d.upper(), t, f"{c['fitted']}/{c['seeds']}" + (" (partial)" if c.get("partial") else "")]
        for k in NAMES:
            if k in c:
                v = c[k]
                row += [
                    f"{v['mean']:.4f}",
                    f"{v['error_mean']:.2%}",
                    f"{v['stderr_mean']:.2%}",
                    f"{v['spread']:.2%}",
                    f"{v['stderr_over_spread']:.2f}",
                ]
            else:
                row += ["–"] * 5
        row.append(f"{c['correlation_a12_a3_mean']:.3f}" if "correlation_a12_a3_mean" in c else "–")
        if "lk" in c:
            lk = c["lk"]
            row.append(
                f"{lk['mean']:.3f} ± {lk['spread']:.3f} ({lk['stderr_mean']:.3f}), "
                f"{lk['correlation_a3_lk_mean']:.3f}"
            )
        else:
            row.append("known (5)" if t.startswith("known") else "–")
        f = c["failures"]
        bits = []
        if f["errors"]:
            first = f["errors"][0].split(" with parameters")[0].split(" (its energy")[0]
            bits.append(f"{len(f['errors'])} errors ({first})")
        if f["capped"]:
            bits.append(f"{len(f['capped'])} at the iteration cap")
        if f["warned_seeds"]:
            bits.append(f"{len(f['warned_seeds'])} warned: " + "; ".join(f["warnings"]))
        row.append(" ".join(bits).replace("|", "\\|") or "none")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["dry", "stokes", "ns"], choices=["dry", "stokes", "ns"])
    p.add_argument("--data", nargs="+", default=["3d", "2d"], choices=["3d", "2d"])
    p.add_argument("--twist", nargs="+", default=["known", "unknown"], choices=["known", "unknown"])
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--convergence", action="store_true", help="also run validation 3's 30%%-off case")
    p.add_argument("--only-convergence", action="store_true")
    p.add_argument("--convergence-seeds", type=int, default=3)
    p.add_argument("--optimizer", choices=["gn", "lm"], default="gn")
    p.add_argument(
        "--modes", type=int, default=None, help="harmonics of the first frame's fit (twist unknown; +modesN)"
    )
    p.add_argument("--clean-first", action="store_true", help="diagnostic: frame 0 noise-free (+cleanfirst)")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--markdown", action="store_true", help="print the docs table from the JSON and stop")
    args = p.parse_args()
    if args.markdown:
        print(markdown(args.out))
        return
    global OPTIMIZER
    OPTIMIZER = args.optimizer
    mt.MODES = args.modes
    mt.CLEAN_FIRST = args.clean_first
    if not args.only_convergence:
        for model in args.models:
            for data in args.data:
                for twist in args.twist:
                    key = f"{model}/{data}/{twist}"
                    if args.modes is not None and twist == "unknown":
                        key += f"+modes{args.modes}"
                    if args.clean_first and twist == "unknown":
                        key += "+cleanfirst"
                    t0 = time.perf_counter()
                    rows = []
                    for seed in range(args.seeds):
                        rows.append(one_fit(model, data, twist, seed))
                        print(f"{key} seed {seed}: {rows[-1]['wall_s']:.0f} s {_line(rows[-1])}", flush=True)
                        part = summarize(rows)
                        part.update(partial=True, optimizer=OPTIMIZER, rows=rows)
                        save(args.out, key, part)  # as it goes: a cell cut short keeps its seeds
                        if seed == 1 and all("error" in r for r in rows):
                            break  # the same failure twice: the cell fails, not the seed
                    cell = summarize(rows)
                    cell["optimizer"] = OPTIMIZER
                    cell["wall_s"] = time.perf_counter() - t0
                    cell["rows"] = rows
                    save(args.out, key, cell)
                    print(key, json.dumps({k: v for k, v in cell.items() if k != "rows"}), flush=True)
    if args.convergence or args.only_convergence:
        convergence(args.out, args.convergence_seeds)


if __name__ == "__main__":
    main()
