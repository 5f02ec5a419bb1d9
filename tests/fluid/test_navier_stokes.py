"""Navier–Stokes step (eqs. 99–101): second order in time on the Taylor–Green vortex, divergence-free
to round-off, energy-conserving advection, stable for IBAMR ex4's fluid."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import linregress

import jaxrod


def taylor_green(grid, A=1.0):
    X = grid.coordinates()
    return A * jnp.stack([jnp.sin(X[0]) * jnp.cos(X[1]), -jnp.cos(X[0]) * jnp.sin(X[1]), 0 * X[0]])


def run(grid, u, rho, mu, dt, steps, advect=True):
    step = jax.jit(lambda v: jaxrod.navier_stokes_step(grid, v, rho, mu, dt, advect=advect))
    for _ in range(steps):
        u = step(u)
    return u


def test_taylor_green_energy_decay_is_second_order_in_dt():
    # The Taylor–Green field is an eigenfunction of Δ_h with λ = −(8/h²) sin²(h/2) and the skew-
    # symmetric advection does no work on it, so the energy decays at the discrete viscous rate
    # E(t) = E0 exp(2νλt). The error of E(T) must fall as Δt² (fitted order within [1.8, 2.2]).
    grid = jaxrod.Grid(16, 2 * np.pi)
    rho, mu, T = 1.0, 0.05, 1.0
    u0 = taylor_green(grid)
    lam = -(8 / grid.h**2) * np.sin(grid.h / 2) ** 2
    E0 = float(jaxrod.kinetic_energy(grid, u0, rho))
    exact = E0 * np.exp(2 * (mu / rho) * lam * T)
    dts = [0.1, 0.05, 0.025, 0.0125]
    errs = []
    for dt in dts:
        u = run(grid, u0, rho, mu, dt, int(round(T / dt)))
        # Divergence-free to round-off after every step (every term is projected).
        assert float(jnp.max(jnp.abs(jaxrod.divergence(grid, u)))) < 1e-13
        errs.append(abs(float(jaxrod.kinetic_energy(grid, u, rho)) - exact))
    order = linregress(np.log(dts), np.log(errs)).slope
    assert 1.8 <= order <= 2.2, (errs, order)


def test_advection_does_no_work_on_divergence_free_fields():
    # Σ_x u · S_h(u)u h³ = 0 for ∇_h·u = 0 (skew symmetry of eq. 101): round-off relative to Σ|u·S u|.
    grid = jaxrod.Grid(12, 3.0)
    f = jax.random.normal(jax.random.PRNGKey(0), (3, 12, 12, 12))
    u = jaxrod.stokes_solve(grid, f, 1.0)  # a random discretely divergence-free field
    s = jaxrod.advection(grid, u)
    assert abs(float(jnp.sum(u * s))) < 1e-12 * float(jnp.sum(jnp.abs(u * s)))


@pytest.mark.parametrize("advect", [True, False])
def test_stable_for_ibamr_ex4_fluid(advect):
    # IBAMR ex4's fluid (L = 10, ρ = 1, μ = 0.01, n = 64, Δt = 0.01) from a random smooth divergence-free
    # field of speed O(1): 100 unforced steps stay finite and the kinetic energy never increases
    # (viscosity dissipates; advection does no work up to the O(Δt³) per-step error of the midpoint rule,
    # far below the viscous loss at these scales).
    grid = jaxrod.Grid(64, 10.0)
    key = jax.random.PRNGKey(1)
    X = grid.coordinates()
    k = 2 * np.pi / 10.0
    a = jax.random.normal(key, (3, 3))
    psi = [
        a[i, 0] * jnp.sin(k * X[(i + 1) % 3] + a[i, 1]) * jnp.cos(2 * k * X[(i + 2) % 3] + a[i, 2])
        for i in range(3)
    ]
    u = jaxrod.stokes_solve(grid, -jaxrod.laplacian(grid, jnp.stack(psi)), 1.0)
    u = u / float(jnp.max(jnp.abs(u)))
    step = jax.jit(lambda v: jaxrod.navier_stokes_step(grid, v, 1.0, 0.01, 0.01, advect=advect))
    E = [float(jaxrod.kinetic_energy(grid, u))]
    for _ in range(100):
        u = step(u)
        E.append(float(jaxrod.kinetic_energy(grid, u)))
    assert np.all(np.isfinite(E))
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    assert float(jnp.max(jnp.abs(jaxrod.divergence(grid, u)))) < 1e-12


def test_standalone_solver_matches_steps_and_vmaps_over_viscosity():
    grid = jaxrod.Grid(8, 2 * np.pi)
    u0 = taylor_green(grid)
    forcing = lambda t: 0.1 * jnp.sin(t) * taylor_green(grid)
    u, E = jaxrod.navier_stokes_solve(grid, u0, 1.0, 0.05, 0.05, 10, forcing=forcing)
    v = u0
    for k in range(10):
        v = jaxrod.navier_stokes_step(grid, v, 1.0, 0.05, 0.05, forcing((k + 0.5) * 0.05))
    np.testing.assert_allclose(u, v, atol=1e-14)  # same arithmetic in a scan
    assert E.shape == (10,)
    mus = jnp.array([0.01, 0.05, 0.2])
    batched = jax.vmap(lambda m: jaxrod.navier_stokes_solve(grid, u0, 1.0, m, 0.05, 5)[0])(mus)
    for i, m in enumerate(mus):
        single = jaxrod.navier_stokes_solve(grid, u0, 1.0, m, 0.05, 5)[0]
        np.testing.assert_allclose(batched[i], single, atol=1e-13)
    with pytest.raises(ValueError, match="steps must be an integer ≥ 1; got 0"):
        jaxrod.navier_stokes_solve(grid, u0, 1.0, 0.05, 0.05, 0)
