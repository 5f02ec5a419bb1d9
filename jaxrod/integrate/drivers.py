"""Time integration of a `Scene`: `solve` (pure, differentiable, vmappable) and `simulate` (host I/O).

`solve` is one jitted `lax.scan` over the steps of `jaxrod.step` that returns the saved frames as a
`Trajectory`; `jax.grad` through it is memory-bounded by checkpointing (see `solve`). `jaxrod.fit` and
`jaxrod.ensemble` are built on it.

Both run a stepper (`jaxrod.Midpoint`, `jaxrod.RKC`, `jaxrod.Adaptive` or your own
`jaxrod.AbstractStepper`) and know nothing of the fluid model or the method: the stepper takes the step,
the scene's fluid model owns its part of it.

`simulate` integrates in chunks for long runs: the jitted chunk advances `frames_per_chunk × save_every`
steps of the stepper and returns the saved frames; nothing inside it calls the host. Between chunks the
host appends the frames to the HDF5 file (`jaxrod.io`), flushes, and advances a tqdm progress bar. The
chunk is compiled once per scene structure and stepper: parameters are array leaves.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from ..output.trajectory import Trajectory, concatenate
from ..scene import Scene
from ..scene.state import State, as_rods, like
from . import timestep
from .adaptive import Adaptive
from .chebyshev import RKC
from .step import QUANTITIES, all_finite, elastic_energy, fluid_energy, initial_state, nonfinite_code
from .steppers import AbstractStepper, Midpoint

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


def _frame(scene: Scene, state: State, k, dt, t0):
    return {"t": t0 + k * dt, "step": k, **_frame_out(scene, state)}


_first_frame = eqx.filter_jit(_frame)  # the initial frame of `simulate`, compiled (op by op it took ~20 ms)


def _take(method, scene: Scene, state: State, dt, carry):
    """`method(scene, state, dt, carry)` (a stepper's `step` or `start`), with the state's clock advanced
    by Δt when the stepper returned a state without one (a stepper written before `State.t`)."""
    new, carry = method(scene, state, dt, carry)
    if new.t is None and state.t is not None:
        new = State(new.rod, new.u, state.t + dt)
    return new, carry


def _advance(stepper: AbstractStepper, scene: Scene, dt, k):
    """The step `(state, carry) → (state, carry)` of step number `k` (traced): the stepper's `start` for
    the first step of a run from t = 0, `step` otherwise."""
    if not _has_start(stepper):
        return lambda s, v: _take(stepper.step, scene, s, dt, v)
    return lambda s, v: jax.lax.cond(
        k == 0,
        lambda s, v: _take(stepper.start, scene, s, dt, v),
        lambda s, v: _take(stepper.step, scene, s, dt, v),
        s,
        v,
    )


def _pick(good, a, b):
    """The pytree `a` where `good`, else `b` (leaf by leaf)."""
    return jax.tree.map(lambda x, y: jnp.where(good, x, y), a, b)


@eqx.filter_jit
def _chunk(
    stepper: AbstractStepper, scene: Scene, state: State, v, k0, k_stop, dt, t0, frames: int, save_every: int
):
    """Up to `frames` frames of `save_every` steps each from step `k0` (the last ending at `k_stop`, a
    traced bound: the host runs fewer frames per call without recompiling; frames past it take
    no steps). `v` is the stepper's carry (RKC's power-iteration vector), carried from call to call so
    that the result does not depend on where the calls split the run.

    The steps of a frame are one `lax.fori_loop` of `stepper.step` with nothing else in its body: no
    branch and no check per step (`scripts/bench/bench_driver.py`). Only the first step of a run from t = 0,
    the stepper's `start`, runs before the frames, behind one `lax.cond` per call. The state is checked
    for non-finite values at the end of each frame; a frame that ends non-finite is not kept: the chunk
    returns the state at its start, stops advancing, and the host re-runs that frame step by step
    (`_locate`) to name the first bad step and quantity exactly.

    Returns `(state, v, k, ok, frames)`: the state, carry and step number after the last finite frame,
    whether every frame was finite, and the frames (`"ok"` marks those that were; the others repeat the
    last finite state)."""
    idt = k0.dtype

    def first(s, v, k):
        new, v1 = _advance(stepper, scene, dt, k)(s, v)
        good = nonfinite_code(new) == 0
        return _pick(good, new, s), _pick(good, v1, v), jnp.where(good, k + 1, k), good

    base, ok = k0, jnp.asarray(True)
    if _has_start(stepper):
        state, v, k0, ok = jax.lax.cond(
            (k0 == 0) & (k_stop > 0), first, lambda s, v, k: (s, v, k, ok), state, v, k0
        )

    def frame(carry, i):
        state, v, k, ok = carry
        target = jnp.minimum(base + (i + 1) * save_every, k_stop)
        n = jnp.where(ok, jnp.maximum(target - k, 0), 0)
        body = lambda _, c: _take(stepper.step, scene, c[0], dt, c[1])
        new, v1 = jax.lax.fori_loop(jnp.zeros((), idt), n, body, (state, v))
        good = ok & (nonfinite_code(new) == 0)
        state, v, k = _pick(good, new, state), _pick(good, v1, v), jnp.where(good, k + n, k)
        kept = good & (base + i * save_every < k_stop)
        return (state, v, k, good), {**_frame(scene, state, k, dt, t0), "ok": kept}

    (state, v, k, ok), out = jax.lax.scan(frame, (state, v, k0, ok), jnp.arange(frames, dtype=idt))
    return state, v, k, ok, out


@eqx.filter_jit
def _locate(stepper: AbstractStepper, scene: Scene, state: State, v, k0, k_stop, dt):
    """The first step in `(k0, k_stop]` after which the state is non-finite, stepping one at a time
    from the finite `state` at step `k0`, and the code of its first non-finite quantity (`QUANTITIES`);
    `(-1, 0)` if none, and the stepper's carry after that step (for `verify`). Compiled only when a run
    has gone non-finite (`_chunk`)."""

    def one(c):
        s, v, k, bad, code = c
        new, v = _advance(stepper, scene, dt, k)(s, v)
        c = nonfinite_code(new)
        return new, v, k + 1, jnp.where(c > 0, k + 1, bad), c

    init = (state, v, k0, jnp.asarray(-1, k0.dtype), jnp.int32(0))
    _, v, _, bad, code = jax.lax.while_loop(lambda c: (c[3] < 0) & (c[2] < k_stop), one, init)
    return bad, code, v


@eqx.filter_jit
def _init(stepper: AbstractStepper, scene: Scene, state: State):
    """The stepper's carry from the first state (RKC: the warmed-up power-iteration vector)."""
    return stepper.init(scene, state)


def _check(scene, t1, dt, save_every, stepper: AbstractStepper, where="simulate"):
    """The checks of every integrator's arguments; returns the number of steps t1/dt."""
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
    stepper.check(scene, where)
    return int(n)


def _frame_out(scene: Scene, state: State):
    rods = as_rods(state.rod)
    return {
        "X": like(state.rod, [r.X for r in rods]),
        "D": like(state.rod, [r.D for r in rods]),
        "energy": elastic_energy(scene, state),
        "kinetic_energy": fluid_energy(scene, state),
    }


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


def _nonfinite(X, D):
    """Whether any saved centerline point or triad (of any rod: `X`, `D` may be tuples) is non-finite
    (the check of `solve` and `ensemble`)."""
    return ~all_finite(jax.tree.leaves((X, D)))


def _steps(advance, sc, n: int, K: int):
    """`n` steps (static) of the carry `sc` by `advance` as `jax.checkpoint`ed segments of at most `K`
    steps: reverse-mode AD stores the carry at segment boundaries and recomputes each segment's steps
    once."""

    def segment(m):
        run = lambda sc: jax.lax.scan(lambda c, _: (advance(c), None), sc, None, length=m)[0]
        return jax.checkpoint(run, prevent_cse=False)

    if n // K:
        sc = jax.lax.scan(lambda s, _: (segment(K)(s), None), sc, None, length=n // K)[0]
    if n % K:
        sc = segment(n % K)(sc)
    return sc


def _frames(advance, out, sc, F: int, S: int, K: int):
    """`F` frames of `S` steps each of the carry `sc`, `out(sc)` saved after each; checkpoint segments of
    `K` steps (K < S: within a frame; K ≥ S: groups of K // S frames)."""

    def frame(s, _):
        s = _steps(advance, s, S, min(K, S))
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


def _has_start(stepper: AbstractStepper) -> bool:
    """Whether the stepper's first step differs from its other steps (`AbstractStepper.start`)."""
    return type(stepper).start is not AbstractStepper.start


def _solve_run(scene: Scene, dt, steps: int, save_every: int, K: int, stepper: AbstractStepper):
    """`(Trajectory, carry)`: the frames of `solve` and the stepper's final carry (for `verify`).

    A stepper with its own first step (`start`) takes it before the loop of steps, and the loop's first
    step is skipped (a `lax.cond` on a flag in the carry), so the frames keep their layout and the step
    is compiled no more often than without it."""
    state = initial_state(scene)
    F, r = divmod(steps, save_every)
    c0 = stepper.init(scene, state)
    if _has_start(stepper) and steps:
        first = lambda c: _take(stepper.start, scene, c[0], dt, c[1])
        state1, c1 = jax.checkpoint(first, prevent_cse=False)((state, c0))
        sc = (state1, c1, jnp.asarray(True))

        def advance(sc):
            taken = lambda sc: (*_take(stepper.step, scene, sc[0], dt, sc[1]), sc[2])
            return jax.lax.cond(sc[2], lambda sc: (sc[0], sc[1], jnp.asarray(False)), taken, sc)
    else:
        sc = (state, c0)
        advance = lambda sc: _take(stepper.step, scene, sc[0], dt, sc[1])
    out = lambda sc: _frame_out(scene, sc[0])
    parts = [jax.tree.map(lambda x: x[None], _frame_out(scene, state))]
    sc, o = _frames(advance, out, sc, F, save_every, K)
    if o is not None:
        parts.append(o)
    k = [jnp.zeros(1, jnp.int32), save_every * jnp.arange(1, F + 1, dtype=jnp.int32)]
    if r:
        sc = _steps(advance, sc, r, K)
        parts.append(jax.tree.map(lambda x: x[None], out(sc)))
        k.append(jnp.asarray([steps], jnp.int32))
    state = sc[0]
    fr = jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)
    k = jnp.concatenate(k)
    tr = Trajectory(
        t=k.astype(dt.dtype) * dt,
        X=fr["X"],
        D=fr["D"],
        energy=fr["energy"],
        kinetic_energy=fr["kinetic_energy"],
        step=k,
        ds=like(scene.rod, [r.ds for r in scene.rods]),
        u=state.u,
        closed=like(scene.rod, [r.closed for r in scene.rods]),
    )
    return tr, sc[1]


def _solve_impl(scene: Scene, dt, steps: int, save_every: int, K: int, stepper: AbstractStepper):
    """The `Trajectory` of `solve` (no checks; `jaxrod.ensemble` vmaps it)."""
    return _solve_run(scene, dt, steps, save_every, K, stepper)[0]


_solve = eqx.filter_jit(_solve_impl)
_solve_jit = eqx.filter_jit(_solve_run)


def _default_checkpoint(scene: Scene, K, where: str, stepper: AbstractStepper | None = None) -> int:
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


def solve(
    scene: Scene,
    t1: float,
    dt: float,
    *,
    save_every: int = 1,
    checkpoint_every: int | None = None,
    throw: bool = True,
    stepper: AbstractStepper | None = None,
) -> Trajectory:
    """Integrate `scene` from t = 0 to `t1` with step `dt` and return the saved frames: the pure,
    differentiable counterpart of `simulate` (no files, no progress bar).

    One jitted `lax.scan` over the steps of `stepper` (default `jaxrod.Midpoint()`: `jaxrod.step`). It can be
    differentiated with `jax.grad` / `eqx.filter_grad` with respect to every array leaf of the scene: the
    moduli a, b, κ, the fluid parameters μ, ρ (or the `Dry` drags) and the initial rod `scene.rod`; and
    it can be `vmap`ped over them (`jaxrod.ensemble`).

    **Memory of the gradient.** The steps run in `jax.checkpoint`ed segments of `checkpoint_every` steps:
    reverse mode stores the state at the segment boundaries (N/K states for N steps) and, while going
    back, recomputes one segment at a time storing its K steps' intermediates. Memory is
    ~ (N/K)·|state| + K·|step intermediates| + the saved frames, instead of N·|step intermediates|; the
    price is one extra forward pass. The forward run is unaffected. `scripts/bench/bench_grad.py` measures it.

    **Arguments:**

    - `scene`: a `jaxrod.Scene`; `t1` ≥ 0 and `dt` > 0 with t1/dt an integer (Python numbers: they fix
      the number of steps).
    - `save_every`: steps between saved frames (frame 0 is the initial state; the last is at t1).
    - `checkpoint_every`: K, steps per checkpointed segment (a positive integer; default 4 for `Stokes`
      and `Dry`, whose state is the rod alone, and 16 for `NavierStokes`, whose state holds u; divided
      by the stepper's rate evaluations per step over 2, at least 1: 1 for RKC with s ≥ 8 stages).
    - `throw`: raise when a saved frame is non-finite (and, for RKC with a fixed stage count, when the
      stiffness outgrew the stages: `jaxrod.StabilityError`): `NonFiniteError` naming the step, the time
      and the quantity of the first non-finite frame (the frames are in its `trajectory`); inside the caller's
      `jit`/`grad` (traced values) through `eqx.error_if`.
    - `stepper`: the time-stepping method, a `jaxrod.AbstractStepper` (default `jaxrod.Midpoint()`) or
      its method string. `jaxrod.Adaptive` and `jaxrod.RKC()` are reverse-mode differentiable too: on a
      concrete scene `solve` fixes RKC's stage count from the initial stiffness (`RKC.prepare`); in a
      scene traced by the caller's `jit`/`grad`, prepare the stepper outside or pass `stages=`.

    **Returns:** a `jaxrod.Trajectory` of jax arrays, `u` the final velocity for `NavierStokes`.
    """
    stepper = stepper_for("solve", stepper)
    steps = _check(scene, t1, dt, save_every, stepper, "solve")
    _default_checkpoint(scene, checkpoint_every, "solve")  # checked before any computing
    throw = _checks.boolean("solve", "throw", throw)
    dtype = scene.rods[0].X.dtype
    if not _checks.is_traced(scene):
        stepper = stepper.prepare(scene, float(dt))
    K = _default_checkpoint(scene, checkpoint_every, "solve", stepper)
    tr, carry = _solve_jit(scene, jnp.asarray(dt, dtype), steps, int(save_every), K, stepper)
    if _checks.is_traced(tr.X):  # inside the caller's jit/grad/vmap: the checks run in the graph
        if not throw:
            return tr
        msg = (
            "solve: the state turned non-finite (rerun outside jit, or with jaxrod.simulate, to find the "
            "step and quantity; or reduce dt)."
        )
        unstable = (
            f"solve: the stiffness rose beyond what the fixed stages of {stepper} keep stable (rerun "
            "outside jit to see by how much; raise stages or reduce dt)."
        )
        X = eqx.error_if(tr.X, stepper.unstable(carry, jnp.asarray(dt, dtype)), unstable)
        return eqx.tree_at(lambda t: t.X, tr, eqx.error_if(X, _nonfinite(tr.X, tr.D), msg))
    stepper.verify(carry, float(dt), "solve", throw=throw, trajectory=tr)
    if not throw:
        return tr
    if bool(_nonfinite(tr.X, tr.D)):
        raise NonFiniteError(
            f"solve: the state turned non-finite: {nonfinite_report(tr)}. Reduce dt (jaxrod.stable_dt "
            "estimates the explicit limit), or rerun with jaxrod.simulate to find the exact step.",
            tr,
        )
    return tr


FLUSH_SECONDS = 10.0
"""Wall time between flushes of `simulate`'s frames to the file (and progress-bar updates), about."""


def simulate(
    scene: Scene,
    t1: float,
    dt: float,
    *,
    save_every: int = 1,
    out=None,
    resume=None,
    progress: bool = True,
    frames_per_chunk: int | None = None,
    save_fluid: bool = False,
    method: str = "midpoint",
    tol: float = 1e-8,
    attrs: dict | None = None,
    check_dt: str = "warn",
    overwrite: bool = False,
    stepper: AbstractStepper | None = None,
) -> Trajectory:
    """Integrate `scene` from t = 0 to `t1` with step `dt`, saving every `save_every` steps.

    **Arguments:**

    - `scene`: a `jaxrod.Scene`; `t1` ≥ 0 and `dt` > 0 with t1/dt an integer (the number of steps).
    - `save_every`: steps between saved frames (frame 0 is the initial state; the last frame is at t1).
    - `out`: HDF5 path; frames are appended and flushed as they come (`jaxrod.io`), with an XDMF
      sidecar at the end. Its folder must exist, and an existing file is an error unless `overwrite`.
    - `resume`: path of a file written by an earlier (possibly killed) run of the same scene and run
      settings: continue from its last complete frame, appending to it. `t1` is the final time of the
      whole run (it may be later than the earlier run's, to extend it). The file is checked first (see
      **Resume**).
    - `progress`: tqdm progress bar (steps).
    - `frames_per_chunk`: frames per call of the jitted chunk. Default: as many as take about
      `FLUSH_SECONDS` (10 s) of wall time, measured as the run goes (at most about 2000 steps), so a
      killed run keeps its progress and the progress bar moves. The results do not depend on it.
    - `save_fluid`: for NS scenes, also save the velocity at the end of every chunk (`/fluid/u`).
    - `method`, `tol`: the string aliases of the steppers: `"midpoint"` (`Midpoint()`), `"rkc"`
      (`RKC()`) or `"adaptive"` (`Adaptive(rtol=tol, atol=tol)`, `tol` > 0); superseded by `stepper`
      (a `method` other than the stepper's own is an error).
    - `attrs`: extra HDF5 attributes (the CLI stores its command line here): numbers, strings, booleans.
    - `check_dt`: `"warn"` (default), `"raise"` or `"off"`: compare `dt` of the explicit schemes with the
      estimated stability limit `jaxrod.stable_dt(scene)` and warn (`jaxrod.StabilityWarning`) or raise
      `ValueError` with a suggested Δt when it is above (see `jaxrod.timestep`; not for `"adaptive"`).
    - `overwrite`: replace an existing `out` file (default `False`: `FileExistsError`).
    - `stepper`: the time-stepping method, a `jaxrod.AbstractStepper`: `jaxrod.Midpoint()` (the explicit
      second-order step of each fluid model, `jaxrod.step`), `jaxrod.RKC(...)` (Stokes and Dry:
      second-order Runge–Kutta–Chebyshev steps of any dt, as many stages per step as the stiffness
      needs; for stiff b it reaches a given time in far fewer rate evaluations than the explicit step at
      its limit) or `jaxrod.Adaptive(rtol, atol)` (Stokes and Dry: diffrax, Bogacki–Shampine 3(2) with a
      PID step-size controller on every interval dt). Default: from `method`.

    **Resume.** The file must have been written by the same scene and run: the run's dt, save_every,
    stepper and the stepper's settings; the node count, closedness and Δs; the moduli a, b and κ; the
    fluid model, its parameters, the grid and the delta; the couples switch; the dtype; and the same
    initial rod. Each difference is named, with both values, in one `jaxrod.ResumeError`; so is a `t1`
    before the file's last frame. A damaged file (a frame not completely written) continues from the last
    complete frame before the damage (`jaxrod.io.DamagedFileWarning`). Once the check passes, the final
    state is that of an uninterrupted run.

    **Returns:** a `jaxrod.Trajectory` (with `out` or `resume`, every frame of the file).

    **Raises:** `TypeError`/`ValueError` for bad arguments, before any computing; `FileExistsError`,
    `FileNotFoundError` for the output path; `jaxrod.ResumeError`, `jaxrod.io.FileFormatError` for a
    file that cannot be resumed; `NonFiniteError` naming the step, the time and the first non-finite
    quantity when the state turns non-finite (the frames before it are written). `simulate` runs on the
    host (files, progress bar): under `jax.grad`/`jit`/`vmap` it raises `TypeError`; differentiate
    `jaxrod.solve` instead.
    """
    from ..output import io

    where = "simulate"
    if _checks.is_traced(scene):
        raise TypeError(
            "simulate: the scene holds traced values (simulate was called inside jax.grad, jit or vmap). "
            "simulate writes files and drives a progress bar on the host; for gradients and batches use "
            "jaxrod.solve (pure and differentiable), jaxrod.fit or jaxrod.ensemble."
        )
    tol = _checks.real(where, "tol", tol, positive=True)
    stepper = stepper_for(where, stepper, method, tol)
    steps = _check(scene, t1, dt, save_every, stepper)
    progress = _checks.boolean(where, "progress", progress)
    save_fluid = _checks.boolean(where, "save_fluid", save_fluid)
    if frames_per_chunk is not None:
        frames_per_chunk = _checks.integer(where, "frames_per_chunk", frames_per_chunk, 1)
    attrs = io.check_attrs(attrs)
    timestep.check_dt(scene, float(dt), check_dt, where, explicit=stepper.explicit)
    t1, dt, save_every = float(t1), float(dt), int(save_every)
    run = _run_attrs(t1, dt, save_every, stepper)
    if resume is not None and out is not None and Path(resume) != Path(out):
        raise ValueError(
            f"simulate: pass out= (a new file) or resume= (continue a file), not both; got out = {out!r}, "
            f"resume = {resume!r}."
        )
    dtype = scene.rods[0].X.dtype
    state = initial_state(scene)
    k_done, parts = 0, []
    path, writer = None, None
    if resume is not None:
        path = io._path(resume, where)
        T, X, D, k_done, _, u = io.check_resume(path, scene, run)
        io.truncate(path, T)
        # The saved frame as it is (no constructor checks: the triads of a long float32 run have drifted
        # from orthonormality by round-off, as they have in the uninterrupted run).
        rods = [
            eqx.tree_at(lambda r: (r.X, r.D), r, (jnp.asarray(x, dtype), jnp.asarray(d, dtype)))
            for r, x, d in zip(scene.rods, as_rods(X), as_rods(D))
        ]
        t_last = float(np.asarray(k_done) * dt)
        state = State(
            like(scene.rod, rods), None if u is None else jnp.asarray(u, dtype), jnp.asarray(t_last, dtype)
        )
        writer = io.Writer(path, scene, _extended(io.attributes(path), t1), resume=True)
    elif out is not None:
        path = io.check_output(out, overwrite)
        writer = io.Writer(path, scene, {**run, **attrs}, fluid_snapshots=save_fluid)
    idt = jnp.int64 if jax.config.jax_enable_x64 else jnp.int32
    dt_arr, t0 = jnp.asarray(dt, dtype), jnp.asarray(0.0, dtype)
    if resume is None:
        first = jax.device_get(_first_frame(scene, state, jnp.asarray(0, idt), dt_arr, t0))
        _emit(writer, parts, {k: jax.tree.map(lambda a: np.asarray(a)[None], v) for k, v in first.items()})
        _checkpoint(writer, state, 0.0, save_fluid)

    remaining = steps - k_done
    n_frames = math.ceil(remaining / save_every) if remaining > 0 else 0
    # The chunk's static capacity (one compilation); each call runs `count` ≤ capacity frames. Rounded up
    # to a power of two, so that runs of other lengths mostly reuse the compiled chunk.
    capacity = frames_per_chunk or max(
        1, min(1 << max(n_frames - 1, 0).bit_length(), 2000 // save_every or 1)
    )
    count = capacity if frames_per_chunk else 1
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, initial=k_done, unit="step", desc=f"jaxrod {scene.kind}")
    k = jnp.asarray(k_done, idt)
    v = _init(stepper, scene, state) if n_frames else None
    try:
        done = 0
        while done < n_frames:
            nf = min(count, n_frames - done)
            k_stop = jnp.asarray(min(steps, k_done + (done + nf) * save_every), idt)
            start = time.perf_counter()
            state, v, k, ok, frames = _chunk(
                stepper, scene, state, v, k, k_stop, dt_arr, t0, capacity, save_every
            )
            frames = jax.device_get(frames)
            good = np.asarray(frames.pop("ok"))[:nf]
            frames = {
                key: jax.tree.map(lambda a: np.asarray(a)[:nf][good], val) for key, val in frames.items()
            }
            if not bool(ok):
                # The frame that went non-finite, re-run one step at a time from its finite start.
                bad, code, v_bad = _locate(stepper, scene, state, v, k, k_stop, dt_arr)
                bad, code = int(bad), int(code)
                _emit(writer, parts, frames)
                if len(frames["step"]):  # the restart state of the last finite frame, for resume
                    _checkpoint(writer, state, float(frames["t"][-1]), save_fluid)
                if writer is not None:
                    writer.close()
                kept = f"; the frames before it are in {path}" if path else ""
                tr = io.load(path) if path else concatenate(parts, *_layout(scene))
                # The stepper's own account first, when it has one (RKC: more stages needed than its
                # max_stages, or fixed stages outgrown by the stiffness).
                stepper.verify(v_bad, dt, where, trajectory=tr)
                where_bad = (
                    f"at step {bad} (t = {bad * dt:.6g}): first non-finite quantity {QUANTITIES[code]}"
                    if bad >= 0  # a state that was non-finite at the frame's end but not after any step
                    else f"between steps {int(k)} and {int(k_stop)}"
                )
                raise NonFiniteError(
                    f"simulate: the state turned non-finite {where_bad}{kept}. Try a smaller dt.", tr
                )
            _emit(writer, parts, frames)
            done += nf
            _checkpoint(writer, state, float(frames["t"][-1]), save_fluid)
            if bar is not None:
                bar.update(int(frames["step"][-1]) - bar.n)
            if not frames_per_chunk:  # about FLUSH_SECONDS per call, from the rate of this one
                per_frame = (time.perf_counter() - start) / nf
                count = max(1, min(capacity, int(FLUSH_SECONDS / max(per_frame, 1e-9))))
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    if path is not None:
        io.write_xdmf(path)
        tr = io.load(path)
    else:
        tr = concatenate(parts, *_layout(scene), u=state.u)
    if n_frames:
        stepper.verify(v, dt, where, trajectory=tr)
    return tr


def _layout(scene: Scene):
    """`(ds, closed)` of the scene's rod (tuples for several rods), for `Trajectory`."""
    return like(scene.rod, [r.ds for r in scene.rods]), like(scene.rod, [r.closed for r in scene.rods])


def _extended(file_attrs: dict, t1: float) -> dict:
    """The attributes a resumed run updates: `run.t1` (and the CLI's stored config) when it extends the
    earlier run."""
    if t1 <= float(file_attrs.get("run.t1", -np.inf)):
        return {}
    new = {"run.t1": t1}
    if "config" in file_attrs:
        import json

        try:
            cfg = json.loads(file_attrs["config"])
            new["config"] = json.dumps({**cfg, "t1": t1})
        except (TypeError, ValueError):
            pass
    return new


def _emit(writer, parts, frames):
    if writer is not None:
        writer.append(frames)
    else:
        parts.append(frames)


def _checkpoint(writer, state: State, t: float, save_fluid: bool):
    """After frames are written: the NS restart state for them, and the optional velocity snapshot."""
    if writer is None:
        return
    if writer.ns:
        writer.write_state(state.u, writer.frames)
    if save_fluid and state.u is not None:
        writer.snapshot(t, state.u)


def _run_attrs(t1, dt, save_every, stepper: AbstractStepper):
    return {
        "run.t1": float(t1),
        "run.dt": float(dt),
        "run.save_every": int(save_every),
        **stepper.attributes(),
    }
