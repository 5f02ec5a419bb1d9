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

import functools
import inspect
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from .._memory import require
from ..output.trajectory import Trajectory, of_rods
from ..rod.rod import _is_concrete
from ..scene import Scene
from ..scene.state import State
from .adaptive import Adaptive
from .chebyshev import RKC
from .step import all_finite, elastic_energy, fluid_energy, initial_state, nonfinite_code
from .steppers import FINE, UNSTABLE, AbstractStepper, Midpoint, refuse_noise
from .timestep import StabilityError, StabilityWarning, _leaves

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
    if isinstance(stepper, type) and issubclass(stepper, AbstractStepper):
        raise TypeError(
            f"{where}: stepper must be a {kinds}, an instance; got the class {stepper.__name__} (call it: "
            f"jaxrod.{stepper.__name__}())."
        )
    _checks.instance(where, "stepper", stepper, AbstractStepper, kinds)
    if method not in (None, Midpoint.name, stepper.name):
        raise ValueError(
            f"{where}: pass stepper= or method=, not both; got stepper = {stepper}, method = {method!r}."
        )
    return stepper


class NonFiniteError(StabilityError):
    """Raised by `simulate`, `solve` and `ensemble` when the state turns non-finite. The message names
    the step, the time and the first non-finite quantity (and for `ensemble` the member and its
    parameters); the frames are kept in the exception's `trajectory` (for `simulate` those before the
    failure, which are also in the HDF5 file). A non-finite state is the last stage of an instability,
    so this is a `jaxrod.StabilityError`: `except jaxrod.StabilityError` catches every run that blew
    up, finite or not (a `solve` that failed a stability check before it turned non-finite says where,
    in this message)."""


def check_run(scene, t1, dt, save_every, where="simulate", members: int = 1) -> int:
    """The checks of every driver's arguments; returns the number of steps t1/dt.

    `save_every` may exceed the number of steps: the frames are then the initial state and the state
    at t1 (the last frame is always at t1). The saved frames, which every driver ends up holding in
    memory (`members` runs of them for `ensemble`), must fit (`jaxrod._memory.require`)."""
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
    every = _checks.integer(where, "save_every (steps between saved frames)", save_every, 1)
    frames = n // every + 1 + (1 if n % every else 0)
    of, each = (f" of {members} members", " each") if members > 1 else ("", "")
    require(
        where,
        f"the saved frames{of} (t1/dt = {n:.4g} steps, save_every = {every}: {frames:.4g} frames{each})",
        members * frames * frame_bytes(scene),
        "Are t1 and dt in the scene's time units? Raise save_every, or shorten t1"
        + (", or run fewer members at a time." if members > 1 else "."),
    )
    return int(n)


def thermal_key(where: str, scene: Scene, key, *, batch: int | None = None, kT=None):
    """The random key a driver runs with (on the host, before any computing): `None` for a
    deterministic run, the checked key (`_checks.random_key`; `batch` keys for `ensemble`) for a thermal
    one. A scene whose temperature kT is concrete and 0 everywhere runs the deterministic program, key
    or not (its noise would be zero). **Raises:** `ValueError` for kT > 0 without a key and for a key
    with a fluid model that has no temperature (`AbstractFluid.temperature`); `TypeError` for a key of
    the wrong type. `kT`
    (optional) replaces the scene's temperature: an ensemble's members' values."""
    if key is not None:
        key = _checks.random_key(where, key, batch=batch)
    if kT is None:
        kT = scene.fluid.temperature()
    name = type(scene.fluid).__name__
    if kT is None:
        if key is not None:
            raise ValueError(
                f"{where}: key draws the thermal noise of a scene at temperature kT > 0, but the fluid model "
                f"{name} has no temperature (Dry, Stokes and FreeSpace have kT); got a key. Leave key=None."
            )
        return None
    if _checks.is_traced(kT):
        hot = True  # decided in the run (`initial_state` stops a keyless run at kT > 0)
    else:
        hot = bool(np.any(np.asarray(kT) > 0))
        if not hot:
            return None
        if key is None:
            raise ValueError(
                f"{where}: the scene's fluid {name} is at temperature kT = {_checks.show(kT)} > 0: pass "
                "key=jax.random.key(seed), the random key of its noise (the same key gives the same run), "
                "or set kT = 0."
            )
        _check_link_barrier(where, scene, float(np.max(np.asarray(kT))))
    return key


LINK_BARRIER = 25.0
"""The least barrier a/(2Δs), in kT, of the rotation between neighbouring triads at a thermal run's
start (`thermal_key` warns below it). Eq. (68) measures that rotation by its sine, so the bend and
twist energy of a link turns over at π/2 and vanishes again at π, where the twist has slipped by a
turn; a closed rod's linking number changes. Measured with the DNA minicircle (a = 50, a₃ = 100, kT = 1;
`scripts/results/validate_minicircle.json`): barriers of 6, 12.5 and 21 kT slipped within t = 3, 12 and
40, 28 kT kept Lk over every run."""


def _check_link_barrier(where: str, scene: Scene, kT: float) -> None:
    """`jaxrod.StabilityWarning` when a rod's link barrier min(a)/(2Δs) is below `LINK_BARRIER` kT."""
    for i, (rod, m) in enumerate(zip(scene.rods, scene.moduli_list)):
        if not _is_concrete(rod.ds, m.a):
            continue
        a, ds = float(np.min(np.asarray(m.a))), float(np.min(np.asarray(rod.ds)))
        barrier = a / (2 * ds)
        if barrier < LINK_BARRIER * kT:
            which = f"rod {i}" if scene.several else "the rod"
            warnings.warn(
                f"{where}: at kT = {kT:g} the barrier of the rotation between neighbouring triads of "
                f"{which}, min(a)/(2Δs) = {barrier:.3g}, is {barrier / kT:.3g} kT, below {LINK_BARRIER:g} "
                "kT: the noise can turn a link past π/2, where the discrete curvature of eq. (68) turns "
                "over, and its twist slips (a closed rod's linking number changes). Refine the rod to Δs ≤ "
                f"min(a)/({2 * LINK_BARRIER:g} kT) = {a / (2 * LINK_BARRIER * kT):.3g} "
                "(docs/temperature.md).",
                StabilityWarning,
                stacklevel=3,
            )


def check_stepper(stepper: AbstractStepper, scene: Scene, dt, where: str, key, **kw) -> AbstractStepper:
    """`stepper.check(scene, dt, where, **kw)`, with `noise=True` for a thermal run (`key` not `None`):
    a stepper of your own whose `check` has no `noise` argument takes no noise, and is refused."""
    if key is None:
        return stepper.check(scene, dt, where, **kw)
    if "noise" not in inspect.signature(stepper.check).parameters:
        refuse_noise(stepper, where)
    return stepper.check(scene, dt, where, noise=True, **kw)


def frame_bytes(scene: Scene) -> int:
    """The bytes of one saved frame (`frame_out`, with t and step): X and D of every rod, the energies."""
    item = np.dtype(scene.rods[0].X.dtype).itemsize
    values = sum(r.X.size + r.D.size for r in scene.rods) + 4
    return int(values * item)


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
    msg = f"{where}: checkpoint_every must be a positive integer (steps); got {_checks.show(K)}."
    if isinstance(K, (bool, np.bool_)) or not _checks._real_scalar(K):
        raise TypeError(msg)
    if not np.isfinite(float(K)) or int(K) != K or K < 1:
        raise ValueError(msg)
    return int(K)


def advance(stepper: AbstractStepper, scene: Scene, dt):
    """The step of every driver: `(state, carry, code)` → the same after one step of `stepper`, `code`
    the largest `info` so far. The step sees the scene's terms with the state's caches
    (`Scene.cached`), which are refreshed after it at the new rods (`Scene.refresh`: a neighbour list
    rebuilt only when a point has moved too far)."""

    def one(c):
        state, carry, code = c
        caches = state.caches
        state, carry, info = stepper.step(scene.cached(caches), state, dt, carry)
        if caches is not None:  # from the caches before the step (a stepper's own State may drop them)
            state = state.cached(scene.refresh(state.rods, caches))
        return state, carry, jnp.maximum(code, info)

    return one


def start(stepper: AbstractStepper, scene: Scene, state: State, dt):
    """The triple `advance` works on, at the start of a run from `state`, with the terms' caches built
    at its rods (`Scene.refresh`)."""
    state = state.cached(scene.refresh(state.rods))
    return state, stepper.init(scene, state, dt), jnp.zeros((), jnp.int32)


# ----------------------------------------------------------------------------------------------------
# The stability checks, once per frame (docs/time-stepping.md).

ROSE, MOVED = 1, 2
"""The checks a frame can fail: the total energy of a passive scene rose beyond its tolerance
(`energy_tolerance`); a point moved farther than its limit in the frame's last step (`step_limits`)."""

CHECKED = {ROSE: "the total energy", MOVED: "the step of a point"}

ROUNDOFF = 64.0
"""C of `energy_tolerance`. Stable runs near the limit, saved every step, rose by at most 0.015 (Dry,
float32), 0.004 (Stokes, float32) and 1.9 (Stokes with RKC at Δt = 0.4, ~18 stages, float32: each
stage adds its own rounding) of the tolerance with C = 8, and never in float64
(`scripts/bench/bench_stability.py`); 64 leaves RKC in float32 a margin of 4 and is still round-off:
~10⁻¹² of E in float64, ~5·10⁻⁴ in float32."""


def step_limits(scene: Scene) -> tuple:
    """Per rod, the farthest a point may move in one step: its Δs, or the fluid's resolution (the grid
    spacing h, `AbstractFluid.resolution`) where smaller."""
    h = scene.fluid.resolution()
    return tuple(jnp.minimum(r.ds, h) if np.isfinite(h) else r.ds for r in scene.rods)


def moved(scene: Scene, before, after):
    """The largest displacement of a point from `before` to `after` (tuples of X, one per rod) over its
    limit (`step_limits`): above 1, the step moved a point too far. Scalars, or along a leading axis."""
    ratios = [
        jnp.max(jnp.sqrt(jnp.sum((b - a) ** 2, axis=-1)), axis=-1) / lim
        for a, b, lim in zip(before, after, step_limits(scene))
    ]
    return jnp.stack(ratios).max(axis=0) if len(ratios) > 1 else ratios[0]


def roundoff_scale(scene: Scene, X):
    """`(A, B)` of the round-off part A·(|E_before| + |E_after|) + B of `energy_tolerance`, from the
    centerlines `X` (a tuple, one `(M, 3)` array per rod) of the state a run or a chunk starts from.

    The elastic terms are built from differences X_{i+1} − X_i ~ Δs of coordinates ~ |X|, so each
    carries a relative error ~ ε|X|/Δs: the energy's is ε(|X|/Δs)|E| and, where E is near its floor,
    the energy of a round-off displacement ε|X| at every node, ε² Σ M(b|X|² + a)/Δs (b, a the largest
    moduli of each rod). A and B are `ROUNDOFF` times these, ε of the scene's dtype, |X| the largest
    coordinate plus Δs."""
    eps = jnp.finfo(scene.rods[0].X.dtype).eps
    ds_min = functools.reduce(jnp.minimum, [r.ds for r in scene.rods])
    xs = functools.reduce(jnp.maximum, [jnp.max(jnp.abs(x)) for x in X]) + ds_min
    floor = sum(
        x.shape[-2] * (jnp.max(m.b) * xs**2 + jnp.max(m.a)) / r.ds
        for x, r, m in zip(X, scene.rods, scene.moduli_list)
    )
    return ROUNDOFF * eps * xs / ds_min, ROUNDOFF * eps * eps * floor


def energy_tolerance(scene: Scene, scale, e_before, e_after, k_before, k_after, thermal: bool = False):
    """How far the total energy E + K of a passive scene may rise from one frame (`e_before` its total
    energy, `k_before` the fluid's part) to the next: round-off of evaluating E (`scale`, from
    `roundoff_scale`), plus the fluid's slack (`AbstractFluid.energy_slack`, 0 for quasi-static
    models). Broadcasts over frames."""
    A, B = scale
    tol = A * (jnp.abs(e_before) + jnp.abs(e_after)) + B + scene.fluid.energy_slack(k_before, k_after)
    if thermal:  # at kT > 0 the energy fluctuates by ~kT per mode: no energy check (docs/temperature.md)
        tol = jnp.where(jnp.max(scene.fluid.temperature()) > 0, jnp.inf, tol)
    return tol


def frame_checks(scene: Scene, scale, e_before, k_before, X_last, out, ratio=None, thermal: bool = False):
    """`(check, rise, tolerance, moved)` of a frame `out` (`frame_out`) after the frame `(e_before,
    k_before)` (its energies), `X_last` the centerline before the frame's last step: `check` 0, `ROSE`
    or `MOVED` (the first that failed), the energy's rise and its tolerance (`energy_tolerance` with
    `scale`; inf in a scene that is not passive: its terms may feed energy in) and the ratio of `moved`
    (or the given `ratio`). Broadcasts over frames."""
    ratio = moved(scene, X_last, out["X"]) if ratio is None else ratio
    e_after = out["energy"] + out["kinetic_energy"]
    rise = e_after - (e_before + k_before)
    if scene.passive:
        tol = energy_tolerance(
            scene, scale, e_before + k_before, e_after, k_before, out["kinetic_energy"], thermal
        )
    else:
        tol = jnp.full_like(rise, jnp.inf)
    check = jnp.where(rise > tol, ROSE, jnp.where(ratio > 1, MOVED, 0)).astype(jnp.int32)
    return check, rise, tol, ratio


def frame_out(scene: Scene, state: State):
    """What a saved frame holds: the rods' X and D (tuples, one entry per rod), the elastic and the
    fluid energy (the terms' energies with the state's caches, `jaxrod.Scene.cached`: a run's
    contact list, not a fresh search at every frame)."""
    scene = scene.cached(state.caches)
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


def diagnose(
    stepper: AbstractStepper, code, carry, dt, where: str, *, throw=True, trajectory=None, scene=None
) -> None:
    """On the host, after a run: the stepper's message for the run's largest `code` (over ensemble
    members too): `jaxrod.StabilityError` for `UNSTABLE` (with `throw=False` a warning), a
    `jaxrod.StabilityWarning` for `MARGIN`, nothing for `FINE`; then the first failed stability check
    (`encode`) of a run whose saved frames are finite (a non-finite run is the caller's
    `NonFiniteError`), as a `StabilityError` naming the member (a batched `code`), the frame's step and
    time, the quantity, and `dt` against `jaxrod.stable_dt(scene)` (with `scene`)."""
    codes = np.asarray(code).ravel()
    parts = [decode(c) for c in codes]
    worst = max(p[0] for p in parts)
    if worst != FINE:
        msg = stepper.failure(worst, carry, float(dt), where)
        if worst >= UNSTABLE and throw:
            raise StabilityError(msg, trajectory)
        warnings.warn(msg, StabilityWarning, stacklevel=3)
    msg = check_report(code, trajectory, float(dt), where, scene)
    if msg is None:
        return
    if throw:
        raise StabilityError(msg, trajectory)
    warnings.warn(msg, StabilityWarning, stacklevel=3)


def check_report(code, trajectory, dt: float, where: str, scene=None, finite_only: bool = True):
    """The message of the first failed stability check encoded in `code` (`encode`; batched over
    ensemble members: the first member that failed), read with the saved frames of `trajectory`;
    `None` when none failed, or, with `finite_only`, when any saved frame is non-finite (the caller
    raises `NonFiniteError` for it first, as it did before the checks)."""
    codes = np.asarray(code).ravel()
    batched = np.ndim(code) > 0
    if trajectory is None or not any(decode(c)[1] for c in codes):
        return None
    if finite_only and not all(
        np.all(np.isfinite(np.asarray(x))) for x in jax.tree.leaves((trajectory.X, trajectory.D))
    ):
        return None  # the caller's NonFiniteError comes first (for every member)
    for i, c in enumerate(codes):
        _, check, f = decode(c)
        if not check:
            continue
        tr = trajectory.member(i) if batched else trajectory
        E = np.asarray(tr.energy, np.float64) + np.asarray(tr.kinetic_energy, np.float64)
        steps_, ts = np.asarray(tr.step), np.asarray(tr.t)
        detail = (
            f"rose from {E[f - 1]:.6g} at step {int(steps_[f - 1])} to {E[f]:.6g} (a passive scene's may "
            "only fall, to round-off)"
            if check == ROSE
            else "exceeded the point's limit, its rod's Δs or the grid spacing h, in the frame's last step"
        )
        member = f" in member {i} of {len(codes)}" if batched else ""
        return check_message(where, check, int(steps_[f]), float(ts[f]), dt, scene, detail, member)
    return None


def check_message(
    where, check, step, t, dt, scene, detail, member="", kept="the frames are in its trajectory"
) -> str:
    """The one-line message of a failed stability check (`frame_checks`)."""
    est = ""
    if scene is not None:
        if _is_concrete(*_leaves(scene)):
            limit = float(scene.fluid.stable_dt(scene))
            est = f" against jaxrod.stable_dt = {limit:.3g}, the explicit step's estimated limit"
    return (
        f"{where}: the run turned unstable{member} at the frame ending at step {step} (t = {t:.6g}): "
        f"{CHECKED[check]} {detail}; dt = {dt:g}{est}. Reduce dt (or raise the stepper's accuracy); "
        f"{kept}."
    )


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


def with_last(step):
    """`step` on the pair `(triple, X)`: X the centerline (a tuple, one per rod) before the step, so that a
    frame's last step can be checked (`frame_checks`) without any check inside the loop."""
    return lambda c: (step(c[0]), tuple(r.X for r in c[0][0].rods))


def encode(code, check, frame):
    """A run's code with its first failed check: `code` (the stepper's largest `info`, < 4) plus
    4 × (2 × frame + check) when `check` (`ROSE` 1, `MOVED` 2) failed at saved frame `frame`: still
    ≥ `UNSTABLE` for the callers that ask only that (`jaxrod.fit` counts such a run as J = +inf)."""
    return code + jnp.where(check > 0, 4 * (2 * frame + check), 0).astype(jnp.int32)


def decode(code: int) -> tuple[int, int, int]:
    """`(stepper code, check, frame)` of a code from `encode` (check 0: none failed)."""
    code = int(code)
    c = code >> 2
    if c == 0:
        return code & 3, 0, -1
    check = MOVED if c % 2 == 0 else ROSE
    return code & 3, check, (c - check) // 2


def run(
    scene: Scene, dt, n: int, save_every: int, K: int, stepper: AbstractStepper, checks: bool = True,
    key=None, checked: bool = False,
):  # fmt: skip
    """`(Trajectory, carry, code)`: the frames of `n` steps from the scene's initial state (with the random
    `key` of a thermal run) saved every
    `save_every` (and at the last step), the stepper's final carry and the run's largest `info`, with
    the first saved frame that failed a stability check (`frame_checks`) encoded in it (`encode`;
    `checks=False` leaves them out, for the benchmark). The trajectory has the form of `scene.rod`."""
    state = initial_state(scene, key=key, checked=checked)
    F, r = divmod(n, save_every)
    step = advance(stepper, scene, dt)
    X0 = tuple(rd.X for rd in state.rods)
    if checks:
        step = with_last(step)
        out = lambda sc: {
            **frame_out(scene, sc[0][0]),
            "moved": moved(scene, sc[1], tuple(rd.X for rd in sc[0][0].rods)),
        }
        sc0 = (start(stepper, scene, state, dt), X0)
        first = {**frame_out(scene, state), "moved": jnp.zeros((), state.t.dtype)}
    else:
        out = lambda sc: frame_out(scene, sc[0])
        sc0 = start(stepper, scene, state, dt)
        first = frame_out(scene, state)
    parts = [jax.tree.map(lambda x: x[None], first)]
    sc, o = frames(step, out, sc0, F, save_every, K)
    if o is not None:
        parts.append(o)
    k = [jnp.zeros(1, jnp.int32), save_every * jnp.arange(1, F + 1, dtype=jnp.int32)]
    if r:
        sc = steps(step, sc, r, K)
        parts.append(jax.tree.map(lambda x: x[None], out(sc)))
        k.append(jnp.asarray([n], jnp.int32))
    triple = sc[0] if checks else sc
    fr = jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)
    code = triple[2]
    if checks:
        ratio = fr.pop("moved")
        e, kin = fr["energy"], fr["kinetic_energy"]
        after = {"X": tuple(x[1:] for x in fr["X"]), "energy": e[1:], "kinetic_energy": kin[1:]}
        scale = roundoff_scale(scene, X0)
        check = frame_checks(
            scene, scale, e[:-1], kin[:-1], None, after, ratio=ratio[1:], thermal=key is not None
        )[0]
        bad = check > 0
        i = jnp.argmax(bad)
        code = encode(code, jnp.where(jnp.any(bad), check[i], 0), i + 1)
    k = jnp.concatenate(k)
    tr = trajectory(scene, {**fr, "t": k.astype(dt.dtype) * dt, "step": k}, triple[0].u)
    return tr, triple[1], code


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
    out = {"t": t0 + k * dt, "step": k, **frame_out(scene, state)}
    if state.key is not None:  # the key after the frame's last step: a resumed run continues from it
        out["key"] = jax.random.key_data(state.key)
    return out


first_frame = eqx.filter_jit(_frame)  # the initial frame of `simulate`, compiled (op by op it took ~20 ms)


@eqx.filter_jit
def init(stepper: AbstractStepper, scene: Scene, state: State, dt):
    """The triple of `advance` at the start of a `simulate` run (RKC: the warmed-up power iteration)."""
    return start(stepper, scene, state, dt)


@eqx.filter_jit
def chunk(
    stepper: AbstractStepper, scene: Scene, sc, k0, k_stop, dt, t0, frames: int, save_every: int,
    checks: bool = True,
):  # fmt: skip
    """Up to `frames` frames of `save_every` steps each from step `k0` (the last ending at `k_stop`, a
    traced bound: the host runs fewer frames per call without recompiling; frames past it take
    no steps). `sc` is the triple `(state, carry, code)` of `advance`, carried from call to call so
    that the result does not depend on where the calls split the run.

    The steps of a frame are one `lax.fori_loop` of `advance` with nothing else in its body: no branch
    and no check per step (`scripts/bench/bench_driver.py`). With the checks, a frame's steps are that
    loop run twice by a `lax.scan` of two (n − 1 steps, then the last), which keeps the centerline
    before the last step and compiles the step once (carrying the centerline through the loop instead
    cost ~5 µs a step on the 64-node Dry ring). At the end of each frame the state is checked: for
    non-finite values, for the stepper's `UNSTABLE`, and (`checks`, the default; off only for
    `scripts/bench/bench_stability.py`) by `frame_checks` against the frame before: the total energy
    of a passive scene and the frame's last step. A frame that fails is not kept: the chunk returns the
    triple at its start and stops advancing; for a non-finite frame the host re-runs it step by step
    (`locate`) to name the first bad step and quantity exactly.

    Returns `(sc, k, status, frames, failed)`: the triple and step number after the last good frame,
    the status of the first failed frame (0: none; `NONFINITE`, `STEPPER`, or `CHECK + check`), the
    frames (`"ok"` marks those kept, the others are not to be read; `"rise"`, `"tolerance"`, `"moved"`
    the checks' values), and the
    stepper's carry after the failed frame (for its message)."""
    idt = k0.dtype
    step = advance(stepper, scene, dt)
    Xs = lambda st: tuple(r.X for r in st.rods)

    scale = roundoff_scale(scene, Xs(sc[0]))  # once per chunk, from its first state

    def frame(carry, i):
        sc, k, status, last, failed = carry
        ok = status == 0
        target = jnp.minimum(k0 + (i + 1) * save_every, k_stop)
        n = jnp.where(ok, jnp.maximum(target - k, 0), 0)
        zero = jnp.zeros((), idt)
        if checks:  # n − 1 steps, then the last: one loop body, the centerline after each part kept
            parts = jnp.stack([jnp.maximum(n - 1, 0), jnp.minimum(n, 1)])

            def part(c, m):
                c = jax.lax.fori_loop(zero, m, lambda _, c: step(c), c)
                return c, Xs(c[0])

            new, X_parts = jax.lax.scan(part, sc, parts)
            X_last = tuple(x[0] for x in X_parts)  # after n − 1 steps
        else:
            new = jax.lax.fori_loop(zero, n, lambda _, c: step(c), sc)
        out = _frame(scene, new[0], k + n, dt, t0)
        now = jnp.where(nonfinite_code(new[0]) == 0, 0, NONFINITE)
        values = {}
        if checks:
            now = jnp.where(now == 0, jnp.where(new[2] >= UNSTABLE, STEPPER, 0), now)
            check, rise, tol, ratio = frame_checks(
                scene, scale, last[0], last[1], X_last, out, thermal=sc[0].key is not None
            )
            now = jnp.where(now == 0, jnp.where(check > 0, CHECK + check, 0), now).astype(jnp.int32)
            values = {"rise": rise, "tolerance": tol, "moved": ratio}
        good = ok & (now == 0)
        failed = _pick(ok & ~good, new[1], failed)
        sc, k = _pick(good, new, sc), jnp.where(good, k + n, k)
        last = _pick(good, (out["energy"], out["kinetic_energy"]), last)
        status = jnp.where(ok, now, status)
        kept = good & (k0 + i * save_every < k_stop)  # the host keeps these frames only
        return (sc, k, status, last, failed), {**out, "ok": kept, **values}

    first = frame_out(scene, sc[0])
    c0 = (sc, k0, jnp.zeros((), jnp.int32), (first["energy"], first["kinetic_energy"]), sc[1])
    (sc, k, status, _, failed), out = jax.lax.scan(frame, c0, jnp.arange(frames, dtype=idt))
    return sc, k, status, out, failed


NONFINITE, STEPPER, CHECK = 1, 2, 2
"""The statuses of `chunk`'s first failed frame: non-finite, the stepper's `UNSTABLE`, and
`CHECK + check` for a failed `frame_checks` (`ROSE`, `MOVED`)."""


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
