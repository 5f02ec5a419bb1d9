"""The run engine of `solve`, `simulate`, `ensemble` and `fit`: one step function, the frames it saves,
and what the drivers make of a run's diagnostic.

Every driver advances the triple `(state, carry, code)` by `advance(stepper, scene, dt)`: the stepper's
`step` (its first step included: a stepper that needs a start-up takes it inside `step`, from its
carry), with `code` the largest `info` so far (`jaxrod.integrate.steppers`: `FINE`, `MARGIN`,
`UNSTABLE`). The drivers differ only in what they keep:

- `run` (for `solve`, `fit` and `ensemble`, which vmaps it): a static number of frames in memory, the
  steps in `jax.checkpoint`ed segments so that reverse mode is memory-bounded (`frames`, `steps`);
- `chunk` (for `simulate`, `jaxrod.integrate.simulate`): up to a static number of frames per call, the
  last ending at a traced step number, each frame checked for non-finite values and not kept when it is
  not, so that the host can write the frames to a file and re-run the failed frame step by step
  (`locate`).

After a run, `diagnose` turns the code into the stepper's message (`AbstractStepper.failure`): an error
for `UNSTABLE`, a warning for `MARGIN`.
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from ..output.trajectory import Trajectory, of_rods
from ..scene import Scene
from ..scene.state import State
from .adaptive import Adaptive
from .chebyshev import RKC
from .step import all_finite, elastic_energy, fluid_energy, initial_state, nonfinite_code
from .steppers import FINE, UNSTABLE, AbstractStepper, Midpoint
from .timestep import StabilityError, StabilityWarning

# The method strings of `simulate(method=...)` and the CLI's `method` key: each names the default
# stepper of its class (`tol` is the adaptive tolerance).
ALIASES = {
    "midpoint": lambda tol: Midpoint(),
    "rkc": lambda tol: RKC(),
    "adaptive": lambda tol: Adaptive(rtol=tol, atol=tol),
}


def stepper_for(where: str, stepper=None, method: str | None = None, tol: float = 1e-8) -> AbstractStepper:
    """The stepper of a driver call: `stepper` (an `AbstractStepper`, or a method string), else the
    alias `method` (a key of `ALIASES`: `"midpoint"`, `"rkc"`, `"adaptive"`; `tol` the adaptive
    tolerance), else `Midpoint()`. With both, `method` must be the stepper's own name or the default
    `"midpoint"`. **Raises:** `TypeError`/`ValueError` naming the argument."""
    if isinstance(stepper, str):
        stepper, method = None, stepper
    if method is not None:
        _checks.choice(where, "method (or stepper, given as a string)", method, tuple(ALIASES))
    if stepper is None:
        return ALIASES[method or Midpoint.name](tol)
    kinds = "jaxrod.AbstractStepper (jaxrod.Midpoint(), RKC(...), Adaptive(...))"
    _checks.instance(where, "stepper", stepper, AbstractStepper, kinds)
    if method not in (None, Midpoint.name, stepper.name):
        raise ValueError(
            f"{where}: pass stepper= or method=, not both; got stepper = {stepper}, method = {method!r}."
        )
    return stepper


class NonFiniteError(FloatingPointError):
    """Raised by `simulate`, `solve` and `ensemble` when the state turns non-finite. The message names
    the step, the time and the first non-finite quantity (and for `ensemble` the member and its
    parameters); the frames are kept in the exception's `trajectory` (for `simulate` those before the
    failure, which are also in the HDF5 file)."""

    def __init__(self, message, trajectory=None):
        super().__init__(message)
        self.trajectory = trajectory


def check_run(scene, t1, dt, save_every, where="simulate") -> int:
    """The checks of every driver's arguments; returns the number of steps t1/dt."""
    _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
    if _checks.is_traced(t1, dt):
        raise TypeError(
            f"{where}: t1 and dt must be concrete numbers (they fix the number of steps); got traced values. "
            "Differentiate with respect to the scene's parameters instead (jaxrod.solve, jaxrod.fit)."
        )
    dt = _checks.real(where, "dt", dt, positive=True)
    t1 = _checks.real(where, "t1", t1, nonnegative=True)
    steps = t1 / dt
    n = round(steps)
    if abs(steps - n) > 1e-6 * max(1.0, steps):
        raise ValueError(
            f"{where}: t1/dt must be an integer number of steps; got t1 = {t1!r}, dt = {dt!r}, "
            f"t1/dt = {steps!r}."
        )
    _checks.integer(where, "save_every (steps between saved frames)", save_every, 1)
    return int(n)


def default_checkpoint(scene: Scene, K, where: str, stepper: AbstractStepper | None = None) -> int:
    """`checkpoint_every`: the fluid model's default, `scene.fluid.checkpoint_every`: 4 for `Stokes` and
    `Dry` (their state is the rod alone, so checkpoints are cheap, while a segment's intermediates hold
    grid fields: `scripts/bench/bench_grad.py`) and 16 for `NavierStokes` (its state holds the velocity field,
    so fewer checkpoints), in midpoint steps of two rate evaluations: a stepper that evaluates more per
    step (`stepper.evaluations_per_step`, RKC's s + 1) gets proportionally fewer steps per segment, at
    least one. For RKC at 20 stages that is 1, which made the Stokes ring's gradient 1.2x faster than 4
    (and its memory smaller): `scripts/bench/bench_fit.py`."""
    if K is None:
        per = 2.0 if stepper is None else float(stepper.evaluations_per_step)
        return max(1, round(int(scene.fluid.checkpoint_every) * 2.0 / per))
    if isinstance(K, bool) or int(K) != K or K < 1:
        raise ValueError(f"{where}: checkpoint_every must be a positive integer (steps); got {K!r}.")
    return int(K)


def advance(stepper: AbstractStepper, scene: Scene, dt):
    """The step of every driver: `(state, carry, code)` → the same after one step of `stepper`, `code`
    the largest `info` so far."""

    def one(c):
        state, carry, code = c
        state, carry, info = stepper.step(scene, state, dt, carry)
        return state, carry, jnp.maximum(code, info)

    return one


def start(stepper: AbstractStepper, scene: Scene, state: State, dt):
    """The triple `advance` works on, at the start of a run from `state`."""
    return state, stepper.init(scene, state, dt), jnp.zeros((), jnp.int32)


def frame_out(scene: Scene, state: State):
    """What a saved frame holds: the rods' X and D (tuples, one entry per rod), the elastic and the
    fluid energy."""
    return {
        "X": tuple(r.X for r in state.rods),
        "D": tuple(r.D for r in state.rods),
        "energy": elastic_energy(scene, state),
        "kinetic_energy": fluid_energy(scene, state),
    }


def layout(scene: Scene) -> tuple:
    """`(ds, closed)` of the scene's rods, tuples (for `jaxrod.output.trajectory.of_rods`)."""
    return tuple(r.ds for r in scene.rods), tuple(r.closed for r in scene.rods)


def trajectory(scene: Scene, frames: dict, u=None) -> Trajectory:
    """The `Trajectory` of a run's frames (`frame_out`, with `t` and `step`) in the form of `scene.rod`."""
    return of_rods(frames, *layout(scene), scene.several, u)


def diagnose(stepper: AbstractStepper, code, carry, dt, where: str, *, throw=True, trajectory=None) -> None:
    """On the host, after a run: the stepper's message for the run's largest `code` (over ensemble
    members too): `jaxrod.StabilityError` for `UNSTABLE` (with `throw=False` a warning), a
    `jaxrod.StabilityWarning` for `MARGIN`, nothing for `FINE`."""
    code = int(np.max(np.asarray(code)))
    if code == FINE:
        return
    msg = stepper.failure(code, carry, float(dt), where)
    if code >= UNSTABLE and throw:
        raise StabilityError(msg, trajectory)
    warnings.warn(msg, StabilityWarning, stacklevel=3)


# ----------------------------------------------------------------------------------------------------
# `run`: static frames in memory, checkpointed for reverse mode (solve, fit, ensemble).


def steps(step, sc, n: int, K: int):
    """`n` steps (static) of the carry `sc` by `step` as `jax.checkpoint`ed segments of at most `K`
    steps: reverse-mode AD stores the carry at segment boundaries and recomputes each segment's steps
    once."""

    def segment(m):
        run = lambda sc: jax.lax.scan(lambda c, _: (step(c), None), sc, None, length=m)[0]
        return jax.checkpoint(run, prevent_cse=False)

    if n // K:
        sc = jax.lax.scan(lambda s, _: (segment(K)(s), None), sc, None, length=n // K)[0]
    if n % K:
        sc = segment(n % K)(sc)
    return sc


def frames(step, out, sc, F: int, S: int, K: int):
    """`F` frames of `S` steps each of the carry `sc`, `out(sc)` saved after each; checkpoint segments of
    `K` steps (K < S: within a frame; K ≥ S: groups of K // S frames)."""

    def frame(s, _):
        s = steps(step, s, S, min(K, S))
        return s, out(s)

    if F == 0:
        return sc, None
    if S >= K:
        return jax.lax.scan(frame, sc, None, length=F)

    def group(G):
        return jax.checkpoint(lambda s: jax.lax.scan(frame, s, None, length=G), prevent_cse=False)

    G = K // S
    parts = []
    if F // G:
        sc, o = jax.lax.scan(lambda s, _: group(G)(s), sc, None, length=F // G)
        parts.append(jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:]), o))
    if F % G:
        sc, o = group(F % G)(sc)
        parts.append(o)
    return sc, jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)


def run(scene: Scene, dt, n: int, save_every: int, K: int, stepper: AbstractStepper):
    """`(Trajectory, carry, code)`: the frames of `n` steps from the scene's initial state saved every
    `save_every` (and at the last step), the stepper's final carry and the run's largest `info`. The
    trajectory has the form of `scene.rod`."""
    state = initial_state(scene)
    F, r = divmod(n, save_every)
    step = advance(stepper, scene, dt)
    out = lambda sc: frame_out(scene, sc[0])
    parts = [jax.tree.map(lambda x: x[None], frame_out(scene, state))]
    sc, o = frames(step, out, start(stepper, scene, state, dt), F, save_every, K)
    if o is not None:
        parts.append(o)
    k = [jnp.zeros(1, jnp.int32), save_every * jnp.arange(1, F + 1, dtype=jnp.int32)]
    if r:
        sc = steps(step, sc, r, K)
        parts.append(jax.tree.map(lambda x: x[None], out(sc)))
        k.append(jnp.asarray([n], jnp.int32))
    state = sc[0]
    fr = jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)
    k = jnp.concatenate(k)
    tr = trajectory(scene, {**fr, "t": k.astype(dt.dtype) * dt, "step": k}, state.u)
    return tr, sc[1], sc[2]


def nonfinite(X, D):
    """Whether any saved centerline point or triad (of any rod: `X`, `D` may be tuples) is non-finite
    (the check of `solve` and `ensemble`)."""
    return ~all_finite(jax.tree.leaves((X, D)))


def nonfinite_report(tr) -> str:
    """Where the saved frames of `tr` (a `Trajectory` of host or device arrays) first turn non-finite:
    the step and time of the first non-finite frame, the quantity, and the last finite frame before it."""
    fields = (("X", "rod.X (centerline)"), ("D", "rod.D (triads)"), ("energy", "the elastic energy"))
    T = len(tr.t)

    def finite(k):  # per frame, over every rod's array
        arrs = [np.asarray(a).reshape(T, -1) for a in jax.tree.leaves(getattr(tr, k))]
        return np.all(np.isfinite(np.concatenate(arrs, axis=1)), axis=1)

    bad = {k: ~finite(k) for k, _ in fields}
    any_bad = np.logical_or.reduce(list(bad.values()))
    if not any_bad.any():
        return "every saved frame is finite"
    i = int(np.flatnonzero(any_bad)[0])
    what = next(label for k, label in fields if bad[k][i])
    step, t = int(np.asarray(tr.step)[i]), float(np.asarray(tr.t)[i])
    before = (
        f"; the frame at step {int(np.asarray(tr.step)[i - 1])} was finite" if i else " (the initial state)"
    )
    return f"first non-finite saved frame at step {step} (t = {t:.6g}), quantity {what}{before}"


# ----------------------------------------------------------------------------------------------------
# `chunk`: frames up to a traced step number, each checked (simulate).


def _pick(good, a, b):
    """The pytree `a` where `good`, else `b` (leaf by leaf)."""
    return jax.tree.map(lambda x, y: jnp.where(good, x, y), a, b)


def _frame(scene: Scene, state: State, k, dt, t0):
    return {"t": t0 + k * dt, "step": k, **frame_out(scene, state)}


first_frame = eqx.filter_jit(_frame)  # the initial frame of `simulate`, compiled (op by op it took ~20 ms)


@eqx.filter_jit
def init(stepper: AbstractStepper, scene: Scene, state: State, dt):
    """The triple of `advance` at the start of a `simulate` run (RKC: the warmed-up power iteration)."""
    return start(stepper, scene, state, dt)


@eqx.filter_jit
def chunk(stepper: AbstractStepper, scene: Scene, sc, k0, k_stop, dt, t0, frames: int, save_every: int):
    """Up to `frames` frames of `save_every` steps each from step `k0` (the last ending at `k_stop`, a
    traced bound: the host runs fewer frames per call without recompiling; frames past it take
    no steps). `sc` is the triple `(state, carry, code)` of `advance`, carried from call to call so
    that the result does not depend on where the calls split the run.

    The steps of a frame are one `lax.fori_loop` of `advance` with nothing else in its body: no branch
    and no check per step (`scripts/bench/bench_driver.py`). The state is checked for non-finite values at the
    end of each frame; a frame that ends non-finite is not kept: the chunk returns the triple at its
    start, stops advancing, and the host re-runs that frame step by step (`locate`) to name the first
    bad step and quantity exactly.

    Returns `(sc, k, ok, frames)`: the triple and step number after the last finite frame, whether every
    frame was finite, and the frames (`"ok"` marks those that were; the others repeat the last finite
    state)."""
    idt = k0.dtype
    step = advance(stepper, scene, dt)

    def frame(carry, i):
        sc, k, ok = carry
        target = jnp.minimum(k0 + (i + 1) * save_every, k_stop)
        n = jnp.where(ok, jnp.maximum(target - k, 0), 0)
        new = jax.lax.fori_loop(jnp.zeros((), idt), n, lambda _, c: step(c), sc)
        good = ok & (nonfinite_code(new[0]) == 0)
        sc, k = _pick(good, new, sc), jnp.where(good, k + n, k)
        kept = good & (k0 + i * save_every < k_stop)
        return (sc, k, good), {**_frame(scene, sc[0], k, dt, t0), "ok": kept}

    (sc, k, ok), out = jax.lax.scan(frame, (sc, k0, jnp.asarray(True)), jnp.arange(frames, dtype=idt))
    return sc, k, ok, out


@eqx.filter_jit
def locate(stepper: AbstractStepper, scene: Scene, sc, k0, k_stop, dt):
    """The first step in `(k0, k_stop]` after which the state is non-finite, stepping one at a time
    from the finite triple `sc` at step `k0`, and the code of its first non-finite quantity
    (`QUANTITIES`); `(-1, 0)` if none; and the triple after that step (for the stepper's diagnostic).
    Compiled only when a run has gone non-finite (`chunk`)."""
    step = advance(stepper, scene, dt)

    def one(c):
        sc, k, bad, code = c
        sc = step(sc)
        c = nonfinite_code(sc[0])
        return sc, k + 1, jnp.where(c > 0, k + 1, bad), c

    c0 = (sc, k0, jnp.asarray(-1, k0.dtype), jnp.int32(0))
    sc, _, bad, code = jax.lax.while_loop(lambda c: (c[2] < 0) & (c[1] < k_stop), one, c0)
    return bad, code, sc
