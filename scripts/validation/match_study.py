"""How tracked points are compared with the simulation (issue 32): `match="nearest"` against
`match="arclength"` on noisy synthetic movies.

The 16-node Dry ring of `jaxrod._reference.fit_ring` (radius 1, out of its plane), observed as 30 points
per frame evenly spaced in arclength along its centerline (`jaxrod.observe(points=30)`: tracked points,
not the rod's material points), frames t = 0.01 … 0.3, with Gaussian noise of σ on every coordinate:
3-D at σ = 0.1% and projected on xy at σ = 1% of the radius, `--seeds` seeds each. Each movie is fitted
for a₁₂ and a₃ from 10% off by Levenberg–Marquardt with both comparisons. Reported per case: the
z-scores (fitted − true)/stderr of each seed, the spread (std) of the estimates over the seeds, the
mean reported standard error, and the mean estimated σ against the true one.

Writes `scripts/results/match_study.json`. Usage: `python scripts/validation/match_study.py [--seeds 6]`
(~5 min on 2 quiet cores).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import optimistix as optx  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod._reference.fit_ring import A3, DT, EVERY, T1, A, B, dry_scene  # noqa: E402
from jaxrod._reference.results import machine_info, write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CASES = {"3d": dict(project=None, noise=1e-3), "xy": dict(project="xy", noise=1e-2)}


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=6)
    args = p.parse_args(argv)
    start_time = time.perf_counter()
    tr = jaxrod.solve(dry_scene(A, A3, B), T1, DT, save_every=EVERY)
    start = dry_scene(1.1 * A, 0.9 * A3, B)
    lm = optx.LevenbergMarquardt(rtol=1e-8, atol=1e-10)
    truth = {"a12": A, "a3": A3}
    out = {"settings": {"seeds": args.seeds, "points": 30, "truth": truth, "cases": CASES}, "cases": {}}
    for case, kw in CASES.items():
        for match in ("nearest", "arclength"):
            rows = []
            for seed in range(args.seeds):
                o = jaxrod.observe(tr, points=30, seed=seed, frames=slice(1, None), **kw)
                r = jaxrod.fit(start, o, ("a12", "a3"), optimizer=lm, steps=30, dt=DT, match=match)
                rows.append(
                    {
                        **{k: float(r.params[k]) for k in truth},
                        **{f"{k}_stderr": float(r.stderr[k]) for k in truth},
                        "sigma": float(r.noise),
                    }
                )
            summary = {"sigma_mean_over_true": float(np.mean([x["sigma"] for x in rows]) / kw["noise"])}
            for k, v in truth.items():
                est = np.array([x[k] for x in rows])
                se = np.array([x[f"{k}_stderr"] for x in rows])
                summary[k] = {
                    "z": ((est - v) / se).tolist(),
                    "z_max_abs": float(np.max(np.abs((est - v) / se))),
                    "spread": float(est.std(ddof=1)),
                    "stderr_mean": float(se.mean()),
                    "stderr_over_spread": float(se.mean() / est.std(ddof=1)),
                }
            out["cases"][f"{case}/{match}"] = {"rows": rows, **summary}
            print(case, match, {k: summary[k]["z"] for k in truth}, flush=True)
    out["wall_s"] = time.perf_counter() - start_time
    out["machine"] = machine_info()
    write_json(ROOT / "scripts" / "results" / "match_study.json", out)
    return out


if __name__ == "__main__":
    main()
