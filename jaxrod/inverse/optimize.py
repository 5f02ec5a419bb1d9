"""The optimizer loops of `jaxrod.fit`: an optax optimizer on the exact gradient, or an optimistix
least-squares solver on the weighted residuals, one step per iteration; the progress bar; and the
error for an iterate where the simulation turns non-finite.
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .. import _checks
from .problem import _Problem, evaluate, loss_at, loss_gradient

_DEFAULT_OPTIMIZER = optax.adam(0.05)


def is_least_squares(optimizer, where="fit") -> bool:
    """Whether `optimizer` is an optimistix least-squares solver (`False` for an optax optimizer or
    `None`, the default); `TypeError` for neither."""
    if optimizer is None or (
        callable(getattr(optimizer, "init", None)) and callable(getattr(optimizer, "update", None))
    ):
        return False
    import optimistix as optx

    if not isinstance(optimizer, optx.AbstractLeastSquaresSolver):
        raise TypeError(
            f"{where}: optimizer must be an optax.GradientTransformation (with init and update) or an "
            f"optimistix.AbstractLeastSquaresSolver; got {type(optimizer).__name__} "
            f"{_checks.show(optimizer)}."
        )
    return True


class Iterates(eqx.Module):
    """What an optimizer loop gives: the last θ; the loss and the parameter values (dicts name → list) at
    the iterates; the optimizer's last state; `least_squares`: whether the loop was a least-squares
    solver's, whose lists already end at the last θ (an optax loop's end before it)."""

    theta: dict
    loss: list
    history: dict
    state: object
    least_squares: bool
    # At the last θ, where the loop evaluated it (the forward-mode optax loop): (J, r, ∂r/∂θ, the run
    # at the observed frames), from the program of the iterations (`_forward_update`).
    last: tuple | None = None


def minimize(problem: _Problem, scene, theta0, data, optimizer, steps: int, progress: bool) -> Iterates:
    """`steps` iterations of `optimizer` (optax, default `optax.adam(0.05)`, or optimistix) from θ0."""
    loop = _least_squares if is_least_squares(optimizer) else _gradient_steps
    bar = _Progress(steps) if progress else None
    try:
        return loop(problem, scene, theta0, data, optimizer, steps, bar)
    finally:
        if bar is not None:
            bar.close()


class _Progress:
    """A tqdm bar over the iterations, showing the loss."""

    def __init__(self, steps: int):
        from tqdm.auto import tqdm

        self.bar = tqdm(total=int(steps), desc="jaxrod fit", unit="it")

    def __call__(self, value):
        self.bar.update(1)
        self.bar.set_postfix(loss=f"{float(value):.3e}")

    def close(self):
        self.bar.close()


def _nonfinite(problem: _Problem, i: int, current: dict) -> FloatingPointError:
    vals = {k: np.asarray(v).tolist() for k, v in current.items()}
    return FloatingPointError(
        f"fit: the simulation turned non-finite, or failed the runs' stability check (its energy rose or a "
        f"point moved too far in a step: jaxrod.StabilityError), at iteration {i} with parameters {vals} "
        f"(the steps of {problem.stepper} are unstable there): reduce dt or the optimizer's step, or "
        "start closer."
    )


def _gradient_steps(problem: _Problem, scene, theta0, data, optimizer, steps: int, tick) -> Iterates:
    """The optax loop: the loss and the parameters before each update (the values at the last θ follow
    in `fit`, from the run there)."""
    opt = _DEFAULT_OPTIMIZER if optimizer is None else optimizer
    theta, state = theta0, opt.init(theta0)
    losses, hist = [], {k: [] for k in problem.params}
    update = _forward_update if problem.forward else _update
    for _ in range(int(steps)):
        new, state, value, current, _ = update(problem, opt, scene, theta, state, data)
        for k in problem.params:
            hist[k].append(current[k])
        if not np.isfinite(float(value)):
            raise _nonfinite(problem, len(losses), current)
        theta = new
        losses.append(value)
        if tick is not None:
            tick(value)
    last = None
    if problem.forward:
        # The values at the last θ from the same compiled program (its update is not taken).
        value, current, evaluated = _forward_update(problem, opt, scene, theta, state, data)[2:]
        last = (value, current, *evaluated)
    return Iterates(theta, losses, hist, state, False, last)


def _least_squares(problem: _Problem, scene, theta0, data, solver, steps: int, tick) -> Iterates:
    """The optimistix loop: the solver's accepted points, from θ0 (its first step evaluates there and
    accepts it) until `steps` iterations or its `terminate`."""
    import optimistix as optx

    fn, args = _Residual(problem), (scene, data)
    losses, hist = [], {k: [] for k in problem.params}
    state = _lsq_init(solver, fn, theta0, args)
    theta, state, done, result, value = _lsq_step(solver, fn, theta0, args, state)
    done, i = bool(done), 0
    while True:
        value = loss_at(problem, scene, theta, data) if value is None else value
        current = problem.values(scene, theta)
        if not np.isfinite(float(value)):
            raise _nonfinite(problem, i, current)
        for k in problem.params:
            hist[k].append(current[k])
        losses.append(value)
        if i > 0 and tick is not None:
            tick(value)
        if i == int(steps) or done:
            break
        theta, state, done, result, value = _lsq_step(solver, fn, theta, args, state)
        done, i = bool(done), i + 1
        if result != optx.RESULTS.successful:
            warnings.warn(
                f"fit: the least-squares solver stopped at iteration {i}: {optx.RESULTS[result]}",
                RuntimeWarning,
                stacklevel=4,  # at the caller of fit (fit → minimize → this loop)
            )
            done = True
    return Iterates(theta, losses, hist, state, True)


@eqx.filter_jit
def _update(problem: _Problem, opt, scene, theta, state, data):
    """One optax step on the gradient by reverse mode: (θ, state, J and the parameter values at the θ
    given, None)."""
    loss = lambda th: problem.loss(scene, th, data)
    value, grad = jax.value_and_grad(loss)(theta)
    upd, new = opt.update(grad, state, theta, value=value, grad=grad, value_fn=loss)
    return optax.apply_updates(theta, upd), new, value, problem.values(scene, theta), None


@eqx.filter_jit
def _forward_update(problem: _Problem, opt, scene, theta, state, data):
    """One optax step on the gradient 2JᵣᵀWr by forward mode (`jaxrod.inverse.problem.forward_mode`):
    (θ, state, J and the parameter values at the θ given, (r, ∂r/∂θ, the run at the observed frames,
    the scene) there)."""
    jac, (r, value, tr) = evaluate(problem, scene, theta, data)
    grad = loss_gradient(problem, jac, r, data)
    loss = lambda th: problem.loss(scene, th, data)
    upd, new = opt.update(grad, state, theta, value=value, grad=grad, value_fn=loss)
    at = (r, jac, tr, problem.scene(scene, theta, data))
    return optax.apply_updates(theta, upd), new, value, problem.values(scene, theta), at


class _Residual(eqx.Module):
    """The residual function `fn(y, args)` handed to an optimistix solver (static: the problem)."""

    problem: _Problem = eqx.field(static=True)

    def __call__(self, theta, args):
        scene, data = args
        return self.problem.weighted_residual(scene, theta, data)  # (ρ, aux: the run)


_TAGS = frozenset()


@eqx.filter_jit
def _lsq_init(solver, fn, theta, args):
    f_struct, aux_struct = jax.eval_shape(fn, theta, args)
    return solver.init(fn, theta, args, {}, f_struct, aux_struct, _TAGS)


@eqx.filter_jit
def _lsq_step(solver, fn, theta, args, state):
    theta, state, _ = solver.step(fn, theta, args, {}, state, _TAGS)
    done, result = solver.terminate(fn, theta, args, {}, state, _TAGS)
    return theta, state, done, result, _lsq_value(state)


def _lsq_value(state):
    """Σρ² at the solver's accepted θ, from its state (the Gauss–Newton family keeps the residual
    there); `None` for other solvers."""
    residual = getattr(getattr(state, "f_info", None), "residual", None)
    if residual is None:
        return None
    value = jnp.sum(residual**2)
    return jnp.where(jnp.isfinite(value), value, jnp.inf)
