"""Validation 3 of issue 32, its second half, over seeds: a₃ and Lk from a movie of a twisted ring
through buckling (`jaxrod._reference.buckling_ring`, whose docstring gives the ring, the movie and the
fit).

Per seed: the fitted a₁₂, a₃ and their standard errors, the scanned Lk and the scan's losses, the
relaxation's Lk standard error and ρ(a₃, Lk), σ̂, the segments' writhes. Summary: Lk's hits, the
z-scores (fitted − true)/stderr, the spread (std, ddof 1) of the estimates over the seeds, and the mean
standard error over that spread. Also recorded: the truth's writhe and Lk at each frame, and the same
ring at 32 nodes losing its twist (`--slip`).

Writes `scripts/results/twist_buckling.json` (or `--out`). Usage:
`python scripts/validation/twist_buckling.py [--seeds 0 1 2 3 4 5] [--jobs 2] [--project xy] [--twist K]`
(3-D: 3 to 6 min a seed on one core). `--twist 0` (a uniform starting twist in each segment) wrote
`scripts/results/twist_buckling_uniform.json`.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _setup():
    import jax

    jax.config.update("jax_enable_x64", True)


def _one(args):
    seed, project, twist = args
    _setup()
    import warnings

    import numpy as np

    from jaxrod._reference import buckling_ring as br

    tr = br.truth()
    t = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = br.fit_buckling(tr, seed, project, twist=twist)
    info = res.initial
    return {
        "seed": seed,
        "a12": float(res.params["a12"]),
        "a3": float(res.params["a3"]),
        "a12_stderr": float(res.stderr["a12"]),
        "a3_stderr": float(res.stderr["a3"]),
        "lk": int(info["lk"]),
        "lk_scan": {str(k): float(v) for k, v in info["lk_scan"].items()},
        "mirrored": info.get("mirrored"),
        "lk_stderr": float(info["lk_stderr"]),
        "correlation_a3_lk": float(info["correlation_a3_lk"]),
        "sigma": float(np.asarray(res.noise)),
        "segment_writhe": info["segment_writhe"],
        "iterations": int(np.asarray(res.loss).size - 1),
        "loss": float(np.asarray(res.loss)[-1]),
        "warnings": [str(w.message)[:160] for w in caught if issubclass(w.category, RuntimeWarning)],
        "seconds": time.perf_counter() - t,
    }


def _truth_record():
    _setup()
    import numpy as np

    import jaxrod
    from jaxrod._reference import buckling_ring as br

    def series(tr, rod):
        out = []
        for i in range(tr.X.shape[0]):
            r = jaxrod.Rod(tr.X[i], tr.D[i], float(rod.ds))
            out.append(
                {
                    "t": float(tr.t[i]),
                    "energy": float(tr.energy[i]),
                    "writhe": float(jaxrod.topology.writhe(tr.X[i])),
                    "lk": float(np.round(float(jaxrod.topology.rod_linking_number(r)), 6)),
                }
            )
        return out

    tr = br.truth(8.0)
    rec = {"nodes_64": series(tr, br.rod())}
    slip = br.truth(4.0, nodes=32, every=50)
    rec["nodes_32"] = series(slip, br.rod(32))
    return rec


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--project", default=None, choices=[None, "xy"])
    p.add_argument("--twist", type=int, default=None, help="twist coefficients per segment")
    p.add_argument("--out", default=str(ROOT / "scripts/results/twist_buckling.json"))
    args = p.parse_args(argv)
    _setup()
    import numpy as np

    from jaxrod._reference import buckling_ring as br
    from jaxrod._reference.results import machine_info, write_json

    start = time.perf_counter()
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.jobs) as pool:
        truth_job = pool.apply_async(_truth_record)
        rows = pool.map(
            _one, [(s, args.project, br.TWIST if args.twist is None else args.twist) for s in args.seeds]
        )
        truth = truth_job.get()
    truth_values = {"a12": br.A, "a3": br.A3}
    summary = {"lk_hits": sum(r["lk"] == br.LK for r in rows), "seeds": len(rows)}
    for k, v in truth_values.items():
        est = np.array([r[k] for r in rows])
        se = np.array([r[f"{k}_stderr"] for r in rows])
        spread = float(np.std(est, ddof=1)) if len(rows) > 1 else float("nan")
        summary[k] = {
            "z": [float(z) for z in (est - v) / se],
            "mean": float(est.mean()),
            "spread": spread,
            "mean_stderr": float(se.mean()),
            "stderr_over_spread": float(se.mean() / spread) if len(rows) > 1 else float("nan"),
        }
    out = {
        "settings": {
            "nodes": br.NODES,
            "truth": truth_values,
            "lk": br.LK,
            "noise": br.NOISE,
            "points": br.POINTS,
            "frames": [br.BUCKLING.start, br.BUCKLING.stop],
            "segments": br.SEGMENTS,
            "candidates": list(br.CANDIDATES),
            "off": br.OFF,
            "dt": br.DT,
            "project": args.project,
            "twist": br.TWIST if args.twist is None else args.twist,
        },
        "seeds": rows,
        "summary": summary,
        "truth": truth,
        "machine": machine_info(),
        "seconds": time.perf_counter() - start,
    }
    write_json(Path(args.out), out)
    for r in rows:
        print(
            f"seed {r['seed']}: Lk {r['lk']}, a12 {r['a12']:.4f} ± {r['a12_stderr']:.4f}, "
            f"a3 {r['a3']:.4f} ± {r['a3_stderr']:.4f}, σ̂ {r['sigma']:.4g}"
        )
    print(
        {k: summary[k] for k in ("lk_hits", "seeds")},
        {k: summary[k]["stderr_over_spread"] for k in truth_values},
    )
    return out


if __name__ == "__main__":
    main()
