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

    .venv/bin/python scripts/validate_sediment.py           # line radii (L/h 16, 32) and rings R = 4h, 6h
    .venv/bin/python scripts/validate_sediment.py --quick   # R = 6h, L/h = 32 and 48
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.coupling import hydrodynamic  # noqa: E402
from jaxrod.coupling.hydrodynamic import translational_radius  # noqa: E402
from jaxrod.coupling.ib import interpolate, spread, support  # noqa: E402
from jaxrod.fluid.stokes import stokes_solve  # noqa: E402
from jaxrod.integrate.step import rates  # noqa: E402
from jaxrod.scene import centered  # noqa: E402

HASIMOTO = 2.837297


# ---------------------------------------------------------------------------------------------- theory


def sbt_edgewise_matrix(points: int = 400_000) -> np.ndarray:
    """The Keller–Rubinow non-local integral on the unit ring for the mode-1 fields f_A = (t·x̂)t and
    f_B = (n·x̂)n: [[α_A, α_B], [β_A, β_B]], α the tangential and β the normal coefficient of the
    resulting mode-1 velocity (midpoint rule in the arclength distance; the integrand is bounded)."""

    def frame(th):
        return np.stack([-np.sin(th), np.cos(th), 0 * th], -1), np.stack([np.cos(th), np.sin(th), 0 * th], -1)

    def integral(field, th0):
        sg = (np.arange(points) + 0.5) * 2 * np.pi / points - np.pi
        th = th0 + sg
        T, N = frame(th)
        t0, n0 = (v[0] for v in frame(np.array([th0])))
        R = np.stack([np.cos(th0) - np.cos(th), np.sin(th0) - np.sin(th), 0 * th], -1)
        r = np.linalg.norm(R, axis=1)
        Rh = R / r[:, None]
        f = field(th, T, N)
        f0 = field(np.array([th0]), t0[None], n0[None])[0]
        g = (f + Rh * np.sum(Rh * f, 1)[:, None]) / r[:, None]
        g = g - (f0 + t0 * (t0 @ f0))[None, :] / np.abs(sg)[:, None]
        k = g.sum(0) * (2 * np.pi / points)
        return k @ t0, k @ n0

    def fA(th, T, N):
        return (-np.sin(th))[:, None] * T

    def fB(th, T, N):
        return np.cos(th)[:, None] * N

    # tangential part at θ = π/2 (where t·x̂ = −1), normal part at θ = 0 (where n·x̂ = 1)
    return np.array(
        [
            [-integral(fA, np.pi / 2)[0], -integral(fB, np.pi / 2)[0]],
            [integral(fA, 0.0)[1], integral(fB, 0.0)[1]],
        ]
    )


def sbt_broadside(R: float, a: float, mu: float = 1.0) -> float:
    """U/F broadside: (λ + ½)/(8π²μR), λ = ln(8R/a) (Johnson & Wu 1979)."""
    return (math.log(8 * R / a) + 0.5) / (8 * math.pi**2 * mu * R)


def sbt_edgewise(R: float, a: float, mu: float = 1.0, K: np.ndarray | None = None) -> float:
    """U/F edgewise from the Keller–Rubinow operator with the mode-1 matrix K (module docstring);
    K = None uses the closed form (6λ − 17)/(λ² − 5λ/2 − 1)."""
    lam = math.log(8 * R / a)
    if K is None:
        return (lam**2 - 2.5 * lam - 1) / (math.pi**2 * mu * R * (6 * lam - 17))
    L = 2 * math.log(2 * math.pi * R / a)
    A = np.array([[2 * L - 2 + K[0, 0], K[0, 1]], [K[1, 0], L + 1 + K[1, 1]]])
    coef = np.linalg.solve(A, [8 * math.pi * mu, 8 * math.pi * mu])  # per unit U, R = 1 units
    return 1.0 / (math.pi * R * coef.sum())


# ------------------------------------------------------------------------------------- line radius


_bisect = hydrodynamic._bisect  # the bisection the point radii are measured with


def array_mobility(a: float, L: float, axial: bool, mu: float = 1.0) -> float:
    """U/f of a square array (side L) of cylinders of radius a: transverse or axial (module docstring)."""
    phi = math.pi * a**2 / L**2
    m = -0.5 * math.log(phi) - 0.738 + phi
    return (2 * m if axial else m) / (4 * math.pi * mu)


def line_radius(n: int, cells: int, direction: int, offset=(0.0, 0.0), mu: float = 1.0) -> dict:
    """a_ℓ/c of a periodic line along z (L = n, h = 1) with unit force per length along `direction`
    (0: transverse, 2: axial)."""
    L = float(n)
    grid = jaxrod.Grid(n, L)
    delta = jaxrod.Delta(cells * grid.h)
    z = np.arange(n) + 0.5
    X = jnp.asarray(np.stack([np.full(n, L / 2 + offset[0]), np.full(n, L / 2 + offset[1]), z], -1))
    F = jnp.zeros((n, 3)).at[:, direction].set(1.0)  # force per length 1, Δs = h = 1
    s = support(grid, delta, X)
    U = np.asarray(
        interpolate(grid, delta, stokes_solve(grid, spread(grid, delta, X, F, supp=s), mu), X, supp=s)
    )
    m = float(U[:, direction].mean())
    axial = direction == 2
    a = _bisect(lambda r: array_mobility(r, L, axial, mu) - m, 1e-3, 0.4 * L)
    return {
        "L_over_h": n,
        "c_over_h": cells,
        "axial": axial,
        "offset_h": list(offset),
        "mobility": m,
        "a_over_c": a / delta.width,
    }


# -------------------------------------------------------------------------------------------- rings


_rates = eqx.filter_jit(rates)


def ring_velocity(n: int, R: float, cells: int, force, mu: float = 1.0) -> dict:
    """Mean centerline velocity of a ring of radius R (triads Δs ≈ h) in the box L = n (h = 1) under the
    body force per length `force`, minus that without it (module docstring)."""
    L = float(n)
    grid = jaxrod.Grid(n, L)
    fluid = jaxrod.Stokes(grid, mu, jaxrod.Delta(cells * grid.h))
    M = int(round(2 * math.pi * R))
    rod = centered(jaxrod.ring(M, R, 0), L)
    mod = jaxrod.Moduli(1.0, 100.0)
    f = jnp.asarray(force, dtype=jnp.float64)
    with_f = jaxrod.Scene(rod, mod, fluid, terms=(jaxrod.BodyForce(f),))
    without = jaxrod.Scene(rod, mod, fluid, terms=(jaxrod.BodyForce(0.0 * f),))
    U1, _ = _rates(with_f, rod, 0.0)
    U0, _ = _rates(without, rod, 0.0)
    U = np.asarray(U1 - U0)
    fn = float(np.linalg.norm(np.asarray(force)))
    e = np.asarray(force) / fn
    total = 2 * math.pi * R * fn  # BodyForce: force per length × MΔs = 2πR
    u_par = float(np.mean(U @ e))
    return {
        "L_over_h": n,
        "R_over_h": R,
        "c_over_h": cells,
        "triads": M,
        "force": list(map(float, force)),
        "velocity": u_par,
        "velocity_spread": float(np.std(U @ e) / u_par),
        "cross_velocity": float(np.abs(np.mean(U, 0) - u_par * e).max() / u_par),
        "mobility_box": u_par / total,
        "mobility_corrected": (u_par + HASIMOTO * total / (6 * math.pi * mu * L)) / total,
    }


def compare(rows: list[dict], a_line: float, a_point: float, K) -> dict:
    """Measured (corrected, largest box) against slender-body theory with a_ℓ and with a_t."""
    out = {}
    for mode, fun in (("broadside", sbt_broadside), ("edgewise", lambda R, a: sbt_edgewise(R, a, K=K))):
        for R in sorted({r["R_over_h"] for r in rows}):
            sel = sorted(
                (r for r in rows if r["R_over_h"] == R and r["mode"] == mode), key=lambda r: r["L_over_h"]
            )
            if not sel:
                continue
            corr = [r["mobility_corrected"] for r in sel]
            m = corr[-1]
            out[f"{mode}_R{R:g}"] = {
                "boxes": [r["L_over_h"] for r in sel],
                "mobility_corrected": corr,
                "box_spread": float((max(corr) - min(corr)) / m),
                "eps_line": a_line / R,
                "sbt_line_radius": fun(R, a_line),
                "ratio_line_radius": m / fun(R, a_line),
                "sbt_point_radius": fun(R, a_point),
                "ratio_point_radius": m / fun(R, a_point),
            }
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="R = 6h, L/h = 32 and 48")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "validate_sediment.json"))
    args = p.parse_args()
    from benchmarking import machine_info, write_json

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
