"""How the error of `jaxrod.fit` grows with noise in the observations.

The synthetic problem of `tests/inverse/test_fit.py` and `notebooks/03_fit_moduli.ipynb`: a 16-node ring
(radius 1, twist 2 + 0.3 cos θ, modes 2 and 3, stretched 3%) relaxing in a `Dry` scene with IBAMR ex4's moduli
(a = 0.3, a3 = 0.2, b = 54) for t = 0.3 (Δt = 1e-3, a frame every 10 steps). Gaussian noise of standard
deviation σ (in units of the radius) is added to the observed points (and to the triad entries when
they are fitted too); the fit starts 50% off (a × 1.5, a3 × 0.5, b × 0.5) and runs `--steps` L-BFGS
iterations. For each σ and each of `--seeds` noise samples the relative errors of a, a3 and the worst
component of b are recorded; the median and maximum over samples are reported.

Writes `scripts/results/fit_noise.json`. Usage: `python scripts/validation/fit_noise.py [--sigmas 0 0.003
0.01 0.03] [--seeds 2] [--steps 40]`.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import optax  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod._reference.results import machine_info, write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TRUE = {"a12": 0.3, "a3": 0.2, "b": 54.0}


def problem():
    r = jaxrod.ring(16, 1.0, 2, perturbation=[(2, 0.15), (3, 0.1)])
    th = 2 * np.pi * np.arange(16) / 16
    D = jaxrod.rotate_triads(r.D, (0.3 * np.cos(th))[:, None] * r.D[:, 2])
    rod = jaxrod.Rod(r.X * 1.03, D, r.ds)
    return lambda a, a3, b: jaxrod.Scene(rod, jaxrod.Moduli([a, a, a3], b), jaxrod.Dry(1.0, 1.0))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.003, 0.01, 0.03])
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "fit_noise.json")
    args = p.parse_args()
    scene = problem()
    obs = jaxrod.solve(scene(0.3, 0.2, 54.0), 0.3, 1e-3, save_every=10)
    opt = optax.lbfgs()
    rows = []
    t0 = time.perf_counter()
    for sigma in args.sigmas:
        for triads in (False, True):
            errs = []
            for seed in range(args.seeds if sigma > 0 else 1):
                kx, kd = jax.random.split(jax.random.PRNGKey(seed))
                X = obs.X + sigma * jax.random.normal(kx, obs.X.shape)
                D = obs.D + sigma * jax.random.normal(kd, obs.D.shape)
                data = {"t": obs.t, "X": X, "D": D, "step": obs.step}
                res = jaxrod.fit(
                    scene(0.45, 0.1, 27.0),
                    data,
                    ("a12", "a3", "b"),
                    optimizer=opt,
                    steps=args.steps,
                    triads=triads,
                )
                errs.append([float(np.max(np.abs(np.asarray(res.params[k]) / TRUE[k] - 1))) for k in TRUE])
            e = np.asarray(errs)
            row = {"sigma": sigma, "triads": triads, "samples": len(errs), "errors": errs}
            for j, k in enumerate(("a", "a3", "b")):
                row[f"{k}_median"], row[f"{k}_max"] = float(np.median(e[:, j])), float(np.max(e[:, j]))
            rows.append(row)
            print(
                f"sigma {sigma:6.3f} triads {str(triads):5}: relative error (median / max over {len(errs)}) "
                f"a {row['a_median']:.2e}/{row['a_max']:.2e}, a3 {row['a3_median']:.2e}/{row['a3_max']:.2e}, "
                f"b {row['b_median']:.2e}/{row['b_max']:.2e}",
                flush=True,
            )
    write_json(
        args.out,
        {
            "machine": machine_info(),
            "problem": "16-node Dry ring, ex4 moduli, t = 0.3, start 50% off, L-BFGS",
            "steps": args.steps,
            "wall_s": time.perf_counter() - t0,
            "results": rows,
        },
    )


if __name__ == "__main__":
    main()
