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

    .venv/bin/python scripts/validate_twirl.py            # c/h = 1, 2, 3; L/h = 16, 32, 64; offsets
    .venv/bin/python scripts/validate_twirl.py --quick    # L/h = 32 only
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.coupling.ib import angular_velocity, spread_couple, support  # noqa: E402
from jaxrod.fluid.stokes import stokes_solve  # noqa: E402
from jaxrod.integrate.step import rates  # noqa: E402

# a_ℓ/c as c/h → ∞ for Peskin's 4-point kernel: 1/(π ∫δ₂²) = c²/(π (3/8)²)
CONTINUUM = 8 / (3 * math.sqrt(math.pi))


def line_radius_from(omega: float, n_couple: float, L: float, mu: float = 1.0) -> float:
    """a_ℓ from n = 4πμa²Ω/(1 − πa²/L²): a² = 1/(π(4μΩ/n + 1/L²))."""
    return math.sqrt(1.0 / (math.pi * (4 * mu * omega / n_couple + 1.0 / L**2)))


def couple_per_length(a: float, omega: float, L: float, mu: float = 1.0) -> float:
    """n = 4πμa²ω/(1 − πa²/L²): the couple per unit length that turns a line of radius a at ω in a
    periodic box of side L (the images: a uniform counter-rotation, module docstring)."""
    return 4 * math.pi * mu * a**2 * omega / (1 - math.pi * a**2 / L**2)


def line_omega(n: int, cells: int, offset=(0.0, 0.0), ds_cells: float = 1.0, mu: float = 1.0):
    """Ω_p (P, 3) of a line of couples ẑ (unit couple per unit length) along z through
    (L/2 + offset·h, L/2 + offset·h) in the periodic box L = n (h = 1), δ_c of width c = cells·h, the
    couples at spacing Δs = ds_cells·h. Returns (Ω, c, L)."""
    L = float(n)
    grid = jaxrod.Grid(n, L)
    h = grid.h
    delta = jaxrod.Delta(cells * h)
    ds = ds_cells * h
    M = int(round(L / ds))
    z = (np.arange(M) + 0.5) * ds
    X = np.stack([np.full(M, L / 2 + offset[0] * h), np.full(M, L / 2 + offset[1] * h), z], -1)
    X = jnp.asarray(X)
    N = jnp.zeros((M, 3)).at[:, 2].set(ds)
    s = support(grid, delta, X)
    u = stokes_solve(grid, spread_couple(grid, delta, X, N, supp=s), mu)
    return np.asarray(angular_velocity(grid, delta, u, X, supp=s)), delta.width, L


def measure(n: int, cells: int, offset=(0.0, 0.0), ds_cells: float = 1.0) -> dict:
    """a_ℓ/c of the line (module docstring) with the Ω figures behind it."""
    W, c, L = line_omega(n, cells, offset, ds_cells)
    om = float(W[:, 2].mean())
    return {
        "L_over_h": n,
        "c_over_h": cells,
        "offset_h": list(offset),
        "ds_over_h": ds_cells,
        "omega_per_couple": om,
        "omega_spread": float(W[:, 2].std() / om),
        "omega_off_axis": float(np.abs(W[:, :2]).max() / om),
        "a_over_c": line_radius_from(om, 1.0, L) / c,
        "a_over_c_uncorrected": math.sqrt(1 / (4 * math.pi * om)) / c,
    }


def periodic_rod(M: int, L: float, offset=(0.0, 0.0)) -> jaxrod.Rod:
    """An open straight rod of M triads along z spanning the box: points z_j = jΔs, Δs = L(1 − 1e−12)/M,
    so the two end points are one period apart to 1e−12 relative (the box check wants X < L) and the
    triads, at the edge midpoints, form a uniform periodic line."""
    rod = jaxrod.straight(M, L * (1 - 1e-12))
    shift = jnp.asarray([L / 2 + offset[0], L / 2 + offset[1], 0.0])
    return jaxrod.Rod(rod.X + shift, rod.D, rod.ds, closed=False)


def motor_scene(n: int, cells: int, ds_cells: int, omega: float, kr: float, mu: float = 1.0):
    """A periodic rod (`periodic_rod`) in the box L = n (h = 1) with a Motor (rate ω about z, stiffness
    k_r) on every triad; moduli a = 1, b = 100 (the rod stays straight and unstretched: all triads turn
    together, so neither bends nor twists)."""
    L = float(n)
    grid = jaxrod.Grid(n, L)
    delta = jaxrod.Delta(cells * grid.h)
    M = int(round(n / ds_cells))
    rod = periodic_rod(M, L)
    terms = tuple(jaxrod.Motor(k, omega, kr, axis=(0.0, 0.0, 1.0), rod_at=rod) for k in range(M))
    scene = jaxrod.Scene(rod, jaxrod.Moduli(1.0, 100.0), jaxrod.Stokes(grid, mu, delta), terms=terms)
    return scene, rod


def lags(scene, D, t) -> np.ndarray:
    """The angle φ_k by which each triad lags its motor's target at time t."""
    out = []
    for term in scene.terms:
        c = float(jnp.sum(D[term.triad] * term.target(t)))  # tr(D Tᵀ) = 1 + 2 cos φ
        out.append(math.acos(min(1.0, (c - 1) / 2)))
    return np.array(out)


def motor_check(n=16, cells=2, ds_cells=2, omega=1.0, kr=4000.0, t1=1.0, dt=0.05, mu=1.0) -> dict:
    """Integrate the motor scene from rest to t1 (≥ 10 relaxation times ζ/k_r) with RKC and compare the
    steady motor couple per length with 4πμa_ℓ²ω/(1 − φ), a_ℓ from `measure` at the same grid."""
    t0 = time.perf_counter()
    scene, rod = motor_scene(n, cells, ds_cells, omega, kr, mu)
    direct = measure(n, cells, ds_cells=ds_cells)
    a = direct["a_over_c"] * cells
    L = float(n)
    ds = float(rod.ds)
    predicted = couple_per_length(a, omega, L, mu)
    tau = predicted * ds / kr  # relaxation time ζ/k_r, ζ = n/ω per triad
    traj = jaxrod.simulate(
        scene, t1, dt, save_every=int(round(t1 / dt)), progress=False, stepper=jaxrod.RKC()
    )
    tf = float(traj.t[-1])
    phi = lags(scene, traj.D[-1], tf)
    final = jaxrod.Rod(traj.X[-1], traj.D[-1], rod.ds, closed=False)
    _, W = rates(scene, final, tf)
    W = np.asarray(W)
    measured = float(np.mean(kr * np.sin(phi)) / ds)
    return {
        "L_over_h": n,
        "c_over_h": cells,
        "ds_over_h": ds_cells,
        "triads": len(scene.terms),
        "omega": omega,
        "k_r": kr,
        "t1": t1,
        "dt": dt,
        "relaxation_time": tau,
        "lag_mean": float(phi.mean()),
        "lag_spread": float(phi.std() / phi.mean()),
        "rate_final_mean": float(W[:, 2].mean()),
        "rate_final_spread": float(W[:, 2].std()),
        "couple_per_length_motor": measured,
        "couple_per_length_predicted": predicted,
        "relative_difference": measured / predicted - 1,
        "seconds": time.perf_counter() - t0,
    }


def convergence(rows: list[dict]) -> dict:
    """The differences from the continuum limit at L/h = 32, offset 0, and the order between c/h."""
    by = {
        r["c_over_h"]: r["a_over_c"]
        for r in rows
        if r["offset_h"] == [0.0, 0.0] and r["L_over_h"] == 32 and r["ds_over_h"] == 1
    }
    cs = sorted(by)
    err = {c: by[c] - CONTINUUM for c in cs}
    orders = [math.log(err[a] / err[b]) / math.log(b / a) for a, b in zip(cs, cs[1:])]
    return {"limit": CONTINUUM, "error": {str(c): err[c] for c in cs}, "orders": orders}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="L/h = 32 only, no offsets")
    p.add_argument("--no-motor", action="store_true", help="skip the dynamical check")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "validate_twirl.json"))
    args = p.parse_args()
    from benchmarking import machine_info, write_json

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
