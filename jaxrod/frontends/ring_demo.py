"""The rod-mechanics demo: a twisted unconstrained ring relaxed to its discrete equilibrium,
compared with the closed-form circular equilibrium (homework Part 2), and Michell's threshold of the
discrete ring.

Run as `python -m jaxrod.frontends.ring_demo --out demo` (`--help` for the options). It prints a table of the
discrete equilibrium against `jaxrod.analytic.twisted_ring`, the Newton steps and residual of
`jaxrod.relax`, the Michell threshold of the discrete ring (`jaxrod.michell_threshold`) against
`jaxrod.analytic.michell_twist`, and writes `OUT/ring.png` (`jaxrod.output.plot.plot_rod`) and
`OUT/summary.json` (every printed number). The defaults (n = 100, twist = 2, the moduli of IBAMR's
twisted-ring example ex4) take about a minute on 2 CPU cores, most of it XLA compilation and the
eight vmapped relaxations + eigenvalue problems per round of the threshold scan.
"""

from __future__ import annotations

import time

_T_START = time.perf_counter()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)  # before any array is created

import argparse  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import analytic  # noqa: E402

from ..output.plot import plot_rod  # noqa: E402

# The moduli of IBAMR's twisted-ring example ex4: R, a₁ = a₂, a₃, b₁ = b₂ = b₃.
EX4 = {"R": 2.5, "a": 0.3, "a3": 0.2, "b": 54.0}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m jaxrod.frontends.ring_demo",
        description="Relax a twisted ring, compare with the analytic circular equilibrium, and "
        "find the Michell threshold of the discrete ring.",
    )
    p.add_argument("--out", default="demo", help="output folder for ring.png and summary.json")
    p.add_argument("--n", type=int, default=100, help="number of triads (default 100)")
    p.add_argument("--twist", type=int, default=2, help="integer turns of twist (default 2)")
    p.add_argument("--R", type=float, default=EX4["R"], help="unstressed radius (default 2.5)")
    p.add_argument("--a", type=float, default=EX4["a"], help="bend modulus a1 = a2 (default 0.3)")
    p.add_argument("--a3", type=float, default=EX4["a3"], help="twist modulus (default 0.2)")
    p.add_argument("--b", type=float, default=EX4["b"], help="shear/stretch modulus (default 54)")
    p.add_argument(
        "--threshold-n",
        type=int,
        default=None,
        help="number of triads for the Michell threshold (default: --n)",
    )
    return p


def _rel(x: float, ref: float) -> float:
    return (x - ref) / abs(ref)


def main(argv: list[str] | None = None) -> dict:
    """Run the demo with the command-line arguments `argv` (default `sys.argv[1:]`).

    Prints the report and returns the summary that it writes to `OUT/summary.json`.
    """
    t_main = time.perf_counter()
    args = _parser().parse_args(argv)
    n, tw, R, a, a3, b = args.n, args.twist, args.R, args.a, args.a3, args.b
    n_thr = args.threshold_n or n
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    timings = {}

    print(f"jaxrod demo: twisted unconstrained ring, n = {n} triads, twist = {tw} turns")
    print(f"moduli: R = {R:g}, a1 = a2 = {a:g}, a3 = {a3:g}, b1 = b2 = b3 = {b:g}")
    print()

    # ---- discrete equilibrium ------------------------------------------------------------------
    t0 = time.perf_counter()
    moduli = jaxrod.Moduli(a=(a, a, a3), b=b)
    rod, info = jaxrod.relax(jaxrod.ring(n, R, tw), moduli, full_output=True)
    F, _ = jaxrod.internal_loads(rod, moduli)
    X, D, F = np.asarray(rod.X), np.asarray(rod.D), np.asarray(F)
    discrete = {
        "R_eq": float(np.mean(np.hypot(X[:, 0], X[:, 1]))),
        "F_axial": float(np.mean(F[:, 2])),
        "tilt": float(np.mean(-np.arcsin(D[:, 2, 2]))),
    }
    timings["relax_s"] = time.perf_counter() - t0
    ring = analytic.twisted_ring(R, a, a3, b, tw)
    exact = {"R_eq": float(ring.R_eq), "F_axial": float(ring.F_axial), "tilt": float(ring.tilt)}
    rel = {k: _rel(discrete[k], exact[k]) for k in discrete}
    steps, residual, converged = int(info.steps), float(info.residual), bool(info.converged)

    print(
        f"relax: {steps} Newton steps, residual {residual:.2e} ({'' if converged else 'NOT '}"
        f"converged)  [{timings['relax_s']:.1f} s]"
    )
    print()
    print(f"  {'quantity':<14}{'discrete':>16}{'analytic':>16}{'rel. diff':>12}")
    labels = {"R_eq": "R_eq", "F_axial": "F_axial", "tilt": "tilt (rad)"}
    for k, label in labels.items():
        print(f"  {label:<14}{discrete[k]:>16.9f}{exact[k]:>16.9f}{rel[k]:>12.3e}")
    print()

    # ---- Michell threshold -----------------------------------------------------------------------
    t0 = time.perf_counter()
    thr = jaxrod.michell_threshold(n_thr, R, a, a3, b)
    timings["threshold_s"] = time.perf_counter() - t0
    michell2 = analytic.michell_twist(a, a3, 2)
    threshold = {
        "n": n_thr,
        "twist": 0,
        "note": "excess twist carried by the intrinsic twist kappa3 (triads untwisted)",
        "excess_twist": thr.excess_twist,
        "mode": thr.mode,
        "michell_twist_mode2": michell2,
        "rel_diff": _rel(thr.excess_twist, michell2),
    }
    print(
        f"Michell threshold of the discrete ring (n = {n_thr}; excess twist through κ₃)  "
        f"[{timings['threshold_s']:.1f} s]"
    )
    print(f"  excess twist at threshold    {thr.excess_twist:.6f} turns")
    print(f"  unstable Fourier mode        {thr.mode}")
    print(
        f"  analytic michell_twist(a, a3, 2) = √3 a/a3 = {michell2:.6f} turns  "
        f"(rel. diff {threshold['rel_diff']:.3e})"
    )
    print()

    # ---- picture and summary ---------------------------------------------------------------------
    t0 = time.perf_counter()
    png = out / "ring.png"
    title = f"relaxed twisted ring: n = {n}, twist = {tw}, R_eq = {discrete['R_eq']:.5f}"
    plot_rod(rod, png, title=title)
    timings["plot_s"] = time.perf_counter() - t0
    timings["main_s"] = time.perf_counter() - t_main
    timings["since_start_s"] = time.perf_counter() - _T_START
    summary = {
        "n": n,
        "twist": tw,
        "moduli": {"R": R, "a1": a, "a2": a, "a3": a3, "b": b},
        "discrete": discrete,
        "analytic": exact,
        "rel_diff": rel,
        "relax": {"newton_steps": steps, "residual": residual, "converged": converged},
        "michell_threshold": threshold,
        "png": str(png),
        "timings": timings,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {png} and {out / 'summary.json'}")
    print(
        f"wall time {timings['since_start_s']:.1f} s since the demo module was imported; main() "
        f"{timings['main_s']:.1f} s = relax {timings['relax_s']:.1f} s + threshold "
        f"{timings['threshold_s']:.1f} s + plot {timings['plot_s']:.1f} s"
    )
    return summary


if __name__ == "__main__":
    main()
