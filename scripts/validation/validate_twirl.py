"""Twirling: the couple per unit length that turns a straight immersed rod about its axis in Stokes flow.

A cylinder of radius a turning at ω about its axis in unbounded Stokes flow (u_θ = ωa²/r, irrotational
outside it) needs the couple per unit length n = 4πμa²ω. An immersed rod has no surface; the couples of
its triads are spread with δ_c (eq. 98) and the triads turn with the interpolated ½∇_h×u (eq. 95), so
n/Ω defines the *rotational line radius* a_ℓ of the delta. This script measures it.

**Direct (linear response).** A line of point couples N_p = nΔs ẑ along z, spanning the periodic box
(Δs = h, or c: both partitions of unity along z, so the spread line is exactly uniform and the problem
exactly two-dimensional), is spread with `spread_couple`, the Stokes problem is solved with
`stokes_solve` and Ω_p is interpolated with `angular_velocity` (eqs. 95, 98).

**Periodic images.** Curling the Stokes equations gives, for the z-vorticity ω_z of a line couple n,
μ∇²ω_z = ½n∇²δ₂ (δ₂ the delta's cross-section), so ω_z = (n/2μ)(δ₂ − 1/L²): a periodic field has zero
mean vorticity, and the images of a rotlet line are exactly a uniform counter-rotation −n/(4μL²) of the
fluid. Ω = ½⟨ω_z⟩_δ = (n/4μ)(Σδ₂²h² − 1/L²) in the continuum, so with φ = πa²/L² (the area fraction)

    n = 4πμ a_ℓ² Ω / (1 − φ),

which is also the leading periodic correction for a no-slip cylinder of radius a in a square array
(near it, u_θ = Γ/(2πr) − Γr/(2L²), so ωa = Γ(1 − φ)/(2πa)). Inverting it gives a_ℓ independent of L
to 1e-5 here (the uncorrected n/(4πμΩ) changes by 2 % from L = 16h to 64h at c = h).

**Continuum limit.** For c/h → ∞ the discrete curl and Laplacian commute to the continuum ones, and
Σ δ₂² h² → ∫δ₂² = (∫φ²)²/c² = (3/8)²/c² for Peskin's 4-point kernel (Σφ² = 3/8, also ∫φ² = 3/8), so
a_ℓ/c → 8/(3√π) = 1.50451. At finite c/h the 7-point Laplacian and the wide (central-difference)
Laplacian of ∇_h×∇_h× differ; the measured a_ℓ/c converges to the limit at second order in h/c.

The rotational line radius a_ℓ is *not* the point rotational radius a_r of
`jaxrod.coupling.hydrodynamic` (`jaxrod.scene.ROTATIONAL_RADIUS`, Ω = T/(8πμa_r³) for one point couple):
that is a sphere's rotlet, this a cylinder's; both are properties of δ_c in units of c, and they differ.

**Dynamical check.** A straight open rod of M triads spanning the box along z (its two end points one
rod length apart, i.e. at the same place of the periodic box: an effectively infinite rod) with a
`jaxrod.Motor` on every triad (rate ω about z, stiffness k_r) is integrated with `jaxrod.RKC` from rest
to the steady state. There every triad turns at ω, lagging its target by φ_lag with
k_r sin φ_lag = the couple per triad, so the motor couple per unit length is k_r sin φ_lag/Δs, compared
with 4πμa_ℓ²ω/(1 − φ) from the direct a_ℓ.

Writes `scripts/results/validate_twirl.json`.

    .venv/bin/python scripts/validation/validate_twirl.py          # c/h = 1, 2, 3; L/h = 16, 32, 64; offsets
    .venv/bin/python scripts/validation/validate_twirl.py --quick  # L/h = 32 only
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)


import jaxrod  # noqa: E402
from jaxrod._reference.twirl import CONTINUUM, convergence, measure, motor_check  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="L/h = 32 only, no offsets")
    p.add_argument("--no-motor", action="store_true", help="skip the dynamical check")
    p.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "results" / "validate_twirl.json")
    )
    args = p.parse_args()
    from jaxrod._reference.results import machine_info, write_json

    t_start = time.perf_counter()
    boxes = (32,) if args.quick else (16, 32, 64)
    rows = []
    print(f"{'c/h':>4} {'L/h':>4} {'offset':>11} {'ds/h':>5} {'a/c':>9} {'uncorr.':>9} {'spread':>9}")
    cases = [(c, L, (0.0, 0.0), 1.0) for c in (1, 2, 3) for L in boxes if L >= 8 * c]
    if not args.quick:
        cases += [(c, 32, off, 1.0) for c in (1, 2, 3) for off in ((0.25, 0.0), (0.5, 0.5), (0.5, 0.25))]
        # Δs = c: also a partition of unity along z (L/Δs must be an integer: L = 48h)
        cases += [(c, 48, (0.0, 0.0), float(c)) for c in (1, 2, 3)]
    for c, L, off, dsc in cases:
        r = measure(L, c, off, dsc)
        rows.append(r)
        print(
            f"{c:>4} {L:>4} {str(off):>11} {dsc:>5g} {r['a_over_c']:>9.5f} {r['a_over_c_uncorrected']:>9.5f} "
            f"{r['omega_spread']:>9.2e}"
        )
    conv = convergence(rows)
    print(
        f"continuum limit 8/(3√π) = {CONTINUUM:.5f}; a/c − limit = {conv['error']}; orders {conv['orders']}"
    )
    offsets = {}
    for c in (1, 2, 3):
        vals = [
            r["a_over_c"] for r in rows if r["c_over_h"] == c and r["L_over_h"] == 32 and r["ds_over_h"] == 1
        ]
        offsets[str(c)] = [min(vals), max(vals)]
    out = {
        "machine": machine_info(),
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "kernel": "peskin4",
        "line_radius": rows,
        "convergence": conv,
        "subgrid_range": offsets,
        "point_rotational_radius": list(jaxrod.scene.ROTATIONAL_RADIUS["peskin4"]),
    }
    if not args.no_motor:
        m = motor_check()
        out["motor"] = m
        print(
            f"motor: couple/length {m['couple_per_length_motor']:.5f} vs 4πμa²ω/(1−φ) "
            f"{m['couple_per_length_predicted']:.5f} ({m['relative_difference']:+.2e}); final rate "
            f"{m['rate_final_mean']:.6f} (ω = {m['omega']}); {m['seconds']:.0f} s"
        )
    out["wall_s"] = time.perf_counter() - t_start
    write_json(Path(args.out), out)


if __name__ == "__main__":
    main()
