"""The Michell demo (`make demo`): IBAMR ex4's twisted ring buckling in Navier–Stokes fluid.

Runs the `michell` preset (L = 10, ρ = 1, μ = 0.01, 200 nodes, R = 2.5, a = 0.3, a₃ = 0.2, b = 54, twist 5,
Δt = 0.01, to t = 100, mode-2 perturbation of amplitude 0.01) at n = 32 (c = h) by default, writes
`OUT/michell.h5` (+ `.xdmf`) and the `jaxrod plot` PNGs into OUT, and prints the measured growth rate of
the mode-2 amplitude, the writhe reached, and the excess twist against Michell's threshold
√(m²−1)·a/a₃. `python -m jaxrod.frontends.demo --help` for the options.
"""

from __future__ import annotations

import time

_T_START = time.perf_counter()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import argparse  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from ..analysis import analytic, diagnostics  # noqa: E402
from ..analysis.diagnostics import plot_file  # noqa: E402
from . import presets  # noqa: E402


def _parser():
    p = argparse.ArgumentParser(prog="python -m jaxrod.frontends.demo", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="demo", help="output folder (default demo/)")
    p.add_argument("--n", type=int, default=32, help="grid points per side (default 32)")
    p.add_argument("--nodes", type=int, default=200, help="rod nodes (default 200)")
    p.add_argument("--t1", type=float, default=100.0, help="final time (default 100)")
    p.add_argument("--dt", type=float, default=0.01, help="time step (default 0.01)")
    p.add_argument("--save-every", type=int, default=50, help="steps between frames (default 50)")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv=None) -> dict:
    args = _parser().parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = presets.config(
        "michell", n=args.n, nodes=args.nodes, t1=args.t1, dt=args.dt, save_every=args.save_every
    )
    path = out / "michell.h5"
    t0 = time.perf_counter()
    # The demo's own output folder: a second `make demo` replaces the files the first one wrote.
    tr = presets.run(
        cfg, path, progress=not args.no_progress, command="python -m jaxrod.frontends.demo", overwrite=True
    )
    run_s = time.perf_counter() - t0
    t = np.asarray(tr.t)
    A2 = diagnostics.mode_series(tr, (2,))[:, 0]
    Wr = diagnostics.writhe_series(tr)
    R = cfg["radius"]
    try:
        rate = diagnostics.growth_rate(t, A2, upto=0.1 * R)
    except ValueError:
        rate = float("nan")
    threshold = float(analytic.michell_twist(cfg["a"], cfg["a3"], 2))
    excess = cfg["twist"] - cfg["kappa3"] * R
    pngs = plot_file(path, out)
    summary = {
        "config": cfg,
        "frames": len(tr),
        "run_seconds": run_s,
        "total_seconds": time.perf_counter() - _T_START,
        "mode2_growth_rate": rate,
        "mode2_amplitude_initial": float(A2[0]),
        "mode2_amplitude_final": float(A2[-1]),
        "writhe_max_abs": float(np.max(np.abs(Wr))),
        "writhe_final": float(Wr[-1]),
        "excess_twist_turns": excess,
        "michell_threshold_turns": threshold,
        "energy_initial": float(tr.total_energy[0]),
        "energy_final": float(tr.total_energy[-1]),
        "files": [str(path), str(path.with_suffix(".xdmf"))] + [str(p) for p in pngs],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(
        f"jaxrod demo: IBAMR ex4 twisted ring in Navier–Stokes, n = {args.n}, {args.nodes} nodes, "
        f"t1 = {args.t1}"
    )
    print(f"  excess twist {excess:.3f} turns vs Michell threshold (mode 2) {threshold:.3f} turns")
    print(f"  mode-2 amplitude {A2[0]:.3g} -> {A2[-1]:.3g}; growth rate {rate:.4f} per unit time")
    print(f"  writhe reached {Wr[-1]:.3f} (max |Wr| {np.max(np.abs(Wr)):.3f})")
    print(f"  energy (elastic + kinetic) {summary['energy_initial']:.5f} -> {summary['energy_final']:.5f}")
    print(f"  run {run_s:.1f} s, total {summary['total_seconds']:.1f} s; files in {out}/")
    return summary


if __name__ == "__main__":
    main()
