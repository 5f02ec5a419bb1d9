"""The twirling–whirling transition of a rod driven at its base (Wolgemuth, Powers & Goldstein 2000).

A straight elastic rod, clamped at s = 0 to a motor turning at ω about its axis and free at s = L, twirls
(stays straight and spins) below a critical rate and whirls (bends and precesses about the axis) above.
With local resistive drag (ζ for translation, ζ_r for rotation about the tangent) the steady twirling
state carries the twisting moment N(s) = ζ_r ω (L − s), and the small transverse displacement
u = x + iy obeys (the linearization of Kirchhoff's equations, docs/terms.md)

    (ζ − ζ_r ∂_s²) ∂_t u = −A u'''' + i ζ_r ω ((L − s) u'')',
    u(0) = u'(0) = 0,   u''(L) = 0,   A u'''(L) = ζ_r ∂_t u'(L).

The ζ_r ∂_s² terms are the drag on the tilting of the triads, which jaxrod's `Dry` has (its rotational
drag acts on the whole angular velocity) and WPG's model has not; with ε = ζ_r/(ζL²) → 0 the threshold
depends only on Γ = ζ_r ω L²/A. `reference_threshold(eps)` solves the eigenproblem (Chebyshev
collocation) and finds Γ_c where the leading eigenvalue crosses the imaginary axis (a Hopf bifurcation:
the mode precesses at |Im λ|).

The simulation: `jaxrod.Dry(ζ, ζ_r)`, a `Tether` of the base point and a `Motor` on triad 0, a tip
displacement of 10⁻³L as the initial perturbation; the growth rate is the slope of log |u_tip| over the
second part of the run. The sweep over Γ, interpolated to zero growth, gives the measured Γ_c.

    .venv/bin/python scripts/validation/validate_whirl.py            # sweep, convergence checks, figure, JSON
    .venv/bin/python scripts/validation/validate_whirl.py --quick    # the sweep at n = 32 only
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

from jaxrod._reference.whirl import (  # noqa: E402
    A3,
    EPS,
    SETTINGS,
    ZETA,
    A,
    L,
    eigenvalues,
    reference_threshold,
    run,
    zero_crossing,
)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the sweep at n = 32 only")
    p.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "results" / "validate_whirl.json")
    )
    args = p.parse_args()
    start = time.perf_counter()

    Gc0, f0 = reference_threshold(0.0)
    Gce, fe = reference_threshold(EPS)
    Gc0_fine = reference_threshold(0.0, N=80)[0]
    print(f"reference (WPG model, ε → 0): Γ_c = {Gc0:.4f} (N = 80: {Gc0_fine:.4f}), |Im λ| = {f0:.3f}")
    print(f"reference (with tilt drag, ε = {EPS}): Γ_c = {Gce:.4f}, |Im λ| = {fe:.3f}")

    grid = [7.0, 8.0, 8.5, 9.0, 9.5, 11.0]
    print(f"{'Γ':>6} {'ω':>8} {'rate':>9} {'theory':>9} {'|Im λ|':>8} {'theory':>8} {'s':>6}")
    sweep = []
    for G in grid:
        r = run(G)
        lam = eigenvalues(G, EPS)[0]
        r.update(theory_rate=float(lam.real), theory_precession=float(abs(lam.imag)))
        sweep.append(r)
        print(
            f"{G:>6.2f} {r['omega']:>8.1f} {r['rate']:>9.3f} {lam.real:>9.3f} {r['precession']:>8.3f} "
            f"{abs(lam.imag):>8.3f} {r['seconds']:>6.1f}"
        )
    Gc_sim = zero_crossing(grid, [r["rate"] for r in sweep])
    print(
        f"measured Γ_c = {Gc_sim:.4f}: {Gc_sim / Gce - 1:+.2%} from the ε = {EPS} reference, "
        f"{Gc_sim / Gc0 - 1:+.2%} from the ε → 0 one"
    )

    checks = {}
    if not args.quick:
        # Each setting changed alone, at the two sweep points that bracket Γ_c.
        pair = [G for G in grid if abs(G - Gc_sim) < 0.6][:2]
        for name, over in (
            ("n=64", dict(n=64)),
            ("dt/2", dict(dt=5e-4)),
            ("b*4", dict(b=3200.0)),
            ("kr*4", dict(kr=2000.0)),
            ("delta/10", dict(delta=1e-4)),
        ):
            rs = [run(G, **over) for G in pair]
            Gc = zero_crossing(pair, [r["rate"] for r in rs])
            checks[name] = dict(
                Gamma=pair, rates=[r["rate"] for r in rs], Gamma_c=Gc, seconds=sum(r["seconds"] for r in rs)
            )
            print(
                f"  {name:>9}: rates {[round(r['rate'], 3) for r in rs]} → Γ_c = {Gc:.4f} "
                f"({Gc / Gc_sim - 1:+.2%})"
            )

    total = time.perf_counter() - start
    out = dict(
        description="twirling-whirling threshold of a motor-driven clamped-free rod in Dry (local drag)",
        units="L = A = zeta = 1; Gamma = zeta_r omega L^2 / A; rates in A/(zeta L^4)",
        parameters=dict(L=L, A=A, A3=A3, zeta=ZETA, eps=EPS, zeta_r=EPS * ZETA * L**2, **SETTINGS),
        reference=dict(
            Gamma_c_wpg_model=Gc0,
            Gamma_c_wpg_model_N80=Gc0_fine,
            precession_wpg_model=f0,
            Gamma_c_with_tilt_drag=Gce,
            precession_with_tilt_drag=fe,
            published_context="Wolgemuth, Powers & Goldstein, PRL 84, 1623 (2000): Hopf bifurcation "
            "twirling -> whirling in Gamma = zeta_r omega L^2 / A; their number (recalled as about 8.9) was "
            "not retrieved by search, see docs/terms.md",
        ),
        sweep=sweep,
        Gamma_c_measured=Gc_sim,
        rel_diff_vs_tilt_drag_reference=Gc_sim / Gce - 1,
        rel_diff_vs_wpg_model=Gc_sim / Gc0 - 1,
        convergence=checks,
        seconds_total=total,
        machine=platform.platform(),
        jax=jax.__version__,
    )
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(f"total {total:.0f} s; wrote {args.out}")
    figure(out, Path(args.out).with_suffix(".png"))


def figure(out, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    Gs = np.linspace(6.5, 11.5, 60)
    for eps, style, lab in (
        (0.0, "k--", "linear theory, ε → 0 (WPG)"),
        (EPS, "k-", f"linear theory, ε = {EPS}"),
    ):
        lam = [eigenvalues(G, eps)[0] for G in Gs]
        ax[0].plot(Gs, [v.real for v in lam], style, lw=1, label=lab)
        ax[1].plot(Gs, [abs(v.imag) for v in lam], style, lw=1)
    sw = out["sweep"]
    ax[0].plot(
        [r["Gamma"] for r in sw], [r["rate"] for r in sw], "o", color="C0", label="jaxrod, Dry, n = 32"
    )
    ax[1].plot([r["Gamma"] for r in sw], [r["precession"] for r in sw], "o", color="C0")
    ax[0].axhline(0, color="0.7", lw=0.8)
    ax[0].axvline(out["Gamma_c_measured"], color="C0", lw=0.8, ls=":")
    ax[0].set_xlabel("Γ = ζ_r ω L² / A")
    ax[0].set_ylabel("growth rate Re λ  [A/(ζL⁴)]")
    ax[1].set_xlabel("Γ = ζ_r ω L² / A")
    ax[1].set_ylabel("precession rate |Im λ|  [A/(ζL⁴)]")
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
