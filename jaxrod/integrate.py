"""Time integration of a `Scene`: `solve` (pure, differentiable, vmappable) and `simulate` (host I/O).

`solve` is one jitted `lax.scan` over the steps of `jaxrod.step.step` that returns the saved frames as a
`Trajectory`; `jax.grad` through it is memory-bounded by checkpointing (see `solve`). `jaxrod.fit` and
`jaxrod.ensemble` are built on it.

`simulate` integrates in chunks for long runs: the jitted chunk advances `frames_per_chunk × save_every`
steps of `jaxrod.step.step` (or of an adaptive diffrax solve, `method="adaptive"`) and returns the saved
frames; nothing inside it calls the host. Between chunks the host appends the frames to the HDF5 file
(`jaxrod.io`), flushes, and advances a tqdm progress bar. The chunk is compiled once per scene
structure: parameters are array leaves.
"""

from __future__ import annotations

import math
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import timestep
from .adaptive import adaptive_interval
from .chebyshev import rkc_step, spectral_radius
from .rod import Rod
from .scene import Dry, NavierStokes, Scene, Stokes
from .step import QUANTITIES, State, elastic_energy, fluid_energy, initial_state, nonfinite_code, step
from .trajectory import Trajectory, concatenate


class NonFiniteError(FloatingPointError):
    """Raised by `simulate` when the state turns non-finite; the frames before it are kept (in the
    returned exception's `trajectory` and in the HDF5 file)."""

    def __init__(self, message, trajectory=None):
        super().__init__(message)
        self.trajectory = trajectory


def _frame(scene: Scene, state: State, k, dt, t0):
    return {"t": t0 + k * dt, "step": k, **_frame_out(scene, state)}


@eqx.filter_jit
def _chunk(scene: Scene, state: State, k0, n_total, dt, t0, frames: int, save_every: int, method: str, tol):
    """`frames` frames of `save_every` steps from step `k0`; steps beyond `n_total` are skipped (the
    last chunk). Returns (state, k, first bad step or −1, its quantity code, frames)."""

    def one(carry, _):
        state, v, k, bad, code = carry
        active = k < n_total
        if method == "adaptive":
            new = jax.lax.cond(active, lambda s: adaptive_interval(scene, s, dt, tol), lambda s: s, state)
        elif method == "rkc":
            new, v = jax.lax.cond(
                active, lambda s, v: rkc_step(scene, s, dt, v)[:2], lambda s, v: (s, v), state, v
            )
        else:
            new = jax.lax.cond(active, lambda s: step(scene, s, dt), lambda s: s, state)
        k1 = k + active.astype(k.dtype)
        c = nonfinite_code(new)
        first = (bad < 0) & (c > 0)
        return (new, v, k1, jnp.where(first, k1, bad), jnp.where(first, c, code)), None

    def frame(carry, _):
        carry, _ = jax.lax.scan(one, carry, None, length=save_every)
        state, k = carry[0], carry[2]
        return carry, _frame(scene, state, k, dt, t0)

    # RKC: the power-iteration vector, warmed up on the chunk's first state (20 rate evaluations)
    v = spectral_radius(scene, state, iters=20)[1] if method == "rkc" else None
    init = (state, v, k0, jnp.asarray(-1, k0.dtype), jnp.int32(0))
    (state, _, k, bad, code), out = jax.lax.scan(frame, init, None, length=frames)
    return state, k, bad, code, out


def _check(scene, t1, dt, save_every, method, where="simulate"):
    if not isinstance(scene, Scene):
        raise ValueError(f"{where}: scene must be a jaxrod.Scene; got {type(scene).__name__}.")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"{where}: dt must be positive and finite; got dt = {dt!r}.")
    if not (np.isfinite(t1) and t1 >= 0):
        raise ValueError(f"{where}: t1 must be non-negative and finite; got t1 = {t1!r}.")
    steps = t1 / dt
    n = round(steps)
    if abs(steps - n) > 1e-6 * max(1.0, steps):
        raise ValueError(f"{where}: t1/dt must be an integer number of steps; got t1/dt = {steps!r}.")
    if isinstance(save_every, bool) or int(save_every) != save_every or save_every < 1:
        raise ValueError(f"{where}: save_every must be a positive integer (steps); got {save_every!r}.")
    if method not in ("midpoint", "adaptive", "rkc"):
        raise ValueError(f"{where}: method must be 'midpoint', 'adaptive' or 'rkc'; got {method!r}.")
    if method in ("adaptive", "rkc") and not isinstance(scene.fluid, (Stokes, Dry)):
        raise ValueError(
            f"{where}: method={method!r} is for Stokes and Dry scenes (NS has a fluid state); got "
            f"{type(scene.fluid).__name__}."
        )
    return int(n)


def _frame_out(scene: Scene, state: State):
    return {
        "X": state.rod.X,
        "D": state.rod.D,
        "energy": elastic_energy(scene, state),
        "kinetic_energy": fluid_energy(scene, state),
    }


def _nonfinite(X, D):
    """Whether any saved centerline point or triad is non-finite (the check of `solve` and `ensemble`)."""
    return ~(jnp.all(jnp.isfinite(X)) & jnp.all(jnp.isfinite(D)))


def _steps(scene: Scene, state: State, dt, n: int, K: int) -> State:
    """`n` steps (static) as `jax.checkpoint`ed segments of at most `K` steps: reverse-mode AD stores
    the state at segment boundaries and recomputes each segment's steps once."""

    def segment(m):
        run = lambda s: jax.lax.scan(lambda s, _: (step(scene, s, dt), None), s, None, length=m)[0]
        return jax.checkpoint(run, prevent_cse=False)

    if n // K:
        state = jax.lax.scan(lambda s, _: (segment(K)(s), None), state, None, length=n // K)[0]
    if n % K:
        state = segment(n % K)(state)
    return state


def _frames(scene: Scene, state: State, dt, F: int, S: int, K: int):
    """`F` frames of `S` steps each; checkpoint segments of `K` steps (K < S: within a frame; K ≥ S:
    groups of K // S frames)."""

    def frame(s, _):
        s = _steps(scene, s, dt, S, min(K, S))
        return s, _frame_out(scene, s)

    if F == 0:
        return state, None
    if S >= K:
        return jax.lax.scan(frame, state, None, length=F)

    def group(G):
        return jax.checkpoint(lambda s: jax.lax.scan(frame, s, None, length=G), prevent_cse=False)

    G = K // S
    parts = []
    if F // G:
        state, out = jax.lax.scan(lambda s, _: group(G)(s), state, None, length=F // G)
        parts.append(jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:]), out))
    if F % G:
        state, out = group(F % G)(state)
        parts.append(out)
    return state, jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)


def _solve_impl(scene: Scene, dt, steps: int, save_every: int, K: int, throw: bool):
    state = initial_state(scene)
    F, r = divmod(steps, save_every)
    first = jax.tree.map(lambda x: x[None], _frame_out(scene, state))
    state, out = _frames(scene, state, dt, F, save_every, K)
    parts = [first] + ([out] if out is not None else [])
    k = [jnp.zeros(1, jnp.int32), save_every * jnp.arange(1, F + 1, dtype=jnp.int32)]
    if r:
        state = _steps(scene, state, dt, r, K)
        parts.append(jax.tree.map(lambda x: x[None], _frame_out(scene, state)))
        k.append(jnp.asarray([steps], jnp.int32))
    fr = jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)
    k = jnp.concatenate(k)
    if throw:
        fr["X"] = eqx.error_if(
            fr["X"],
            _nonfinite(fr["X"], fr["D"]),
            "solve: the state turned non-finite (rerun with jaxrod.simulate to find the step and quantity, "
            "or reduce dt).",
        )
    return Trajectory(
        t=k.astype(dt.dtype) * dt,
        X=fr["X"],
        D=fr["D"],
        energy=fr["energy"],
        kinetic_energy=fr["kinetic_energy"],
        step=k,
        ds=scene.rod.ds,
        u=state.u,
        closed=scene.rod.closed,
    )


_solve = eqx.filter_jit(_solve_impl)


def _default_checkpoint(scene: Scene, K, where: str) -> int:
    """`checkpoint_every`: the default is 4 for `Stokes` and `Dry` (their state is the rod alone, so
    checkpoints are cheap, while a segment's intermediates hold grid fields: `scripts/bench_grad.py`) and
    16 for `NavierStokes` (its state holds the velocity field, so fewer checkpoints)."""
    if K is None:
        return 16 if isinstance(scene.fluid, NavierStokes) else 4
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
) -> Trajectory:
    """Integrate `scene` from t = 0 to `t1` with step `dt` and return the saved frames: the pure,
    differentiable counterpart of `simulate` (no files, no progress bar).

    One jitted `lax.scan` over the steps of `jaxrod.step` (the schemes of its docstring). It can be
    differentiated with `jax.grad` / `eqx.filter_grad` with respect to every array leaf of the scene: the
    moduli a, b, κ, the fluid parameters μ, ρ (or the `Dry` drags) and the initial rod `scene.rod`; and
    it can be `vmap`ped over them (`jaxrod.ensemble`).

    **Memory of the gradient.** The steps run in `jax.checkpoint`ed segments of `checkpoint_every` steps:
    reverse mode stores the state at the segment boundaries (N/K states for N steps) and, while going
    back, recomputes one segment at a time storing its K steps' intermediates. Memory is
    ~ (N/K)·|state| + K·|step intermediates| + the saved frames, instead of N·|step intermediates|; the
    price is one extra forward pass. The forward run is unaffected. `scripts/bench_grad.py` measures it.

    **Arguments:**

    - `scene`: a `jaxrod.Scene`; `t1` ≥ 0 and `dt` > 0 with t1/dt an integer (Python numbers: they fix
      the number of steps).
    - `save_every`: steps between saved frames (frame 0 is the initial state; the last is at t1).
    - `checkpoint_every`: K, steps per checkpointed segment (a positive integer; default 4 for `Stokes`
      and `Dry`, whose state is the rod alone, and 16 for `NavierStokes`, whose state holds u).
    - `throw`: raise (through `eqx.error_if`) when a saved frame is non-finite.

    **Returns:** a `jaxrod.Trajectory` of jax arrays, `u` the final velocity for `NavierStokes`.
    """
    steps = _check(scene, t1, dt, save_every, "midpoint", "solve")
    K = _default_checkpoint(scene, checkpoint_every, "solve")
    dtype = scene.rod.X.dtype
    return _solve(scene, jnp.asarray(dt, dtype), steps, int(save_every), K, bool(throw))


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
) -> Trajectory:
    """Integrate `scene` from t = 0 to `t1` with step `dt`, saving every `save_every` steps.

    **Arguments:**

    - `scene`: a `jaxrod.Scene`; `t1` ≥ 0 and `dt` > 0 with t1/dt an integer (the number of steps).
    - `save_every`: steps between saved frames (frame 0 is the initial state; the last frame is at t1).
    - `out`: HDF5 path; frames are appended and flushed chunk by chunk (`jaxrod.io`), with an XDMF
      sidecar at the end.
    - `resume`: path of a file written by an earlier (possibly killed) run of the same scene: continue
      from its last complete frame, appending to it. t1 is the final time of the whole run.
    - `progress`: tqdm progress bar (steps).
    - `frames_per_chunk`: frames per jitted `lax.scan` chunk (default: about 2000 steps per chunk).
    - `save_fluid`: for NS scenes, also save the velocity at the end of every chunk (`/fluid/u`).
    - `method`: `"midpoint"` (the fixed-step schemes of `jaxrod.step`), `"adaptive"` (Stokes and Dry:
      diffrax, Bogacki–Shampine 3(2) with a PID step-size controller on every interval dt, relative and
      absolute tolerance `tol`; see `jaxrod.adaptive`) or `"rkc"` (Stokes and Dry: second-order
      Runge–Kutta–Chebyshev steps of any dt, as many stages per step as the stiffness needs; for stiff b
      it reaches a given time in far fewer rate evaluations than the explicit step at its limit; see
      `jaxrod.chebyshev`).
    - `attrs`: extra HDF5 attributes (the CLI stores its command line here).
    - `check_dt`: `"warn"` (default), `"raise"` or `"off"`: compare `dt` of the explicit schemes with the
      estimated stability limit `jaxrod.stable_dt(scene)` and warn (`jaxrod.StabilityWarning`) or raise
      `ValueError` with a suggested Δt when it is above (see `jaxrod.timestep`; not for `"adaptive"`).

    **Returns:** a `jaxrod.Trajectory` (with `out` or `resume`, every frame of the file).

    **Raises:** `ValueError` for bad arguments; `NonFiniteError` naming the step, the time and the
    first non-finite quantity when the state turns non-finite (the frames before it are written).
    """
    from . import io

    steps = _check(scene, t1, dt, save_every, method)
    timestep.check_dt(scene, float(dt), check_dt, "simulate", explicit=method == "midpoint")
    save_every = int(save_every)
    dtype = scene.rod.X.dtype
    state = initial_state(scene)
    k_done, parts = 0, []
    path = Path(resume if resume is not None else out) if (resume or out) else None
    writer = None
    if resume is not None:
        T, X, D, k_done, _, u = io.read_restart(resume)
        io.truncate(resume, T)
        rod = Rod(jnp.asarray(X, dtype), jnp.asarray(D, dtype), scene.rod.ds, closed=scene.rod.closed)
        state = State(rod, None if u is None else jnp.asarray(u, dtype))
        writer = io.Writer(resume, scene, resume=True)
    elif path is not None:
        writer = io.Writer(
            path,
            scene,
            {**_run_attrs(t1, dt, save_every, method), **(attrs or {})},
            fluid_snapshots=save_fluid,
        )
    if resume is None:
        first = jax.device_get(_frame(scene, state, 0, dt, 0.0))
        _emit(writer, parts, {k: np.asarray(v)[None] for k, v in first.items()})
        _checkpoint(writer, state, 0.0, save_fluid)

    remaining = steps - k_done
    n_frames = math.ceil(remaining / save_every) if remaining > 0 else 0
    if frames_per_chunk is None:
        frames_per_chunk = max(1, min(n_frames, 2000 // save_every or 1))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, initial=k_done, unit="step", desc=f"jaxrod {scene.kind}")
    idt = jnp.int64 if jax.config.jax_enable_x64 else jnp.int32
    k = jnp.asarray(k_done, idt)
    args = (jnp.asarray(steps, idt), jnp.asarray(dt, dtype), jnp.asarray(0.0, dtype))
    try:
        done = 0
        while done < n_frames:
            state, k, bad, code, frames = _chunk(
                scene, state, k, *args, frames_per_chunk, save_every, method, tol
            )
            frames = jax.device_get(frames)
            nf = min(frames_per_chunk, n_frames - done)
            frames = {key: np.asarray(v)[:nf] for key, v in frames.items()}
            bad = int(bad)
            if bad >= 0:
                good = {key: v[frames["step"] < bad] for key, v in frames.items()}
                _emit(writer, parts, good)
                where = f"; the frames before it are in {path}" if path else ""
                tr = io.load(path) if path else concatenate(parts, scene.rod.ds, scene.rod.closed)
                raise NonFiniteError(
                    f"simulate: the state turned non-finite at step {bad} (t = {bad * dt:.6g}): first "
                    f"non-finite quantity {QUANTITIES[int(code)]}{where}. Try a smaller dt.",
                    tr,
                )
            _emit(writer, parts, frames)
            done += nf
            _checkpoint(writer, state, float(frames["t"][-1]), save_fluid)
            if bar is not None:
                bar.update(int(frames["step"][-1]) - bar.n)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    if path is not None:
        io.write_xdmf(path)
        return io.load(path)
    return concatenate(parts, scene.rod.ds, scene.rod.closed, u=state.u)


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


def _run_attrs(t1, dt, save_every, method):
    return {"run.t1": float(t1), "run.dt": float(dt), "run.save_every": int(save_every), "run.method": method}
