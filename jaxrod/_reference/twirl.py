"""The twirling-line study (`scripts/validation/validate_twirl.py`, whose docstring states the
method), shared with `tests/validation/test_twirl_sediment.py`: the rotational line radius of the delta
from one Stokes solve, and the rod with a motor on every triad.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import math
import time

import jax.numpy as jnp
import numpy as np

import jaxrod
from jaxrod.coupling.ib import angular_velocity, spread_couple, support
from jaxrod.fluid.stokes import stokes_solve
from jaxrod.integrate.step import rates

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
