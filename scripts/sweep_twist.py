"""Michell's instability swept over excess twist: one ensemble, the threshold from the growth rates.

A twisted ring with ex4's moduli (a = 0.3, a3 = 0.2, b = 54; R = 2.5 in a box L = 10 of Stokes fluid,
μ = 0.01) of `--nodes` nodes on an n³ grid, with 3 turns of twist and a mode-2 perturbation of amplitude
0.01. The excess twist Tw − κ₃R takes `--members` values spanning ±`--width` around Michell's threshold
√3·a/a3 = 2.598 turns (varied through the intrinsic twist κ₃); all members run in one
`jaxrod.ensemble` call. For each, the mode-2 amplitude's exponential growth rate is fitted
(`diagnostics.growth_rate`), and the threshold is the zero crossing of the growth rate against excess
twist (linear interpolation between the two members that bracket it). It is compared with the discrete
linear-stability threshold of the same ring (`jaxrod.michell_threshold`: relaxed circle, lowest Hessian
eigenvalue) and with the continuum value `analytic.michell_twist`.

Writes `scripts/results/sweep_twist.json`, `.png` (growth rate against excess twist) and `.h5` (the
ensemble: `jaxrod.io.save_ensemble`). Usage: `python scripts/sweep_twist.py [--members 16] [--n 16]
[--nodes 48] [--t1 16] [--width 0.3]`.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import diagnostics, presets  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TWIST, R = 3, 2.5


def zero_crossing(x, y):
    """x where y first changes sign from negative to positive (linear interpolation), or nan."""
    idx = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if not idx.size:
        return float("nan")
    i = int(idx[0])
    return float(x[i] - y[i] * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=int, default=16)
    p.add_argument("--n", type=int, default=16)
    p.add_argument("--nodes", type=int, default=48)
    p.add_argument("--t1", type=float, default=16.0)
    p.add_argument("--dt", type=float, default=0.004)
    p.add_argument("--width", type=float, default=0.3, help="relative half-width of the twist window")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "sweep_twist")
    args = p.parse_args()

    cfg = presets.config("michell", model="stokes", n=args.n, nodes=args.nodes, twist=TWIST, dt=args.dt)
    scene = presets.build(cfg)
    analytic = float(jaxrod.analytic.michell_twist(0.3, 0.2, 2))
    excess = analytic * np.linspace(1 - args.width, 1 + args.width, args.members)
    kappa3 = (TWIST - excess) / R
    every = max(1, round(args.t1 / args.dt / 16))
    t0 = time.perf_counter()
    ens = jaxrod.ensemble(scene, {"kappa3": jnp.asarray(kappa3)}, args.t1, args.dt, save_every=every)
    jax.block_until_ready(ens.X)
    wall = time.perf_counter() - t0
    t = np.asarray(ens.t[0])
    amp = np.stack([diagnostics.mode_series(ens.member(i), (2,))[:, 0] for i in range(args.members)])
    rates = np.array([diagnostics.growth_rate(t, a, skip=0.25) for a in amp])
    sim = zero_crossing(excess, rates)
    disc = jaxrod.michell_threshold(args.nodes, R, 0.3, 0.2, 54.0, twist=TWIST)
    print(f"{args.members} members, n = {args.n}, {args.nodes} nodes, t1 = {args.t1}: {wall:.1f} s")
    for ex, r in zip(excess, rates):
        print(f"  excess twist {ex:6.3f} turns: mode-2 growth rate {r:+.5f}")
    print(
        f"threshold: simulation {sim:.4f}, discrete linear stability {disc.excess_twist:.4f} "
        f"(mode {disc.mode}), continuum {analytic:.4f} turns"
    )

    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(excess, rates, "o-", label="simulation (mode-2 growth rate)")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(sim, color="C0", ls=":", label=f"zero crossing {sim:.3f}")
    ax.axvline(disc.excess_twist, color="C1", ls="--", label=f"linear stability {disc.excess_twist:.3f}")
    ax.axvline(analytic, color="C2", ls="-.", label=f"Michell √3·a/a₃ = {analytic:.3f}")
    ax.set_xlabel("excess twist Tw − κ₃R (turns)")
    ax.set_ylabel("growth rate")
    ax.set_title(f"Stokes, n = {args.n}, {args.nodes} nodes, {args.members} members")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"), dpi=120)
    print(f"wrote {args.out.with_suffix('.png')}")
    jaxrod.io.save_ensemble(
        args.out.with_suffix(".h5"),
        ens,
        {"excess_twist": excess, "kappa3": kappa3, "growth_rate": rates, "mode2_amplitude": amp},
        {"scene": "michell (Stokes)", "n": args.n, "nodes": args.nodes, "t1": args.t1, "dt": args.dt},
    )
    print(f"wrote {args.out.with_suffix('.h5')}")
    write_json(
        args.out.with_suffix(".json"),
        {
            "machine": machine_info(),
            "settings": vars(args) | {"out": args.out.name, "save_every": every},
            "excess_twist": excess.tolist(),
            "growth_rate": rates.tolist(),
            "threshold_simulation": sim,
            "threshold_linear_stability": disc.excess_twist,
            "threshold_mode": disc.mode,
            "threshold_continuum": analytic,
            "relative_difference_simulation_vs_linear": (sim - disc.excess_twist) / disc.excess_twist,
            "relative_difference_simulation_vs_continuum": (sim - analytic) / analytic,
            "wall_s_including_compile": wall,
        },
    )


if __name__ == "__main__":
    main()
