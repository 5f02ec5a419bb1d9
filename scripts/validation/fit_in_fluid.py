"""Fitting in fluid (issue 18): noise, standard errors and identifiability on the rings of
`scripts/bench/bench_fit.py`.

**Stokes, noise.** The ex4 ring at n = 16 with 48 nodes (`bench_fit.case`), observed every 0.5 for
t = 0.5 … 6 (12 frames; the initial rod is the scene's) from the explicit midpoint step at Δt = 0.002.
Gaussian noise of standard deviation σ = 0.3%, 1% and 3% of the ring radius R = 2.5 is added to every
observed coordinate; for each σ, `--samples` noise samples are fitted: a (`"a12"`) and a₃ from 50% off
(a × 1.5, a₃ × 0.5), μ and b known, with `stepper=jaxrod.RKC()` at Δt = 0.5 and Levenberg–Marquardt
(`optimistix.LevenbergMarquardt(rtol=1e-8, atol=1e-8)`, at most 40 iterations). Reported per σ: the
median and largest relative error over the samples, the mean reported standard error (relative) and
the observed spread (the standard deviation of the fitted values over the samples, relative), and
their ratio.

**Stokes, (a, a₃, μ).** With b fixed the scaling invariance is broken, but only through b: the
noise-free fit of (a, a₃, μ) from (1.5, 0.5, 1.5)× and its correlation matrix at σ = 1%.

**Navier–Stokes.** The same ring in `NavierStokes` (ρ = 1, μ = 0.01), observed from midpoint at
Δt = 0.0025, fitted at Δt = 0.01: (a, a₃) from 50% off noise-free, then (a, a₃, μ) from (1.5, 0.5, 1.5)×
noise-free and with σ = 1% (standard errors and correlations).

Writes `scripts/results/fit_in_fluid.json`. Usage: `python scripts/validation/fit_in_fluid.py [--samples 6]
[--skip-ns]` (~20 min on 2 cores).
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
from jaxrod._reference.fit_ring import case, observed  # noqa: E402
from jaxrod._reference.results import machine_info, write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
R = 2.5
TRUE = {"a12": 0.3, "a3": 0.2, "mu": 0.01}
OFF = {"a12": 1.5, "a3": 0.5, "mu": 1.5}


def lm():
    return optx.LevenbergMarquardt(rtol=1e-8, atol=1e-8)


def noisy(obs, sigma, seed):
    """Frames 1 … of `obs` with Gaussian noise σ on every coordinate (frame 0 is the scene's rod)."""
    X = np.asarray(obs.X[1:])
    X = X + sigma * np.random.default_rng(seed).standard_normal(X.shape)
    return {"t": np.asarray(obs.t[1:]), "X": X}


def one_fit(start, data, names, dt, stepper, noise=None):
    t0 = time.perf_counter()
    res = jaxrod.fit(start, data, names, optimizer=lm(), steps=40, dt=dt, stepper=stepper, noise=noise)
    row = {
        "wall_s": time.perf_counter() - t0,
        "iterations": int(len(res.loss) - 1),
        "params": {k: float(np.asarray(v)) for k, v in res.params.items()},
        "relative_error": {k: float(np.asarray(res.params[k]) / TRUE[k] - 1) for k in names},
        "stderr_relative": {k: float(np.asarray(res.stderr[k]) / TRUE[k]) for k in names},
        "correlation": np.asarray(res.correlation).tolist(),
        "noise_used": float(np.asarray(res.noise)),
    }
    return row


def start_scene(names, model="stokes"):
    v = {k: TRUE[k] * (OFF[k] if k in names else 1.0) for k in TRUE}
    return case(v["a12"], v["a3"], v["mu"], model=model)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=6)
    p.add_argument("--sigmas", type=float, nargs="+", default=[0.003, 0.01, 0.03])
    p.add_argument("--skip-ns", action="store_true")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "fit_in_fluid.json")
    args = p.parse_args()
    t_all = time.perf_counter()
    out = {"machine": machine_info(), "radius": R, "samples": args.samples, "stokes_noise": []}
    obs = observed()
    names = ("a12", "a3")
    for frac in args.sigmas:
        rows = [
            one_fit(start_scene(names), noisy(obs, frac * R, seed), names, 0.5, jaxrod.RKC())
            for seed in range(args.samples)
        ]
        summary = {"sigma_over_radius": frac, "fits": rows}
        for k in names:
            fitted = np.asarray([r["params"][k] for r in rows])
            err = np.abs(fitted / TRUE[k] - 1)
            se = float(np.mean([r["stderr_relative"][k] for r in rows]))
            spread = float(np.std(fitted, ddof=1) / TRUE[k])
            summary[k] = {
                "error_median": float(np.median(err)),
                "error_max": float(np.max(err)),
                "stderr_mean": se,
                "spread": spread,
                "stderr_over_spread": se / spread,
            }
        out["stokes_noise"].append(summary)
        write_json(args.out, out)  # as it goes: each part is kept if a later one is cut short
        print(
            f"Stokes sigma = {frac:.1%} R: "
            + "; ".join(
                f"{k}: error median {summary[k]['error_median']:.2%} max {summary[k]['error_max']:.2%}, "
                f"stderr {summary[k]['stderr_mean']:.2%} vs spread {summary[k]['spread']:.2%}"
                for k in names
            ),
            flush=True,
        )
    three = ("a12", "a3", "mu")
    out["stokes_a_a3_mu"] = {
        "noise_free": one_fit(
            start_scene(three), noisy(obs, 0.0, 0), three, 0.5, jaxrod.RKC(), noise=0.01 * R
        ),
        "sigma_1pc": one_fit(start_scene(three), noisy(obs, 0.01 * R, 0), three, 0.5, jaxrod.RKC()),
    }
    print("Stokes (a, a3, mu):", out["stokes_a_a3_mu"], flush=True)
    write_json(args.out, out)
    if not args.skip_ns:
        ns_obs = observed(case(model="ns"), dt=0.0025)
        out["ns"] = {
            "a_a3_noise_free": one_fit(
                start_scene(names, "ns"), noisy(ns_obs, 0.0, 0), names, 0.01, None, noise=0.01 * R
            ),
            "a_a3_mu_noise_free": one_fit(
                start_scene(three, "ns"), noisy(ns_obs, 0.0, 0), three, 0.01, None, noise=0.01 * R
            ),
            "a_a3_mu_sigma_1pc": one_fit(
                start_scene(three, "ns"), noisy(ns_obs, 0.01 * R, 0), three, 0.01, None
            ),
        }
        print("NS:", out["ns"], flush=True)
    out["wall_s"] = time.perf_counter() - t_all
    write_json(args.out, out)


if __name__ == "__main__":
    main()
