"""Michell's threshold of the discrete unconstrained ring against the analytic √(m²−1)·a/a₃.

For IBAMR ex4's moduli (R = 2.5, a = 0.3, a₃ = 0.2, b = 54) this prints the excess twist at which the
circular equilibrium loses stability at n = 50, 100, 200, 400 triads next to
`jaxrod.analytic.michell_twist(a, a3, 2)`, the observed order in Δs, a Richardson extrapolation to
Δs → 0, and the dependence on b at fixed n (finite-b correction). Writes
`scripts/results/michell_threshold.json`.

    .venv/bin/python scripts/validation/michell_threshold.py            # the full table (several minutes)
    .venv/bin/python scripts/validation/michell_threshold.py --quick    # n = 50, 100 only
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import jaxrod  # noqa: E402

R, A, A3, B = 2.5, 0.3, 0.2, 54.0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="n = 50, 100 only")
    p.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "results" / "michell_threshold.json")
    )
    args = p.parse_args()
    exact = jaxrod.analytic.michell_twist(A, A3, 2)
    ns = [50, 100] if args.quick else [50, 100, 200, 400]
    print(f"Michell threshold, ex4 moduli R={R} a={A} a3={A3} b={B}; analytic √3·a/a3 = {exact:.6f}")
    print(f"{'n':>5} {'threshold':>12} {'analytic':>10} {'rel. diff':>11} {'mode':>5} {'time (s)':>9}")
    rows = []
    center = None
    for n in ns:
        t0 = time.perf_counter()
        # Each finer ring starts its scan around the previous threshold, in a narrower window.
        width = 0.15 if center is None else 0.03
        th = jaxrod.michell_threshold(n, R, A, A3, B, center=center, width=width)
        dt = time.perf_counter() - t0
        center = th.excess_twist
        rows.append(dict(n=n, threshold=th.excess_twist, mode=th.mode, seconds=dt))
        rel = th.excess_twist / exact - 1
        print(f"{n:>5} {th.excess_twist:>12.6f} {exact:>10.6f} {rel:>11.3e} {th.mode:>5} {dt:>9.1f}")
    thr = np.array([r["threshold"] for r in rows])
    # Self-convergence order from successive differences (independent of the finite-b shift, which
    # does not depend on n): p = log2((t(n) - t(2n)) / (t(2n) - t(4n))).
    d = np.diff(thr)
    orders = [float(np.log2(d[i] / d[i + 1])) for i in range(len(d) - 1)]
    # Richardson extrapolation of the last two assuming O(Δs²): removes the discretization error and
    # leaves the finite-b shift of the unconstrained rod.
    rich = float((4 * thr[-1] - thr[-2]) / 3)
    print(f"self-convergence orders from successive differences: {np.round(orders, 3).tolist()}")
    print(
        f"Richardson (O(Δs²)) from n = {ns[-2]}, {ns[-1]}: {rich:.6f}  "
        f"(minus analytic: {rich - exact:+.5f} turns, rel. {rich / exact - 1:+.3e})"
    )

    # Finite-b correction at fixed n: threshold(b) - threshold(b = 100 b0) ~ c/b.
    n_b = 100
    bs = [54.0, 540.0, 5400.0, 54000.0]
    print(f"\nb dependence at n = {n_b}:")
    brows = []
    for b in bs:
        th = jaxrod.michell_threshold(n_b, R, A, A3, b, width=0.05, center=thr[1] if len(thr) > 1 else None)
        brows.append(dict(b=b, threshold=th.excess_twist, mode=th.mode))
        print(f"  b = {b:>8g}: threshold {th.excess_twist:.7f}")
    tb = np.array([r["threshold"] for r in brows])
    shift = tb - tb[-1]
    c_fit = float(np.polyfit(1 / np.array(bs[:-1]), shift[:-1], 1)[0])
    print(f"  threshold(b) − threshold(b = {bs[-1]:g}) = {np.array2string(shift[:-1], precision=6)}")
    print(f"  fitted finite-b correction ≈ {c_fit:.4f}/b (turns); at b = {B:g}: {c_fit / B:+.5f} turns")
    out = dict(
        moduli=dict(R=R, a=A, a3=A3, b=B),
        analytic=exact,
        resolution=rows,
        orders=orders,
        richardson=rich,
        b_dependence=dict(n=n_b, rows=brows, c_over_b=c_fit),
        machine=dict(platform=platform.platform(), processor=platform.processor(), jax=jax.__version__),
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
