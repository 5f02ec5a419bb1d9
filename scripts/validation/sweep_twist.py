"""Michell's instability swept over excess twist: one ensemble, the threshold from the growth rates.

A twisted ring with ex4's moduli (a = 0.3, a3 = 0.2, b = 54; R = 2.5 in a box L = 10 of Stokes fluid,
μ = 0.01) of `--nodes` nodes on an n³ grid, with 3 turns of twist. The excess twist Tw − κ₃R takes
`--members` values spanning ±`--width` around Michell's threshold √3·a/a3 = 2.598 turns (varied through
the intrinsic twist κ₃ of eq. 70); all members run in one `jaxrod.ensemble` call. For each, the mode-2
amplitude's exponential growth rate σ is fitted (`diagnostics.growth_rate` over the last three quarters
of the run), and the threshold is the zero crossing of σ against excess twist (linear interpolation
between the two members that bracket it). It is compared with the discrete linear-stability threshold
of the same ring (`jaxrod.michell_threshold`: relaxed circle, lowest eigenvalue of the reduced Hessian
H) and with the continuum value `analytic.michell_twist`.

**Why the two thresholds coincide.** Stokes flow moves the rod with velocities linear in its loads,
(U, W) = M·(−∂E/∂X, −∂E/∂Ω) with a symmetric positive semi-definite mobility M (spread, Stokes solve,
interpolate; eqs. 93–98). About an equilibrium the dynamics are δẋ = −M·H·δx, and M·H has as many
negative eigenvalues as H (M^½·H·M^½ is congruent to H), so σ changes sign exactly where the lowest
eigenvalue of H does; at the threshold the critical pair of H (cos 2θ and sin 2θ) is the null space of
M·H. `tests/statics/test_threshold_agreement.py` asserts the agreement to 0.5% at CI size.

**How the members start** (`--start`):

- `critical` (default): each member's relaxed circle (`jaxrod.relax`, the equilibrium whose Hessian
  `michell_threshold` diagonalizes) perturbed along the critical eigenpair of H (`jaxrod.stability`),
  oriented so that its out-of-plane displacement is ∝ cos 2θ, and scaled to a largest out-of-plane
  displacement `--amplitude`. Near the threshold that is (nearly) the unstable eigenvector of −M·H, and
  at the threshold exactly, so the transients it excites vanish where σ does and cannot move the zero.
- `bump`: the unrelaxed circle with the bump z = amplitude·cos 2θ (`jaxrod.ring(..., perturbation=)`),
  what this script did before issue 16. The bump is not the unstable mode: it also excites slowly
  decaying stable mode-2 modes, and over t ∈ [4, 16] the fit measures their transient, not σ (at the
  linear threshold, 2.639 turns, it gave −0.0096 and the local slope was still −0.005 at t = 40); its zero
  crossing lands 2% high, at 2.691 turns. (Relaxing the circle first changes nothing: the mismatch is the
  perturbation's shape, not the base state.)

Writes `<out>.json`, `<out>.png` (growth rate against excess twist) and `<out>.h5` (the ensemble:
`jaxrod.io.save_ensemble`), `<out>` = `sweep_twist` in `scripts/results/`. Usage:
`python scripts/validation/sweep_twist.py [--members 16] [--n 16] [--nodes 48] [--t1 16] [--width 0.3]
[--start critical]`.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import diagnostics, presets  # noqa: E402
from jaxrod._reference.results import machine_info, write_json  # noqa: E402
from jaxrod.rod import tangent  # noqa: E402
from jaxrod.scene import centered  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TWIST, R, A, A3, B = 3, 2.5, 0.3, 0.2, 54.0


def zero_crossing(x, y):
    """x where y first changes sign from negative to positive (linear interpolation), or nan."""
    idx = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if not idx.size:
        return float("nan")
    i = int(idx[0])
    return float(x[i] - y[i] * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))


def critical_start(ring0, moduli, amplitude):
    """`(rod, lowest eigenvalue)`: the relaxed `ring0` (centred at the origin) perturbed along the lowest
    eigenpair of the reduced Hessian, the member of the pair closest to δz = cos 2θ (its projection onto
    the pair), scaled to a largest out-of-plane displacement `amplitude`."""
    eq = jaxrod.relax(ring0, moduli)
    st = jaxrod.stability(eq, moduli, spin=True)
    theta = jnp.arctan2(eq.X[:, 1], eq.X[:, 0])
    p = jnp.zeros(tangent.n_dof(eq)).at[2 : 3 * eq.X.shape[0] : 3].set(jnp.cos(2 * theta))
    V = st.modes[:2]  # the degenerate pair (cos 2θ, sin 2θ) of the ring's discrete rotations
    v = V.T @ (V @ p)
    dz = tangent.split(eq, v)[0][:, 2]
    return tangent.perturb(eq, amplitude * v / jnp.max(jnp.abs(dz))), float(st.eigenvalues[0])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=int, default=16)
    p.add_argument("--n", type=int, default=16)
    p.add_argument("--nodes", type=int, default=48)
    p.add_argument("--t1", type=float, default=16.0)
    p.add_argument("--dt", type=float, default=0.004)
    p.add_argument("--width", type=float, default=0.3, help="relative half-width of the twist window")
    p.add_argument("--amplitude", type=float, default=0.01, help="largest out-of-plane displacement")
    p.add_argument("--start", choices=("critical", "bump"), default="critical")
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "sweep_twist")
    args = p.parse_args()

    t0 = time.perf_counter()
    disc = jaxrod.michell_threshold(args.nodes, R, A, A3, B, twist=TWIST)
    t_disc = time.perf_counter() - t0
    cfg = presets.config("michell", model="stokes", n=args.n, nodes=args.nodes, twist=TWIST, dt=args.dt)
    cfg["amplitude"] = args.amplitude
    scene = presets.build(cfg)  # with the bump (`--start bump`)
    analytic = float(jaxrod.analytic.michell_twist(A, A3, 2))
    excess = analytic * np.linspace(1 - args.width, 1 + args.width, args.members)
    kappa3 = (TWIST - excess) / R
    batch = {"kappa3": jnp.asarray(kappa3)}
    lowest = np.full(args.members, np.nan)
    t0 = time.perf_counter()
    if args.start == "critical":
        ring0 = jaxrod.ring(args.nodes, R, TWIST)
        rods = []
        for i, k3 in enumerate(kappa3):
            m = eqx.tree_at(lambda mm: mm.kappa, scene.moduli, scene.moduli.kappa.at[2].set(k3))
            rod, lowest[i] = critical_start(ring0, m, args.amplitude)
            rods.append(centered(rod, cfg["length"]))
        batch["rod"] = jax.tree.map(lambda *x: jnp.stack(x), *rods)
    t_start = time.perf_counter() - t0
    every = max(1, round(args.t1 / args.dt / 32))
    t0 = time.perf_counter()
    ens = jaxrod.ensemble(scene, batch, args.t1, args.dt, save_every=every)
    jax.block_until_ready(ens.X)
    wall = time.perf_counter() - t0
    t = np.asarray(ens.t[0])
    nb, nt = ens.X.shape[:2]
    amp = diagnostics.mode_series(ens.X.reshape((nb * nt,) + ens.X.shape[2:]), (2,)).reshape(nb, nt)
    rates = np.array([diagnostics.growth_rate(t, a, skip=0.25) for a in amp])
    sim = zero_crossing(excess, rates)
    rel = (sim - disc.excess_twist) / disc.excess_twist
    print(
        f"{args.members} members, n = {args.n}, {args.nodes} nodes, t1 = {args.t1}, start {args.start}: "
        f"ensemble {wall:.1f} s, starts {t_start:.1f} s, linear threshold {t_disc:.1f} s"
    )
    for ex, r, lam in zip(excess, rates, lowest):
        print(f"  excess twist {ex:6.3f} turns: mode-2 growth rate {r:+.5f}, lowest eigenvalue {lam:+.3e}")
    print(
        f"threshold: simulation {sim:.4f}, discrete linear stability {disc.excess_twist:.4f} "
        f"(mode {disc.mode}; relative difference {rel:+.2e}), continuum {analytic:.4f} turns"
    )

    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(excess, rates, "o-", label=f"simulation (mode-2 growth rate, start: {args.start})")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(sim, color="C0", ls=":", label=f"zero crossing {sim:.4f}")
    ax.axvline(disc.excess_twist, color="C1", ls="--", label=f"linear stability {disc.excess_twist:.4f}")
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
        {
            "excess_twist": excess,
            "kappa3": kappa3,
            "growth_rate": rates,
            "mode2_amplitude": amp,
            "lowest_hessian_eigenvalue": lowest,
        },
        {
            "scene": "michell (Stokes)",
            "n": args.n,
            "nodes": args.nodes,
            "t1": args.t1,
            "dt": args.dt,
            "start": args.start,
            "amplitude": args.amplitude,
        },
    )
    print(f"wrote {args.out.with_suffix('.h5')}")
    write_json(
        args.out.with_suffix(".json"),
        {
            "machine": machine_info(),
            "settings": vars(args) | {"out": args.out.name, "save_every": every},
            "excess_twist": excess.tolist(),
            "growth_rate": rates.tolist(),
            "lowest_hessian_eigenvalue": lowest.tolist() if args.start == "critical" else None,
            "threshold_simulation": sim,
            "threshold_linear_stability": disc.excess_twist,
            "threshold_mode": disc.mode,
            "threshold_continuum": analytic,
            "relative_difference_simulation_vs_linear": rel,
            "relative_difference_simulation_vs_continuum": (sim - analytic) / analytic,
            "wall_s_including_compile": wall,
            "wall_s_starts": t_start,
            "wall_s_linear_threshold": t_disc,
        },
    )


if __name__ == "__main__":
    main()
