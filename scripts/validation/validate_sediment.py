"""Sedimenting ring: a slender immersed ring under a uniform `jaxrod.BodyForce`, broadside (force along
its axis) and edgewise (force in its plane), against slender-body theory for a torus.

**References.** Johnson & Wu (J. Fluid Mech. 95:263, 1979) solve the slender torus (centerline radius R,
cross-section radius a, λ = ln(8R/a)) by slender-body theory. Broadside, the force per unit length is
uniform and the drag is

    F = 8π²μRU / (λ + ½).                                                           (broadside)

Edgewise the force density has a tangential and a normal part, both of Fourier mode 1 along the ring.
This script derives both from the Keller–Rubinow slender-body operator (J. Fluid Mech. 75:705, 1976)
for a closed curve, 8πμU = [L(I + tt) + (I − 3tt)]f + ∮[(I + R̂R̂)f(s′)/|R| − (I + tt)f(s)/|s − s′|]ds′
with L = 2 ln(2πR/a): the integral is 2 ln(4/π) f for the uniform broadside f (which gives the formula
above), and for the mode-1 fields f = A(t·x̂)t + B(n·x̂)n it is the 2×2 matrix [[−5.0337, 4], [4,
−1.5169]] (evaluated numerically in `sbt_edgewise_matrix`), so that with A, B from
[[2L − 2 − 5.0337, 4], [4, L + 1 − 1.5169]](A, B) = 8πμU(1, 1) the edgewise drag is F = πR(A + B):

    F = π²μRU (6λ − 17)/(λ² − 5λ/2 − 1) = 6π²μRU/(λ + ⅓) + O(λ⁻³)              (edgewise)

(the entries are −6 − 4 ln(π/4), 4, 4 and −2 − 2 ln(π/4) to 1e-9, so the diagonal is 4λ − 8 and 2λ − 1). The
pages and documentation stores searched for this work did not hold Johnson & Wu's text, so the edgewise
constant is the one derived here from Keller–Rubinow; the broadside formula is the one quoted from
Johnson & Wu in the literature. Slender-body theory for a torus is accurate to O(ε² ln ε), ε = a/R.

**Which radius.** The immersed ring is a line of regularized point forces, not a no-slip torus. Its
cross-section radius is measured here as the *translational line radius* a_ℓ of the delta: a straight
periodic line of uniform force density f along z (Δs = h, an exact partition of unity, so the problem is
two-dimensional) in a box of side L is a square array of cylinders, whose dilute-limit mobility is
(Hasimoto 1959; Sangani & Acrivos, Int. J. Multiphase Flow 8:193, 1982)

    transverse:  4πμU/f = −½ ln φ − 0.738 + φ,      axial:  4πμU/f = −ln φ − 1.476 + 2φ,   φ = πa²/L²

(the axial one is twice the transverse one for a line whose cross-section has the square's symmetry: the
k-sum of (1 − k_x²/k²)/k² is half that of 1/k²). Inverting them gives a_ℓ for each direction; its
independence of L (16h, 32h) checks the constants. a_ℓ is neither the point translational radius
a_t of `jaxrod.coupling.hydrodynamic` (a sphere's, Hasimoto's cubic array) nor the rotational line radius
of `validate_twirl.py`; the slender-body comparison uses a_ℓ, and the script also reports what a_t would
predict.

**Periodic box.** `jaxrod.stokes_solve` drops the mean force (a uniform pressure gradient balances it),
so the ring moves relative to the zero-mean fluid velocity: with its images it is a cubic array of rings.
To O(1/L) the correction is that of any body of total force F in Hasimoto's cubic array,
U_∞ = U_L + 2.837297 F/(6πμL) (the regular part of the periodic Stokeslet at the origin, isotropic for a
cubic lattice, independent of the body's shape); the next term is O((R/L)³) relative. The ring is
measured at L = 32h, 48h, 64h at fixed h and R, corrected, and the corrected values are compared (their
spread bounds the O((R/L)³) remainder). U is the mean over the centerline points of the instantaneous
velocity of the undeformed ring from `jaxrod.integrate.step.rates` (slender-body theory's quantity),
minus that of the same ring without the body force (the elastic loads of the discrete ring are not zero;
Stokes flow is linear, so the difference is exactly the response to the body force).

Writes `scripts/results/validate_sediment.json`.

    .venv/bin/python scripts/validation/validate_sediment.py          # line radii, rings R = 4h, 6h
    .venv/bin/python scripts/validation/validate_sediment.py --quick  # R = 6h, L/h = 32 and 48
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod._reference.sediment import compare, line_radius, ring_velocity, sbt_edgewise_matrix  # noqa: E402
from jaxrod.coupling.hydrodynamic import translational_radius  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="R = 6h, L/h = 32 and 48")
    p.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "results" / "validate_sediment.json")
    )
    args = p.parse_args()
    from jaxrod._reference.results import machine_info, write_json

    t0 = time.perf_counter()
    cells = 1
    K = sbt_edgewise_matrix()
    print(f"Keller–Rubinow mode-1 matrix: {np.array2string(K, precision=6)}")
    lines = []
    for n in (32,) if args.quick else (16, 32):
        for d in (0, 2):
            r = line_radius(n, cells, d)
            lines.append(r)
            print(
                f"line radius L/h={n:>3} {'axial' if d == 2 else 'transverse':>10}: a/c = {r['a_over_c']:.5f}"
            )
    if not args.quick:
        for off in ((0.5, 0.5),):
            for d in (0, 2):
                r = line_radius(32, cells, d, off)
                lines.append(r)
                kind = "axial" if d == 2 else "transverse"
                print(f"line radius offset {off} {kind}: a/c = {r['a_over_c']:.5f}")
    a_line = float(np.mean([r["a_over_c"] for r in lines if r["L_over_h"] == 32])) * cells
    a_point = translational_radius(jaxrod.Grid(32, 32.0), jaxrod.Delta(float(cells)), np.full(3, 16.0))
    print(f"a_line = {a_line:.5f} h; point a_t = {a_point:.5f} h")

    rows = []
    radii, boxes = ((6.0,), (32, 48)) if args.quick else ((4.0, 6.0), (32, 48, 64))
    for R in radii:
        for n in boxes:
            if 2 * R + 8 > n:
                continue
            for mode, force in (("broadside", (0.0, 0.0, -1.0)), ("edgewise", (-1.0, 0.0, 0.0))):
                t = time.perf_counter()
                r = ring_velocity(n, R, cells, force)
                r["mode"] = mode
                r["seconds"] = time.perf_counter() - t
                rows.append(r)
                print(
                    f"R={R:g} L/h={n:>3} {mode:>9}: U/F box {r['mobility_box']:.6f}, corrected "
                    f"{r['mobility_corrected']:.6f} (spread {r['velocity_spread']:.1e}) {r['seconds']:.0f} s"
                )
    cmp = compare(rows, a_line, a_point, K)
    for k, v in cmp.items():
        print(
            f"{k}: measured/SBT(a_ℓ) = {v['ratio_line_radius']:.4f}, "
            f"/SBT(a_t) = {v['ratio_point_radius']:.4f}, "
            f"box spread {v['box_spread']:.1e}, ε = {v['eps_line']:.3f}"
        )
    out = {
        "machine": machine_info(),
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "kernel": "peskin4",
        "c_over_h": cells,
        "keller_rubinow_mode1_matrix": K.tolist(),
        "line_radius": lines,
        "a_line_h": a_line,
        "a_point_h": a_point,
        "rings": rows,
        "comparison": cmp,
        "wall_s": time.perf_counter() - t0,
    }
    write_json(Path(args.out), out)


if __name__ == "__main__":
    main()
