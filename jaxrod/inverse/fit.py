"""`fit`: estimate rod moduli (and optionally κ and μ) from an observed trajectory by gradient descent.

The loss compares the simulated centerline with the observed one at the saved times (and, optionally,
the triads):

    J(θ) = (1/T) Σ_t [ (1/Mx) Σ_j |X_j(t; θ) − X̂_j(t)|² / ℓ² + w_D (1/M) Σ_k ‖D_k(t; θ) − D̂_k(t)‖²_F ],

ℓ² the mean squared distance of the observed points from their centroid (so J is dimensionless), the
simulation being `jaxrod.solve` of the scene with parameters θ from the scene's initial rod. Positive
parameters (the moduli a, b and the fluid coefficients) are optimized as their logarithms, which keeps
them positive and makes the step sizes relative; κ is optimized as it is. The gradient is exact (reverse
mode through the whole run, memory-bounded by `solve`'s checkpointing), and the update is any optax
optimizer.
"""

from __future__ import annotations

from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array, Float

from .. import _checks
from ..integrate.drivers import solve, stepper_for
from ..integrate.steppers import AbstractStepper
from ..output.trajectory import Trajectory
from ..scene import Scene
from .parameters import _set, check_name, get_parameter, is_positive


class FitResult(eqx.Module):
    """What `fit` returns.

    **Fields:** `params` the fitted values (a dict name → array); `scene` the scene with them; `loss`
    `(steps + 1,)` the loss at the parameters of each iteration, the last entry at the returned
    parameters; `history` a dict name → `(steps + 1, ...)` of the parameter values along the way;
    `trajectory` the `Trajectory` of the fitted scene at the observed times.
    """

    params: dict
    scene: Scene
    loss: Float[Array, " I"]
    history: dict
    trajectory: Trajectory


def _observed(observed, dt, where="fit"):
    """(t, X, D or None, dt, save_every, t1) from a Trajectory or a mapping with "t", "X" (and "D")."""
    if not isinstance(observed, (Trajectory, Mapping)):
        raise TypeError(
            f"{where}: observed must be a jaxrod.Trajectory or a mapping with 't' and 'X'; got "
            f"{type(observed).__name__}."
        )
    get = (lambda k: getattr(observed, k, None)) if isinstance(observed, Trajectory) else observed.get
    t, X, D, step = (get(k) for k in ("t", "X", "D", "step"))
    if t is None or X is None:
        raise ValueError(
            f"{where}: observed needs the saved times 't' (T,) and centerline points 'X' (T, Mx, 3)."
        )
    t = _checks.float_array(where, "observed 't'", t, np.float64)
    X = np.asarray(_checks.float_array(where, "observed 'X'", X))
    t = np.asarray(t)
    if t.ndim != 1 or t.size < 2 or X.ndim != 3 or X.shape[0] != t.size:
        raise ValueError(
            f"{where}: observed needs T ≥ 2 frames with X of shape (T, Mx, 3); got t {t.shape}, X {X.shape}."
        )
    if abs(t[0]) > 1e-12 * max(1.0, abs(t[-1])):
        raise ValueError(
            f"{where}: the observed frames must start at t = 0 (the scene's initial rod); got t[0] = {t[0]}."
        )
    for name, v in (("t", t), ("X", X)) + ((("D", np.asarray(D)),) if D is not None else ()):
        if not np.all(np.isfinite(np.asarray(v, np.float64))):
            frame = int(np.flatnonzero(~np.isfinite(np.asarray(v, np.float64).reshape(len(v), -1)).all(1))[0])
            raise ValueError(f"{where}: observed {name!r} must be finite; frame {frame} holds NaN or Inf.")
    gaps = np.diff(t)
    if not gaps[0] > 0:
        raise ValueError(f"{where}: the observed times must increase; got t[1] - t[0] = {gaps[0]}.")
    if not np.allclose(gaps, gaps[0], rtol=1e-9, atol=0):
        raise ValueError(f"{where}: the observed frames must be evenly spaced in time.")
    if dt is not None:
        dt = _checks.real(where, "dt", dt, positive=True)
    if dt is None:
        if step is None:
            raise ValueError(f"{where}: pass dt (the observed data carry no step numbers).")
        step = np.asarray(step)
        dt = float(gaps[0] / (step[1] - step[0]))
    save_every = round(gaps[0] / dt)
    if save_every < 1 or abs(gaps[0] / dt - save_every) > 1e-6 * save_every:
        raise ValueError(
            f"{where}: the frame spacing {gaps[0]:g} must be a whole number of steps dt = {dt:g}."
        )
    return t, X, (None if D is None else np.asarray(D)), float(dt), int(save_every), float(t[-1])


def _to_theta(name, v):
    return jnp.log(v) if is_positive(name) else v


def _from_theta(name, v):
    return jnp.exp(v) if is_positive(name) else v


class _Problem(eqx.Module):
    """The static description of a fit (hashable, so the jitted update is compiled once per problem
    structure and reused by later `fit` calls with the same settings)."""

    params: tuple = eqx.field(static=True)
    t1: float = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    save_every: int = eqx.field(static=True)
    checkpoint_every: int | None = eqx.field(static=True)
    triads: bool = eqx.field(static=True)
    triad_weight: float = eqx.field(static=True)
    stepper: AbstractStepper = eqx.field(static=True)

    def scene(self, scene, theta):
        for n in self.params:
            scene = _set(scene, n, _from_theta(n, theta[n]))
        return scene

    def run(self, scene, theta):
        sc = self.scene(scene, theta)
        return solve(
            sc,
            self.t1,
            self.dt,
            save_every=self.save_every,
            checkpoint_every=self.checkpoint_every,
            throw=False,
            stepper=self.stepper,
        )

    def loss(self, scene, theta, data):
        Xo, Do, scale = data
        tr = self.run(scene, theta)
        J = jnp.mean(jnp.sum((tr.X - Xo) ** 2, -1)) / scale
        if self.triads:
            J = J + self.triad_weight * jnp.mean(jnp.sum((tr.D - Do) ** 2, (-2, -1)))
        # A trial point where the explicit step is unstable gives J = +inf: line searches then shorten the
        # step; for plain gradient steps `fit` stops with an error (below).
        return jnp.where(jnp.isfinite(J), J, jnp.inf)


@eqx.filter_jit
def _update(problem: _Problem, opt, scene, theta, state, data):
    loss = lambda th: problem.loss(scene, th, data)
    value, grad = jax.value_and_grad(loss)(theta)
    upd, state = opt.update(grad, state, theta, value=value, grad=grad, value_fn=loss)
    return optax.apply_updates(theta, upd), state, value


_loss = eqx.filter_jit(lambda problem, scene, theta, data: problem.loss(scene, theta, data))
_run = eqx.filter_jit(lambda problem, scene, theta: problem.run(scene, theta))
_DEFAULT_OPTIMIZER = optax.adam(0.05)


def fit(
    scene: Scene,
    observed,
    params=("a", "b"),
    *,
    optimizer: optax.GradientTransformation | None = None,
    steps: int = 300,
    dt: float | None = None,
    triads: bool = False,
    triad_weight: float = 1.0,
    checkpoint_every: int | None = None,
    progress: bool = False,
    stepper: AbstractStepper | None = None,
) -> FitResult:
    """Fit parameters of `scene` to an `observed` trajectory.

    **Arguments:**

    - `scene`: the `jaxrod.Scene` whose initial rod and fixed parameters the simulation uses; its values
      of the fitted parameters are the starting guess.
    - `observed`: a `jaxrod.Trajectory` (e.g. from `jaxrod.simulate` or `jaxrod.load`), or a mapping with
      `"t"` `(T,)` evenly spaced saved times from 0, `"X"` `(T, Mx, 3)` centerline points and optionally
      `"D"` `(T, M, 3, 3)` triads (and `"step"`).
    - `params`: names of the parameters to fit (see `jaxrod.parameters`): e.g. `("a12", "a3", "b")`,
      `("a", "b", "kappa3")`, `("a", "mu")`.
    - `optimizer`: an optax optimizer (default `optax.adam(0.05)`: on log-parameters, steps of about 5%).
      Optimizers that need the loss (`optax.lbfgs`, line searches) get `value`, `grad` and `value_fn`.
    - `steps`: number of iterations.
    - `dt`: time step of the simulation (default: from the observed step numbers).
    - `triads`: also fit the observed triads, with weight `triad_weight`.
    - `checkpoint_every`: passed to `jaxrod.solve`.
    - `progress`: tqdm progress bar.
    - `stepper`: the simulation's time stepper (default `jaxrod.Midpoint()`); it must be reverse-mode
      differentiable: `jaxrod.Midpoint()`, `jaxrod.Adaptive(...)` or `jaxrod.RKC(stages=s)` (a fixed
      stage count; `jaxrod.RKC()` picks its stages from the stiffness at run time, which reverse mode
      cannot follow).

    **Returns:** a `FitResult`. **Raises:** `ValueError` for unknown parameter names or observed data
    that do not match the scene; `FloatingPointError` if an iterate makes the simulation non-finite (a
    line search's trial points may: they count as J = +inf and the search shortens the step).
    """
    params = (params,) if isinstance(params, str) else tuple(params)
    if not params:
        raise ValueError("fit: params must name at least one parameter.")
    for name in params:
        check_name(scene, name, where="fit")
        if name == "rod":
            raise ValueError("fit: the initial rod is not a fitted parameter (the observed frame 0 is it).")
    _checks.instance("fit", "scene", scene, Scene, "jaxrod.Scene")
    steps = _checks.integer("fit", "steps", steps, 0)
    triads = _checks.boolean("fit", "triads", triads)
    progress = _checks.boolean("fit", "progress", progress)
    triad_weight = _checks.real("fit", "triad_weight", triad_weight, nonnegative=True)
    if optimizer is not None and not (
        callable(getattr(optimizer, "init", None)) and callable(getattr(optimizer, "update", None))
    ):
        raise TypeError(
            f"fit: optimizer must be an optax.GradientTransformation (with init and update); got "
            f"{type(optimizer).__name__} {_checks.show(optimizer)}."
        )
    if checkpoint_every is not None:
        _checks.integer("fit", "checkpoint_every", checkpoint_every, 1)
    stepper = stepper_for("fit", stepper)
    if not stepper.differentiable:
        raise ValueError(
            f"fit: the stepper must be reverse-mode differentiable; got {stepper!r}. Use jaxrod.Midpoint(), "
            "jaxrod.Adaptive(...) or jaxrod.RKC(stages=s) with a fixed stage count."
        )
    t, X, D, dt, save_every, t1 = _observed(observed, dt)
    if X.shape[1:] != scene.rod.X.shape:
        raise ValueError(
            f"fit: observed X frames have shape {X.shape[1:]}; the scene's rod has {scene.rod.X.shape}."
        )
    if triads and (D is None or D.shape[1:] != scene.rod.D.shape):
        raise ValueError("fit: triads=True needs observed triads 'D' of shape (T, M, 3, 3) matching the rod.")
    dtype = scene.rod.X.dtype
    Xo = jnp.asarray(X, dtype)
    Do = jnp.asarray(D, dtype) if triads else None
    scale = jnp.mean(jnp.sum((Xo - jnp.mean(Xo, axis=1, keepdims=True)) ** 2, -1))

    problem = _Problem(
        params, t1, dt, save_every, checkpoint_every, bool(triads), float(triad_weight), stepper
    )
    data = (Xo, Do, scale)
    theta0 = {n: _to_theta(n, jnp.asarray(get_parameter(scene, n), dtype)) for n in params}
    opt = _DEFAULT_OPTIMIZER if optimizer is None else optimizer
    values = lambda theta: {n: _from_theta(n, theta[n]) for n in params}

    theta, state = theta0, opt.init(theta0)
    losses, hist = [], {n: [] for n in params}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(steps), desc="jaxrod fit", unit="it")
    for _ in range(int(steps)):
        current = values(theta)
        for n in params:
            hist[n].append(current[n])
        theta, state, value = _update(problem, opt, scene, theta, state, data)
        if not np.isfinite(float(value)):
            vals = {n: np.asarray(v).tolist() for n, v in current.items()}
            raise FloatingPointError(
                f"fit: the simulation turned non-finite at iteration {len(losses)} with parameters {vals} "
                "(the explicit step is unstable there): reduce dt or the optimizer's step, or start closer."
            )
        losses.append(value)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(value):.3e}")
    if bar is not None:
        bar.close()
    final = _loss(problem, scene, theta, data)
    if not np.isfinite(float(final)):
        raise FloatingPointError(
            f"fit: the simulation turned non-finite after the last iteration ({len(losses)}): reduce dt or "
            "the optimizer's step."
        )
    losses.append(final)
    fitted = values(theta)
    for n in params:
        hist[n].append(fitted[n])
    return FitResult(
        params=fitted,
        scene=problem.scene(scene, theta),
        loss=jnp.stack(losses),
        history={n: jnp.stack(v) for n, v in hist.items()},
        trajectory=_run(problem, scene, theta),
    )
