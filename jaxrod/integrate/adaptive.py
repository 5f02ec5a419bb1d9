"""Adaptive time integration of `Stokes` and `Dry` scenes with diffrax: the `Adaptive` stepper
(`simulate(method="adaptive")` is its alias).

Over each interval [tⁿ, tⁿ + Δt] the rod is written as X(t) and Dⁱ(t) = exp(θ(t)×) Dⁱ(tⁿ), θ(tⁿ) = 0, so
the unknowns (X, θ) live in a vector space and the triads stay exactly orthonormal. With the spatial
angular velocity Ω of eq. (94), Ḋⁱ = Ω × Dⁱ, the rotation vector obeys

    θ̇ = dexp⁻¹_θ(Ω) = Ω − ½ θ × Ω + c(|θ|) θ × (θ × Ω),   c(x) = (1 − (x/2) cot(x/2)) / x²

(Iserles, Munthe-Kaas, Nørsett & Zanna, Acta Numerica 9:215, 2000, §2.4; c(x) → 1/12 as x → 0). diffrax
integrates (Ẋ, θ̇) = (U, dexp⁻¹_θ Ω) with the Bogacki–Shampine 3(2) pair (`diffrax.Bosh3`) and a PID
step-size controller; θ is reset at the end of every interval. The controller's step size is carried
from one interval to the next: each interval starts with the mean accepted step of the one before
(the first with Δt), so the controller does not search for it again at every saved state.
"""

from __future__ import annotations

from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from .. import _checks
from ..rod.rotation import rotate_triads
from ..scene.state import State
from .steppers import AbstractQuasiStaticStepper, fine


def dexpinv(theta, w):
    """dexp⁻¹_θ(w) for rotation vectors θ, w `(..., 3)` (see the module docstring)."""
    x2 = jnp.sum(theta * theta, axis=-1, keepdims=True)
    small = x2 < 1e-6
    xs = jnp.sqrt(jnp.where(small, 1.0, x2))
    c_big = (1.0 - 0.5 * xs / jnp.tan(0.5 * xs)) / jnp.where(small, 1.0, x2)
    c = jnp.where(small, 1.0 / 12.0 + x2 / 720.0, c_big)
    tw = jnp.cross(theta, w)
    return w - 0.5 * tw + c * jnp.cross(theta, tw)


def rotation_rates(scene, rods0, t0=None):
    """The rates in the vector-space unknowns of the module docstring: `(F, rods_at, y0)` with
    F(X, θ, τ) = (U, dexp⁻¹_θ Ω, 1) of the rods Dⁱ = exp(θ×) Dⁱ₀ at the time t₀ + τ, `rods_at(y)` those
    rods, and the base point y₀ = (X₀, 0, 0); `rods0` is a tuple of rods, and X and θ are tuples aligned
    with it. τ, the time since the start of the step, makes a scene with time-dependent terms
    (`jaxrod.Motor`) autonomous, so every stage of a step sees its own time. Shared by the adaptive
    solver and the RKC steps (`jaxrod.chebyshev`)."""
    base = jnp.zeros((), rods0[0].X.dtype) if t0 is None else t0

    def rods_at(y):
        return tuple(
            eqx.tree_at(lambda r: (r.X, r.D), r, (X, rotate_triads(r.D, th)))
            for r, X, th in zip(rods0, y[0], y[1])
        )

    def F(y):
        U, W = scene.fluid._velocities(scene, rods_at(y), base + y[2])
        return tuple(U), tuple(dexpinv(th, w) for th, w in zip(y[1], W)), jnp.ones_like(y[2])

    X0 = tuple(r.X for r in rods0)
    th0 = tuple(jnp.zeros(r.D.shape[:-1], r.X.dtype) for r in rods0)
    return F, rods_at, (X0, th0, jnp.zeros((), rods0[0].X.dtype))


def adaptive_interval(scene, state: State, dt, rtol, atol, max_steps: int, dt0=None):
    """Advance a `Stokes` or `Dry` scene by `dt` with the adaptive solver of the module docstring
    (the controller's relative and absolute tolerances `rtol`, `atol`; at most `max_steps` steps; the
    first internal step `dt0`, default `dt`).

    **Returns:** `(state, h)`: the state at `state.t + dt` and the mean accepted step h of the interval
    (no derivative: a warm start for the next interval)."""
    F, rods_at, y0 = rotation_rates(scene, state.rods, state.t)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, args: F(y)),
        diffrax.Bosh3(),
        t0=0.0,
        t1=dt,
        dt0=dt if dt0 is None else jnp.minimum(dt0, dt),
        y0=y0,
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        max_steps=max_steps,
        saveat=diffrax.SaveAt(t1=True),
    )
    y1 = jax.tree.map(lambda x: x[-1], sol.ys)
    accepted = jnp.maximum(sol.stats["num_accepted_steps"], 1).astype(jnp.asarray(dt).dtype)
    return state.evolved(rods_at(y1), None, state.t + dt), jax.lax.stop_gradient(dt / accepted)


class Adaptive(AbstractQuasiStaticStepper):
    """Adaptive steps inside every interval Δt of a `Stokes` or `Dry` scene (module docstring): diffrax's
    Bogacki–Shampine 3(2) pair with a PID step-size controller, the rod on the rotation group.

    **Arguments** (static settings): `rtol`, `atol` the controller's relative and absolute tolerances
    (> 0; default 10⁻⁸); `max_steps` the most internal steps per interval (default 4096).

    Δt is then only the interval between saved states, not a stability bound. The carry is the
    controller's step size, from one interval to the next (module docstring). Differentiable in reverse
    mode (diffrax's checkpointed adjoint)."""

    rtol: float = eqx.field(static=True)
    atol: float = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)

    name: ClassVar[str] = "adaptive"

    def __init__(self, rtol: float = 1e-8, atol: float = 1e-8, max_steps: int = 4096):
        self.rtol = _checks.real("Adaptive", "rtol", rtol, positive=True)
        self.atol = _checks.real("Adaptive", "atol", atol, positive=True)
        self.max_steps = _checks.integer("Adaptive", "max_steps", max_steps, 1)

    def init(self, scene, state: State, dt):
        """The first internal step: Δt (the controller shortens it as it needs)."""
        return jnp.asarray(dt, state.t.dtype)

    def step(self, scene, state: State, dt, carry):
        new, h = adaptive_interval(scene, state, dt, self.rtol, self.atol, self.max_steps, carry)
        return new, h, fine()
