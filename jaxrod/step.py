"""The coupled time step of a `Scene`: rod ↔ fluid through eqs. (93)–(98), second order in time.

The state is `State(rod, u)` (u is `None` for `Stokes` and `Dry`). Forces and couples come from the
energy by automatic differentiation (`jaxrod.energy_gradient`: ∂E/∂X and the torque τ = Σᵢ Dⁱ × ∂E/∂Dⁱ
conjugate to δDⁱ = δΩ × Dⁱ, eq. 37); the fluid receives −∂E/∂X at the centerline points and −τ at the
triad points X(s_k) (midpoints of the neighbouring centerline points), spread with δ_c (eq. 98); the
centerline moves with the interpolated velocity (eq. 93) and the triads turn with the interpolated
½∇_h × u (eqs. 94–95) by exact rotations, Dⁱ ← exp(Δt Ω×) Dⁱ (Rodrigues), so they stay orthonormal to
round-off. The couple terms use the gradient-of-delta form of `jaxrod.ib.CoupleSupport` (no curl on the
grid), and forces and couples are spread in one scatter.

**Schemes** (all formally second order in Δt):

- `Stokes`, `Dry`: the explicit midpoint rule on the rod, with the triads on the rotation group (the
  second-order Runge–Kutta–Munthe-Kaas method, Munthe-Kaas, BIT 38:92, 1998; Iserles et al., Acta Numerica
  9, 2000): rates (U⁰, Ω⁰) at (Xⁿ, Dⁿ); X* = Xⁿ + ½Δt U⁰, D* = exp(½Δt Ω⁰)Dⁿ; rates (U*, Ω*) at (X*, D*);
  Xⁿ⁺¹ = Xⁿ + Δt U*, Dⁿ⁺¹ = exp(Δt Ω*)Dⁿ. Two Stokes solves per step.
- `NavierStokes`: the formally second-order IB scheme of Lai & Peskin (J. Comput. Phys. 160:705, 2000)
  and Peskin (Acta Numerica 11:479, 2002), in this variant: the rod to the midpoint with the velocity of
  uⁿ (X^{n+½} = Xⁿ + ½Δt U(uⁿ, Xⁿ), D^{n+½} likewise); forces and couples at the midpoint configuration;
  the fluid by `jaxrod.navier_stokes_step` (Crank–Nicolson viscosity, midpoint advection) with that
  force; then Xⁿ⁺¹ = Xⁿ + Δt U(½(uⁿ + uⁿ⁺¹), X^{n+½}), Dⁿ⁺¹ = exp(Δt Ω(½(uⁿ + uⁿ⁺¹), X^{n+½}))Dⁿ.

The schemes are explicit in the elastic forces, so Δt is limited by the stiffest rod mode (large b).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from . import _checks
from .energy import energy
from .fluid.navier_stokes import kinetic_energy, navier_stokes_step
from .fluid.stokes import stokes_solve
from .ib import (
    couple_interpolate,
    couple_support,
    couple_values,
    interpolate,
    scatter,
    spread_values,
    support,
)
from .loads import energy_gradient
from .rod import Rod
from .rotation import rotate_triads
from .scene import Dry, NavierStokes, Scene, Stokes, rotational_drag


class State(eqx.Module):
    """The dynamical state: the rod and, for `NavierStokes`, the velocity `u` `(3, n, n, n)`."""

    rod: Rod
    u: Float[Array, "3 n n n"] | None = None


def initial_state(scene: Scene) -> State:
    """`State(scene.rod, scene.u)`."""
    return State(scene.rod, scene.u)


def advance(rod: Rod, U, W, dt) -> Rod:
    """Xⁿ + Δt U and exp(Δt W×)Dⁿ: the rod moved by velocities U and angular velocities W."""
    return eqx.tree_at(lambda r: (r.X, r.D), rod, (rod.X + dt * U, rotate_triads(rod.D, dt * W)))


def _forcing(scene: Scene, rod: Rod):
    """The force density on the fluid, −Σ ∂E/∂X δ_c(x − X) − ½∇_h × Σ τ δ_c(x − X(s)) (eq. 98), in one
    scatter; also returns what the interpolation back needs (the supports and τ)."""
    fl = scene.fluid
    grid, delta = fl.grid, fl.delta
    gX, tau = energy_gradient(rod, scene.moduli)
    sX = support(grid, delta, rod.X)
    idx, vals = [sX.index.ravel()], [spread_values(sX, -gX, grid.h).reshape(3, -1)]
    sQ = None
    if scene.couples:
        sQ = couple_support(grid, delta, rod.triad_points())
        idx.append(sQ.index.ravel())
        vals.append(couple_values(sQ, -tau, grid.h).reshape(3, -1))
    f = scatter(grid, jnp.concatenate(idx), jnp.concatenate(vals, axis=1))
    return f, sX, sQ, tau


def _rates_from(scene: Scene, rod: Rod, u, sX, sQ, tau):
    fl = scene.fluid
    U = interpolate(fl.grid, fl.delta, u, rod.X, supp=sX)
    if scene.couples:
        W = couple_interpolate(fl.grid, u, sQ)
    else:
        W = -tau / rotational_drag(fl)
    return U, W


def _check_scene_state(where: str, scene, state):
    _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
    _checks.instance(where, "state", state, State, "jaxrod.State")
    r, r0 = state.rod, scene.rod
    if r.X.shape != r0.X.shape or r.D.shape != r0.D.shape or r.closed != r0.closed:
        raise ValueError(
            f"{where}: state.rod must have the layout of scene.rod (X {r0.X.shape}, D {r0.D.shape}); got X "
            f"{r.X.shape}, D {r.D.shape}."
        )


def rates(scene: Scene, rod: Rod):
    """(U, Ω) of the rod for the quasi-static models (`Stokes`, `Dry`): `(Mx, 3)`, `(M, 3)`."""
    _checks.instance("rates", "scene", scene, Scene, "jaxrod.Scene")
    _checks.instance("rates", "rod", rod, Rod, "jaxrod.Rod")
    fl = scene.fluid
    if isinstance(fl, Dry):
        gX, tau = energy_gradient(rod, scene.moduli)
        return -gX / (fl.drag * rod.ds), -tau / (fl.rotational_drag * rod.ds)
    if not isinstance(fl, Stokes):
        raise TypeError(f"rates: defined for Stokes and Dry scenes; got {type(fl).__name__}.")
    f, sX, sQ, tau = _forcing(scene, rod)
    u = stokes_solve(fl.grid, f, fl.mu)
    return _rates_from(scene, rod, u, sX, sQ, tau)


def step(scene: Scene, state: State, dt) -> State:
    """One step Δt of the scheme of the module docstring: `State` → `State`. Pure and jittable; the
    scene supplies the parameters (its `rod` and `u` are not used)."""
    _check_scene_state("step", scene, state)
    rod = state.rod
    if isinstance(scene.fluid, NavierStokes):
        fl = scene.fluid
        grid, delta, u = fl.grid, fl.delta, state.u
        sX0 = support(grid, delta, rod.X)
        U0 = interpolate(grid, delta, u, rod.X, supp=sX0)
        if scene.couples:
            W0 = couple_interpolate(grid, u, couple_support(grid, delta, rod.triad_points()))
        else:
            W0 = -energy_gradient(rod, scene.moduli)[1] / rotational_drag(fl)
        half = advance(rod, U0, W0, 0.5 * dt)
        f, sX, sQ, tau = _forcing(scene, half)
        u1 = navier_stokes_step(grid, u, fl.rho, fl.mu, dt, f, advect=fl.advect)
        U, W = _rates_from(scene, half, 0.5 * (u + u1), sX, sQ, tau)
        return State(advance(rod, U, W, dt), u1)
    U0, W0 = rates(scene, rod)
    U, W = rates(scene, advance(rod, U0, W0, 0.5 * dt))
    return State(advance(rod, U, W, dt), None)


def elastic_energy(scene: Scene, state: State) -> Float[Array, ""]:
    """E of eq. (70) (with κ) of the state's rod."""
    return energy(state.rod, scene.moduli)


def fluid_energy(scene: Scene, state: State) -> Float[Array, ""]:
    """½ρ Σ|u|² h³ for `NavierStokes`, 0 otherwise."""
    if state.u is None:
        return jnp.zeros((), state.rod.X.dtype)
    return kinetic_energy(scene.fluid.grid, state.u, scene.fluid.rho)


def nonfinite_code(state: State):
    """0 if the state is finite, else the code of the first non-finite quantity (see `QUANTITIES`)."""
    checks = [jnp.all(jnp.isfinite(state.rod.X)), jnp.all(jnp.isfinite(state.rod.D))]
    if state.u is not None:
        checks.append(jnp.all(jnp.isfinite(state.u)))
    code = jnp.int32(0)
    for i, ok in reversed(list(enumerate(checks))):
        code = jnp.where(ok, code, jnp.int32(i + 1))
    return code


QUANTITIES = {1: "rod.X (centerline)", 2: "rod.D (triads)", 3: "u (fluid velocity)"}
