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

**Failures, without a host callback.** diffrax's own checks (`diffeqsolve(..., throw=True)`, and the
sign check of a traced `dt0`) are `eqx.error_if`s, host callbacks, and JAX's persistent compilation
cache does not write a program that holds one: an adaptive run would compile in every process. So the
solve runs with `throw=False` and the first step is given to the controller (`_Controller`) instead of
`dt0`; the controller also ends an interval at its first non-finite trial step (diffrax's PID controller
cannot recover from one: the next step size it computes is NaN, and the interval would spin to
`max_steps`). jaxrod checks the result after the solve: an interval that failed (`max_steps` reached,
or non-finite rates) returns a NaN state, the code `UNSTABLE`, and as carry minus its failure code
(`MAX_STEPS`, `NONFINITE`, `OTHER`), so the run stops there and the driver raises
`jaxrod.StabilityError` with the stepper's message (`Adaptive.failure`), as `jaxrod.RKC` does for its
`max_stages`.
"""

from __future__ import annotations

from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from ..rod.rotation import rotate_triads
from ..scene.state import State
from .steppers import FINE, UNSTABLE, AbstractQuasiStaticStepper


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


# The failure codes of an interval (`adaptive_interval`; minus the code is the carry after a failure).
SOLVED, MAX_STEPS, NONFINITE, OTHER = 0, 1, 2, 3


class _Controller(diffrax.PIDController):
    """diffrax's PID controller with two changes (module docstring, **Failures**): the first step is
    `first` (an array, traced in a run), not `diffeqsolve`'s `dt0`, whose sign check would be a host
    callback; and a trial step whose candidate state or error estimate is non-finite ends the solve with
    `diffrax.RESULTS.nonfinite`."""

    first: jax.Array | None = None

    def init(self, terms, t0, t1, y0, dt0, args, func, error_order):
        return super().init(terms, t0, t1, y0, self.first, args, func, error_order)

    def adapt_step_size(self, t0, t1, y0, y1_candidate, args, y_error, error_order, controller_state):
        keep, t0n, t1n, jump, state, result = super().adapt_step_size(
            t0, t1, y0, y1_candidate, args, y_error, error_order, controller_state
        )
        bad = ~_all_finite((y1_candidate, y_error))
        result = diffrax.RESULTS.where(bad, diffrax.RESULTS.nonfinite, result)
        return keep & ~bad, t0n, t1n, jump, state, result


def _all_finite(tree):
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree)]))


def adaptive_interval(scene, state: State, dt, rtol, atol, max_steps: int, dt0=None):
    """Advance a `Stokes` or `Dry` scene by `dt` with the adaptive solver of the module docstring
    (the controller's relative and absolute tolerances `rtol`, `atol`; at most `max_steps` steps; the
    first internal step `dt0`, default `dt`). No host callback (module docstring, **Failures**).

    **Returns:** `(state, h, failed)`: the state at `state.t + dt` (NaN where the interval failed), the
    mean accepted step h of the interval (no derivative: a warm start for the next interval), and the
    failure code, an `int32` scalar: `SOLVED` (0), `MAX_STEPS` (more than `max_steps` internal steps),
    `NONFINITE` (a trial step's state or error estimate was non-finite) or `OTHER` (any other result of
    diffrax)."""
    F, rods_at, y0 = rotation_rates(scene, state.rods, state.t)
    dt = jnp.asarray(dt, y0[2].dtype)
    first = dt if dt0 is None else jnp.minimum(dt0, dt)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, args: F(y)),
        diffrax.Bosh3(),
        t0=0.0,
        t1=dt,
        dt0=None,  # the controller's `first`
        y0=y0,
        stepsize_controller=_Controller(rtol=rtol, atol=atol, first=first),
        max_steps=max_steps,
        saveat=diffrax.SaveAt(t1=True),
        throw=False,
    )
    R = diffrax.RESULTS
    result = sol.result
    failed = jnp.where(
        result == R.successful,
        SOLVED,
        jnp.where(
            result == R.max_steps_reached, MAX_STEPS, jnp.where(result == R.nonfinite, NONFINITE, OTHER)
        ),
    ).astype(jnp.int32)
    y1 = jax.tree.map(lambda x: jnp.where(failed == SOLVED, x[-1], jnp.nan), sol.ys)
    accepted = jnp.maximum(sol.stats["num_accepted_steps"], 1).astype(dt.dtype)
    return state.evolved(rods_at(y1), None, state.t + dt), jax.lax.stop_gradient(dt / accepted), failed


class Adaptive(AbstractQuasiStaticStepper):
    """Adaptive steps inside every interval Δt of a `Stokes` or `Dry` scene (module docstring): diffrax's
    Bogacki–Shampine 3(2) pair with a PID step-size controller, the rod on the rotation group.

    **Arguments** (static settings): `rtol`, `atol` the controller's relative and absolute tolerances
    (> 0; default 10⁻⁸); `max_steps` the most internal steps per interval (default 4096).

    Δt is then only the interval between saved states, not a stability bound. The carry is the
    controller's step size, from one interval to the next (module docstring); after an interval that
    failed, minus its failure code. Differentiable in reverse mode (diffrax's checkpointed adjoint).

    **Failures** (module docstring): an interval that needs more than `max_steps` internal steps, or
    whose rates turn non-finite, stops the run there: `jaxrod.StabilityError` from the drivers, with the
    message of `failure`. No host callback: the compiled run is written to JAX's persistent compilation
    cache (`jaxrod.enable_compilation_cache`)."""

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
        # After a failed interval the carry stays minus its code (the first failure is the one reported:
        # the intervals after it start from its NaN state, which a driver that runs on, e.g. `solve`,
        # steps through at the cost of one rate evaluation each).
        failed_before = carry < 0
        first = jnp.where(failed_before, dt, carry)
        new, h, failed = adaptive_interval(scene, state, dt, self.rtol, self.atol, self.max_steps, first)
        ok = failed == SOLVED
        h = jnp.where(failed_before, carry, jnp.where(ok, h, -failed.astype(h.dtype)))
        return new, h, jnp.where(ok, FINE, UNSTABLE).astype(jnp.int32)

    def failure(self, code: int, carry, dt: float, where: str) -> str:
        """The message of a run that stopped at a failed interval (class docstring), from the final
        `carry` (batched over ensemble members: the smallest failure code among them, `MAX_STEPS` before
        `NONFINITE` before `OTHER`)."""
        codes = -np.asarray(carry, np.float64).ravel()
        codes = codes[codes > 0]
        if codes.size == 0:
            return super().failure(code, carry, dt, where)
        failed = int(np.min(codes))
        settings = f"rtol = {self.rtol:g}, atol = {self.atol:g}"
        if failed == MAX_STEPS:
            return (
                f"{where}: Adaptive: an interval dt = {float(dt):g} needed more than max_steps = "
                f"{self.max_steps} internal steps ({settings}): the maximum number of solver steps was "
                "reached, and the run stopped there. Try increasing max_steps "
                "(jaxrod.Adaptive(max_steps=...)) or a smaller dt; a stiff scene runs faster with "
                "jaxrod.RKC()."
            )
        if failed == NONFINITE:
            return (
                f"{where}: Adaptive: the rates turned non-finite (NaN or inf) at a trial step inside an "
                f"interval dt = {float(dt):g} ({settings}), and the run stopped there. The scene's energy "
                "or rates are not defined there: look for rods that cross or a point that left the box."
            )
        return (
            f"{where}: Adaptive: diffrax did not complete an interval dt = {float(dt):g} ({settings}); the "
            "run stopped there."
        )
