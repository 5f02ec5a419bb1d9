"""The twirling–whirling transition of a rod driven at its base (Wolgemuth, Powers & Goldstein 2000).

A straight elastic rod, clamped at s = 0 to a motor turning at ω about its axis and free at s = L, twirls
(stays straight and spins) below a critical rate and whirls (bends and precesses about the axis) above.
With local resistive drag (ζ for translation, ζ_r for rotation about the tangent) the steady twirling
state carries the twisting moment N(s) = ζ_r ω (L − s), and the small transverse displacement
u = x + iy obeys (the linearization of Kirchhoff's equations, docs/validation-whirl.md)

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

    .venv/bin/python scripts/validate_whirl.py            # sweep, convergence checks, figure, JSON
    .venv/bin/python scripts/validate_whirl.py --quick    # the sweep at n = 32 only
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

import jaxrod  # noqa: E402

# The simulated rod, in units L = A = ζ = 1 (time in bending times ζL⁴/A).
L, A, A3 = 1.0, 1.0, 1.0
ZETA, EPS = 1.0, 0.02  # ζ_r = ε ζ L²: thin-rod values are ε ~ 10⁻³; 0.02 keeps ω_c = Γ_c/ε moderate
SETTINGS = dict(n=32, b=800.0, kr=500.0, k=1e4, dt=1e-3, t1=0.6, fit_from=0.25, delta=1e-3)
OFFSET = np.array([2.0, 2.0, 0.0])  # the base point (any: Dry has no box)


# --------------------------------------------------------------------------------------------------
# The reference: linear stability of the twirling state (NumPy).


def _cheb(N):
    """Chebyshev differentiation matrix and points on [−1, 1] (Trefethen, Spectral Methods in MATLAB)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    dX = x[:, None] - x[None, :]
    D = np.outer(c, 1 / c) / (dX + np.eye(N + 1))
    return D - np.diag(D.sum(1)), x


def eigenvalues(Gamma, eps=0.0, N=48):
    """The eigenvalues λ (units A/(ζL⁴)) of the linearized twirling rod at Γ = ζ_r ω L²/A, ε = ζ_r/(ζL²),
    sorted by decreasing real part (module docstring; finite ones only)."""
    D, x = _cheb(N)
    s = (1 - x) / 2  # s = 0 (the clamp) at x = 1, s = 1 (the free end) at x = −1
    D1 = -2 * D
    D2 = D1 @ D1
    D3, D4 = D2 @ D1, D2 @ D2
    eye = np.eye(N + 1)
    Lop = (-D4 + 1j * Gamma * (D1 @ np.diag(1 - s) @ D2)).astype(complex)
    Bop = (eye - eps * D2).astype(complex)
    i0, i1 = 0, N  # rows replaced by the boundary conditions: 0, 1 at the clamp, N, N − 1 at the free end
    for row, op, bop in (
        (i0, eye[i0], 0.0),  # u(0) = 0
        (i0 + 1, D1[i0], 0.0),  # u'(0) = 0
        (i1, D2[i1], 0.0),  # u''(L) = 0
        (i1 - 1, D3[i1], eps * D1[i1]),  # u'''(L) = ε λ u'(L)
    ):
        Lop[row], Bop[row] = op, bop
    lam = scipy.linalg.eig(Lop, Bop, right=False)
    lam = lam[np.isfinite(lam) & (np.abs(lam) < 1e8)]
    return lam[np.argsort(-lam.real)]


def reference_threshold(eps=0.0, N=48):
    """`(Γ_c, |Im λ| at Γ_c)`: the Hopf threshold of the linearized twirling rod and the precession rate
    of the critical mode (units A/(ζL⁴))."""
    Gc = brentq(lambda G: eigenvalues(G, eps, N)[0].real, 6.0, 11.0, xtol=1e-7)
    return Gc, abs(eigenvalues(Gc, eps, N)[0].imag)


# --------------------------------------------------------------------------------------------------
# The simulation (jaxrod, Dry).


def whirl_scene(Gamma, *, n, b, kr, k, delta, eps=EPS, fluid=None):
    """The motor-driven rod at Γ: `(scene, ω)`. Its tip is displaced by δL in x along u = δ (s/L)²
    (the triads are left along z: the shear this leaves relaxes at rate ~4b/(ζΔs²), in the start-up)."""
    rod = jaxrod.straight(n, L)
    s = np.asarray(rod.X[:, 2])
    X = np.asarray(rod.X) + OFFSET
    X[:, 0] += delta * L * (s / L) ** 2
    rod = jaxrod.Rod(jnp.asarray(X), rod.D, rod.ds, closed=False)
    omega = Gamma * A / (eps * ZETA * L**2)
    motor = jaxrod.Motor(0, omega, kr, rod_at=rod)
    tether = jaxrod.Tether((0,), jnp.asarray(X[:1]), k)
    fluid = jaxrod.Dry(ZETA, eps * ZETA * L**2) if fluid is None else fluid
    return jaxrod.Scene(rod, jaxrod.Moduli([A, A, A3], b), fluid, terms=(motor, tether)), omega


def tip_signal(tr):
    """u_tip(t) = x + iy of the free end relative to the axis."""
    X = np.asarray(tr.X)
    return (X[:, -1, 0] - OFFSET[0]) + 1j * (X[:, -1, 1] - OFFSET[1])


def growth(t, u, fit_from):
    """`(Re λ, |Im λ|)`: least-squares slopes of log|u| and of the unwrapped phase of u, t ≥ fit_from."""
    sel = t >= fit_from
    rate = np.polyfit(t[sel], np.log(np.abs(u[sel])), 1)[0]
    freq = np.polyfit(t[sel], np.unwrap(np.angle(u[sel])), 1)[0]
    return float(rate), float(abs(freq))


def run(Gamma, **over):
    """Simulate at Γ with `SETTINGS` (overridden by `over`): a dict of the growth rate, the precession rate,
    the motor's lag and the wall time."""
    cfg = {**SETTINGS, **over}
    scene, omega = whirl_scene(Gamma, n=cfg["n"], b=cfg["b"], kr=cfg["kr"], k=cfg["k"], delta=cfg["delta"])
    steps = round(cfg["t1"] / cfg["dt"])
    t0 = time.perf_counter()
    tr = jaxrod.simulate(
        scene, steps * cfg["dt"], cfg["dt"], save_every=10, progress=False, stepper=jaxrod.RKC(max_stages=600)
    )
    wall = time.perf_counter() - t0
    t, u = np.asarray(tr.t), tip_signal(tr)
    rate, freq = growth(t, u, cfg["fit_from"])
    return dict(
        Gamma=Gamma, omega=omega, rate=rate, precession=freq, tip_final=float(abs(u[-1])), seconds=wall
    )


def zero_crossing(G, r):
    """Γ where the growth rate crosses zero: linear interpolation between the bracketing sweep points."""
    G, r = np.asarray(G), np.asarray(r)
    j = int(np.nonzero((r[:-1] < 0) & (r[1:] >= 0))[0][0])
    return float(G[j] - r[j] * (G[j + 1] - G[j]) / (r[j + 1] - r[j]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the sweep at n = 32 only")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "validate_whirl.json"))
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
            "not retrieved by search, see docs/validation-whirl.md",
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
