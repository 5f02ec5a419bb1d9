"""The problem set-up of `jaxrod.fit`: the fitted parameters as θ and back, the identifiability check,
and `_Problem`, the static description of a fit whose methods give the run, the residuals and the loss
at θ; the covariance of the fitted values at the optimum. The formulas are in `jaxrod.inverse.fit`'s
docstring.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks, _memory
from ..integrate.drivers import _default_checkpoint, _solve_run
from ..integrate.engine import frame_bytes
from ..integrate.steppers import UNSTABLE, AbstractStepper
from ..output.trajectory import Trajectory
from ..rod.rotation import expmap
from ..scene import Scene
from .observations import Observations, nearest, resample
from .parameters import _component, _fit_log, _parse, _set, check_name, get_parameter

# ------------------------------------------------------------------------------------------------------
# The parameters

EXPERIMENT = (
    "frame.rotation",
    "frame.translation",
    "t0",
    "initial.shape",
    "initial.depth",
    "initial.twist",
    "initial.lk",
)
"""The fitted numbers that belong to the experiment rather than the scene (`jaxrod.inverse.experiment`):
the lab frame's rotation vector and translation, the time offset, and the coefficients of the initial
rod built from the first observed frame. They are fitted as they are (not as logarithms)."""


def scene_params(params) -> tuple:
    """The names of `params` that are the scene's (not in `EXPERIMENT`)."""
    return tuple(p for p in params if p not in EXPERIMENT)


def check_params(scene, params, where="fit") -> tuple[str, ...]:
    """`params` as a tuple of names: each a parameter of `scene` (not the initial rod), and together
    identifiable (`_check_identifiable`); `TypeError` for a `scene` that is not a `jaxrod.Scene`."""
    _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
    if not isinstance(params, (str, tuple, list)):
        raise TypeError(
            f"{where}: params must be a parameter name or a tuple of names (e.g. ('a12', 'a3', 'b')); got "
            f"{type(params).__name__} {_checks.show(params)}."
        )
    params = (params,) if isinstance(params, str) else tuple(params)
    if not params:
        raise ValueError(f"{where}: params must name at least one parameter; got {params!r}.")
    for name in params:
        if name in EXPERIMENT:
            if params.count(name) > 1:
                raise ValueError(
                    f"{where}: params names {name!r} twice; each parameter is fitted once; got params = "
                    f"{params!r}."
                )
            continue
        check_name(scene, name, where=where, what=f"params = {params!r}")
        if _parse(name).kind == "rod":
            raise ValueError(
                f"{where}: params must not hold {name!r}: the initial rod is not a fitted parameter (the "
                f"observed frame 0 is it); got params = {params!r}."
            )
    _check_distinct(scene, scene_params(params), where)
    _check_identifiable(scene, scene_params(params), where)
    return params


def _cells(scene, name) -> set:
    """The values parameter `name` sets: `("moduli", rod, vector, component)` for the moduli (a bare
    name: every rod's), `("fluid", field)`, `("term", k, field)`."""
    p = _parse(name)
    if p.kind == "fluid":
        return {("fluid", p.key)}
    if p.kind == "term":
        return {("term", p.index, p.key)}
    vec, idx = _component(name)
    idx = (0, 1, 2) if idx is None else idx if isinstance(idx, tuple) else (idx,)
    rods = range(len(scene.rods)) if p.index is None else (p.index,)
    return {("moduli", r, vec, i) for r in rods for i in idx}


def _check_distinct(scene, params, where="fit") -> None:
    """`ValueError` when two names of `params` set the same value: the same name twice, or names that
    overlap (`'a'` holds `'a1'`; `'a12'` holds `'a1'` and `'a2'`; a bare moduli name holds every rod's
    `'moduli[i].…'`; in a one-rod scene `'moduli[0].a3'` is `'a3'`): each value has one entry in θ."""
    cells = [_cells(scene, n) for n in params]
    for j in range(len(params)):
        for i in range(j):
            common = cells[i] & cells[j]
            if not common:
                continue
            if params[i] == params[j]:
                raise ValueError(
                    f"{where}: params names {params[i]!r} twice; each parameter is fitted once; got params = "
                    f"{params!r}."
                )
            several = len(scene.rods) > 1
            shared = sorted(
                (f"rod {c[1]}'s " if several else "") + f"{c[2]}{c[3] + 1}" if c[0] == "moduli" else c[-1]
                for c in common
            )
            raise ValueError(
                f"{where}: params {params[i]!r} and {params[j]!r} overlap: both set {', '.join(shared)}; fit "
                f"each value through one name; got params = {params!r}."
            )


def to_device(x, dtype=None):
    """A host value as a JAX array (of `dtype`): `jax.device_put`, which compiles nothing, where
    `jnp.asarray` of a NumPy array compiles a small program for each new shape."""
    return jax.device_put(np.asarray(x, dtype))


def _to_theta(scene, name, v):
    """θ of parameter `name`: its logarithm where the declaration says so (`jaxrod.Parameter.fit_log`,
    the positive moduli a, b), the value itself otherwise (and for the experiment's numbers)."""
    log = np.log if isinstance(v, np.ndarray) else jnp.log
    return log(v) if name not in EXPERIMENT and _fit_log(scene, name) else v


def _from_theta(scene, name, v):
    return jnp.exp(v) if name not in EXPERIMENT and _fit_log(scene, name) else v


def is_log(scene, name) -> bool:
    """Whether parameter `name` is fitted as its logarithm."""
    return name not in EXPERIMENT and _fit_log(scene, name)


def _check_identifiable(scene, params, where="fit"):
    """`ValueError` when `params` cover the scaling direction of a gradient-flow scene (the
    identifiability rule of `jaxrod.inverse.fit`'s docstring): every modulus a_i, b_i of every rod,
    every energy scale of the terms (`AbstractTerm.energy_scales`) and every mobility parameter of the
    fluid model (`AbstractFluid.mobility_scales`, the parameters it declares with `scaling=True`)."""
    fluid = scene.fluid
    mobility = fluid.mobility_scales()
    if not mobility or not all(m in params for m in mobility):
        return
    n_rods = len(scene.rods)
    covered = set()
    for name in params:
        comp = _component(name)
        if comp is None or comp[0] not in ("a", "b"):
            continue
        vec, idx = comp
        idx = (0, 1, 2) if idx is None else idx if isinstance(idx, tuple) else (idx,)
        index = _parse(name).index
        rods = range(n_rods) if index is None else (index,)
        covered.update((r, vec, i) for r in rods for i in idx)
    for r, moduli in enumerate(scene.moduli_list):
        for vec in ("a", "b"):
            v = np.asarray(getattr(moduli, vec))
            for i in range(3):
                if (r, vec, i) not in covered and not np.all(v[..., i] == 0):
                    return
    # The terms' energies must scale too: a term whose energy scale is not fitted breaks the invariance.
    for k, term in enumerate(scene.terms):
        scales = term.energy_scales()
        if scales is None or any(f"terms[{k}].{f}" not in params for f in scales):
            return
    why = (
        "the rod follows a gradient flow whose mobility is inversely proportional to them"
        if fluid.quasi_static
        else "the momentum equation scales as a whole"
    )
    terms = ", every energy scale of the terms" if scene.terms else ""
    raise ValueError(
        f"{where}: params {tuple(params)} cannot all be fitted together: in a {type(fluid).__name__} scene "
        f"scaling every modulus a_i, b_i{terms} and {' and '.join(mobility)} by the same factor λ leaves the "
        f"rod's velocities, hence the trajectory and the loss, unchanged ({why}), so the data cannot tell "
        f"them apart; fix one of them (e.g. leave {mobility[0]!r} out of params, at its known value)."
    )


# ------------------------------------------------------------------------------------------------------
# The problem


def check_stepper(scene, stepper: AbstractStepper, dt: float, where="fit") -> AbstractStepper:
    """The stepper as `fit` runs it (RKC(): the stage count fixed from the initial stiffness, a static
    scan that reverse mode follows); `ValueError` for one that reverse mode cannot follow, and for a
    thermal scene (`fit` fits deterministic runs: kT must be 0)."""
    kT = scene.fluid.temperature()
    if kT is not None and not _checks.is_traced(kT) and np.any(np.asarray(kT) > 0):
        raise ValueError(
            f"{where}: the scene's kT must be 0 ({where} fits deterministic runs); got kT = "
            f"{_checks.show(kT)}. "
            "For a thermal model, differentiate jaxrod.solve(..., key=...) of fixed keys "
            "(docs/temperature.md)."
        )
    stepper = stepper.check(scene, dt, where, differentiate=True)
    if not stepper.differentiable:
        raise ValueError(
            f"{where}: the stepper must be reverse-mode differentiable; got {type(stepper).__name__}, whose "
            "differentiable property is False. Use jaxrod.Midpoint(), jaxrod.Adaptive(...) or jaxrod.RKC()."
        )
    return stepper


class Lab(NamedTuple):
    """The static description of how the observed points relate to the simulation
    (`jaxrod.inverse.experiment`): the `(2, 3)` projection (rows) or `None`; whether θ holds the lab
    frame's rotation and translation (`rigid`); the bounds of a fitted t0 (`None`: the frames are the
    run's saved frames); the Huber scale of a robust loss (`None`: least squares); the initial rod's
    builder (`jaxrod.inverse.experiment.InitialState` with the rod's layout, or `None`: the scene's rod)."""

    projection: tuple | None = None
    rigid: bool = False
    t0_bounds: tuple | None = None
    huber: float | None = None
    initial: object = None
    layout: tuple | None = None  # the initial rod's (closed, number of triads)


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
    # The simulated frames compared (None: all of them, the evenly spaced case); over the rods, whether
    # each rod's centerline is resampled by arclength (then `data` holds its σ) and whether it is
    # closed; the rods whose triads are compared (with `triads`).
    frames: tuple | None = eqx.field(static=True)
    arclength: tuple = eqx.field(static=True)
    closed: tuple = eqx.field(static=True)
    triad_rods: tuple = eqx.field(static=True)
    # Whether the fit differentiates the run in forward mode only (`forward_mode`): then the run needs
    # no checkpoints, and takes the frame's steps as one segment (one copy of the step in the program).
    forward: bool = eqx.field(static=True, default=False)
    lab: Lab = eqx.field(static=True, default=Lab())

    def values(self, scene, theta) -> dict:
        """The parameters' values at θ, a dict name → array."""
        return {n: _from_theta(scene, n, theta[n]) for n in self.params}

    def segments(self) -> int:
        """The number K of shooting segments (`jaxrod.InitialState(segments=K)`; 1 without one)."""
        return 1 if self.lab.initial is None else self.lab.initial.segments

    def _per_segment(self, f, theta, data):
        """`f(θ, data)`, or with K > 1 segments `f` of each segment's θ and data (its coefficients and its
        starting frame, `SEGMENT_THETA`, `SEGMENT_EXTRA`; the rest shared), mapped over the segments
        (`jax.vmap`: the outputs get a leading axis K)."""
        if self.segments() == 1:
            return f(theta, data)
        th = {k: v for k, v in theta.items() if k in SEGMENT_THETA}
        ex = {k: data[4][k] for k in SEGMENT_EXTRA}

        def one(th_k, ex_k):
            return f({**theta, **th_k}, (*data[:4], {**data[4], **ex_k}))

        return jax.vmap(one)(th, ex)

    def scene(self, scene, theta, data=None):
        """The scene at θ: its fitted parameters set and, with an initial-state builder, the initial rod
        built from the first observed frame (held in `data`) and θ's coefficients (with K segments: the
        first segment's)."""
        if self.segments() > 1:
            th = {k: v[0] if k in SEGMENT_THETA else v for k, v in theta.items()}
            ex = {k: v[0] if k in SEGMENT_EXTRA else v for k, v in data[4].items()}
            theta, data = th, (*data[:4], ex)
        return self._scene(scene, theta, data)

    def _scene(self, scene, theta, data):
        for n in scene_params(self.params):
            scene = _set(scene, n, _from_theta(scene, n, theta[n]))
        if self.lab.initial is not None:
            rod = self.lab.initial.rod(theta, data[4], self.lab)
            scene = eqx.tree_at(lambda s: s.rods[0], scene, rod)
            if "initial.lk" in theta:
                # Lk's continuous relaxation: the rod closes at the integer Lk₀ (data), and the fraction
                # θ − Lk₀ acts as the equivalent intrinsic twist κ₃ − 2π(θ − Lk₀)/L, which leaves the
                # energy ½a₃(Ω₃ − κ₃)² and, for a₁ = a₂, the whole motion of the centerline as a uniform
                # extra twist density would (`jaxrod.InitialState`).
                k3 = scene.moduli_list[0].kappa[..., 2]
                shift = 2 * jnp.pi * (theta["initial.lk"] - data[4]["lk"]) / rod.length
                scene = _set(scene, "kappa3", k3 - shift.astype(k3.dtype))
        return scene

    def run(self, scene, theta, data=None):
        """The simulation at θ (with K segments, each segment's, `(K, ...)`). Where the stepper's own
        check fails (RKC's stiffness guard: fixed stages that the stiffness outgrew), the frames are NaN,
        so the loss is +inf like that of an unstable explicit step: line searches shorten the step, and
        `fit` says so if an iterate lands there."""
        return self._per_segment(lambda th, d: self._run(scene, th, d), theta, data)

    def _run(self, scene, theta, data):
        sc = self._scene(scene, theta, data)
        dt = jnp.asarray(self.dt, sc.rods[0].X.dtype)
        if self.forward and self.checkpoint_every is None:
            K = self.save_every
        else:
            K = _default_checkpoint(sc, self.checkpoint_every, "fit", self.stepper)
        tr, _, code = _solve_run(sc, dt, round(self.t1 / self.dt), self.save_every, K, self.stepper)
        bad = code >= UNSTABLE
        return eqx.tree_at(lambda t: t.X, tr, jax.tree.map(lambda x: jnp.where(bad, jnp.nan, x), tr.X))

    def observed_run(self, scene, theta, data=None):
        """The run at the observed frames: its saved frames there, or (a fitted t0) linearly interpolated
        in time between the steps around each t_i − t0 (with K segments, `(K, ...)`)."""
        return self._per_segment(lambda th, d: self._observed_run(scene, th, d), theta, data)

    def _observed_run(self, scene, theta, data):
        tr = self._run(scene, theta, data)
        if self.lab.t0_bounds is None:
            return _select(tr, self.frames)
        return _interpolate(tr, data[4]["t_lab"] - theta["t0"], self.dt)

    def lab_points(self, X, theta, data):
        """Simulated points `(..., M, 3)` in the observed form: moved into the lab frame (x = R X + T,
        R = exp(θ_R×); or the initial rod's fixed placement), projected (P x), and, for projected data,
        translated in the image plane by the fitted (2,) translation (its component along the optical
        axis is not observable)."""
        if self.lab.rigid:
            X = X @ expmap(theta["frame.rotation"]).T
        elif self.lab.initial is not None:
            X = X + data[4]["shift"]
        if self.lab.projection is not None:
            X = X @ jnp.asarray(self.lab.projection, X.dtype).T
        if self.lab.rigid:
            X = X + theta["frame.translation"]
        return X

    def residuals(self, scene, theta, data):
        """(the run at the observed frames, X̃ − X̂ `(T, ΣMo_j, d)`, D − D̂ `(T, ΣM_j, 3, 3)` or None), the
        residuals in the data's units (d = 3, or 2 for projected data), the rods' concatenated along the
        point axis."""
        if self.segments() > 1:
            return self._segment_residuals(scene, theta, data)
        Xo, Do, _, sigma = data[:4]
        tr = self.observed_run(scene, theta, data)
        rods = [tr.part(j) for j in range(len(self.closed))]  # each rod's frames (`part(0)` of one rod: tr)
        X = [self.lab_points(r.X, theta, data) for r in rods]
        X = jnp.concatenate(
            [_match(x, s, c, a) for x, s, c, a in zip(X, sigma, self.closed, self.arclength)], axis=1
        )
        if not self.triads:
            return tr, X - Xo, None
        return tr, X - Xo, jnp.concatenate([rods[j].D for j in self.triad_rods], axis=1) - Do

    def _segment_residuals(self, scene, theta, data):
        """`residuals` of K shooting segments (one rod): each segment's run moved into the lab frame and
        matched with its own observed points, which `data` holds side by side along the point axis
        (`(m, K·Mo, d)`, segment-major)."""
        Xo, sigma = data[0], data[3][0]
        K = self.segments()
        m, KMo = Xo.shape[:2]
        Mo = KMo // K

        def one(th, d):
            tr = self._observed_run(scene, th, d)
            return tr, self.lab_points(tr.X, th, d)

        tr, X = self._per_segment(one, theta, data)  # X: (K, m, M, d)
        split = lambda a: jnp.moveaxis(a.reshape((m, K, Mo) + a.shape[2:]), 1, 0)
        X = jax.vmap(lambda x, s: _match(x, s, self.closed[0], self.arclength[0]))(X, split(sigma))
        X = jnp.moveaxis(X, 0, 1).reshape(Xo.shape)
        return tr, X - Xo, None

    def weights(self, data):
        """The loss's weights of the two residual blocks (J = wX Σ|rX|² + wD Σ‖rD‖²)."""
        Xo, Do, scale = data[:3]
        T, Mo = Xo.shape[:2]
        wD = self.triad_weight / (T * Do.shape[1]) if self.triads else 0.0
        return 1.0 / (T * Mo * scale), wD

    def robust(self, rX):
        """The Huber weights ω = min(1, δ/|r_j|) of the observed points `(T, Mo)` (1 without a robust
        loss): ∂ρ/∂r_j = 2ω r_j for ρ(d) = d² (d ≤ δ), 2δd − δ² (d > δ)."""
        d2 = jnp.sum(rX**2, -1)
        if self.lab.huber is None:
            return jnp.ones_like(d2)
        delta = self.lab.huber
        d = jnp.sqrt(jnp.maximum(d2, delta**2))
        return jnp.where(d2 <= delta**2, 1.0, delta / d)

    def point_loss(self, rX):
        """ρ of each observed point `(T, Mo)`: |r|², or Huber's ρ with the scale δ."""
        d2 = jnp.sum(rX**2, -1)
        if self.lab.huber is None:
            return d2
        delta = self.lab.huber
        d = jnp.sqrt(jnp.maximum(d2, delta**2))
        return jnp.where(d2 <= delta**2, d2, 2 * delta * d - delta**2)

    def loss_of(self, rX, rD, data):
        """J from the residuals."""
        scale = data[2]
        J = jnp.mean(self.point_loss(rX)) / scale
        if self.triads:
            J = J + self.triad_weight * jnp.mean(jnp.sum(rD**2, (-2, -1)))
        # A trial point where the explicit step is unstable gives J = +inf: line searches then shorten the
        # step; for plain gradient steps `fit` stops with an error (below).
        return jnp.where(jnp.isfinite(J), J, jnp.inf)

    def loss(self, scene, theta, data):
        _, rX, rD = self.residuals(scene, theta, data)
        return self.loss_of(rX, rD, data)

    def weighted_residual(self, scene, theta, data):
        """(ρ(θ) `(N,)` with Σρ² = J, the least-squares form of the loss; the run at the observed
        frames). With a Huber loss each point's residual is scaled by √ρ(d)/d."""
        tr, rX, rD = self.residuals(scene, theta, data)
        wX, wD = self.weights(data)
        if self.lab.huber is not None:
            d2 = jnp.sum(rX**2, -1, keepdims=True)
            f = jnp.sqrt(self.point_loss(rX)[..., None] / jnp.maximum(d2, self.lab.huber**2))
            rX = rX * jnp.where(d2 <= self.lab.huber**2, 1.0, f)
        rho = jnp.sqrt(wX) * rX.ravel()
        if self.triads:
            rho = jnp.concatenate([rho, math.sqrt(wD) * rD.ravel()])
        return rho, tr


# With `InitialState(segments=K)`: the fitted coefficients and the data that each shooting segment has of
# its own (a leading axis K), the rest shared (`_Problem._per_segment`).
SEGMENT_THETA = ("initial.depth", "initial.twist", "initial.shape")
SEGMENT_EXTRA = ("dense0", "axis", "shift")


def _match(X, sigma, closed: bool, how):
    """The simulated points `(T, M, d)` at the observed ones: themselves (`how` False: point by point),
    resampled at the observed arclength positions `sigma` (True), or the closest points of the
    simulated polyline to the observed points `sigma` (`"nearest"`)."""
    if how is True:
        return resample(X, sigma, closed)
    if how == "nearest":
        return nearest(X, sigma, closed)
    return X


def _interpolate(tr: Trajectory, s, dt: float) -> Trajectory:
    """The trajectory `tr` saved at every step (frames at k·dt) at the times `s` `(T,)`, linearly in
    time between the two steps around each: differentiable in `s`. Beyond the run's ends (a t0 outside
    its bounds, which the run covers) the first or last interval is extended linearly, so that the loss
    keeps its slope back into the bounds instead of going flat."""
    F = tr.t.shape[0]
    q = s / dt
    k = jnp.clip(jnp.floor(jax.lax.stop_gradient(q)).astype(jnp.int32), 0, F - 2)
    w = q - k

    def at(x):
        wk = w.reshape(w.shape + (1,) * (x.ndim - 1)).astype(x.dtype)
        return (1 - wk) * x[k] + wk * x[k + 1]

    fields = ("X", "D", "energy", "kinetic_energy")
    out = eqx.tree_at(
        lambda t: tuple(getattr(t, f) for f in fields),
        tr,
        tuple(jax.tree.map(at, getattr(tr, f)) for f in fields),
    )
    return eqx.tree_at(lambda t: (t.t, t.step), out, (s.astype(tr.t.dtype), k))


def _select(tr: Trajectory, frames) -> Trajectory:
    if frames is None:
        return tr
    idx = np.asarray(frames)
    return eqx.tree_at(
        lambda t: (t.t, t.X, t.D, t.energy, t.kinetic_energy, t.step),
        tr,
        tuple(
            jax.tree.map(lambda x: x[idx], getattr(tr, k))
            for k in ("t", "X", "D", "energy", "kinetic_energy", "step")
        ),
    )


# At most this many fitted numbers P, an optax fit takes its gradient in forward mode (`forward_mode`).
FORWARD_MAX = 8


def forward_mode(P: int, least_squares: bool) -> bool:
    """Whether a fit of P numbers differentiates its run in forward mode only: always for a
    least-squares solver (its Jacobian is forward mode); for an optax optimizer when P ≤ `FORWARD_MAX`.
    Then one compiled program, the residuals and their Jacobian (`evaluate`), gives each iteration's
    loss and gradient (∂J/∂θ = 2JᵣᵀWr, `loss_gradient`) and the uncertainties at the end, where reverse
    mode compiles a second, larger program besides the Jacobian's. Forward mode's cost per iteration
    grows with P (one primal run and P tangents), reverse mode's does not (the run, its recomputation
    by checkpoints and the backward pass): on the 16-node Dry ring with P = 5 an iteration took 9 ms,
    4.5× less than the reverse-mode iteration before (`scripts/bench/bench_fit_first.py`); beyond
    `FORWARD_MAX` reverse mode is taken."""
    return least_squares or P <= FORWARD_MAX


# A fit runs its simulation once per iteration: beyond this many steps per run (1e8 steps of a
# 16-node ring take minutes; a fit takes hundreds of runs) the observed times are taken to be in
# another unit than the scene's, and refused.
MAX_STEPS = 10**8


def check_size(problem: _Problem, scene, P: int, where: str = "fit") -> None:
    """`ValueError` when the fit's run cannot be held in memory (`jaxrod._memory.require`, before any
    allocation), or takes more than `MAX_STEPS` steps per iteration: observed times in another unit than
    the scene's (ms for s) ask for 1e9 steps. The estimate is a lower bound: the saved frames (the rods'
    X and D and four scalars each), times 1 + P in forward mode (their tangents), or 2 in reverse mode
    plus the checkpointed states (one per `checkpoint_every` steps)."""
    n = round(problem.t1 / problem.dt)
    F = n // problem.save_every + 1
    item = np.dtype(scene.rods[0].X.dtype).itemsize
    # K shooting segments run side by side: K frames and states at a time.
    frame = frame_bytes(scene) * problem.segments()
    state = item * (sum(r.X.size + r.D.size for r in scene.rods) + 1 + int(np.size(scene.u)))
    state *= problem.segments()
    if problem.forward:
        need, how = (1 + P) * (F * frame + state), f"forward mode, {P} tangents"
    else:
        K = _default_checkpoint(scene, problem.checkpoint_every, where, problem.stepper)
        need, how = 2 * F * frame + (n // K) * state, f"reverse mode, {n // K:.3g} checkpoints"
    t = problem.t1
    what = (
        f"the run to the last observed time t = {t:.6g} ({n:.3g} steps of dt = {problem.dt:g}, "
        f"{F:.3g} frames; {how})"
    )
    hint = (
        "Are the observed times in the scene's time units (e.g. s, not ms)? Check observed 't' and dt, or "
        "fit fewer frames."
    )
    _memory.require(where, what, need, hint)
    if n > MAX_STEPS:
        raise ValueError(
            f"{where}: the last observed time t = {t:.6g} is {n:.3g} steps of dt = {problem.dt:g}: every "
            f"iteration would run them (at most {MAX_STEPS:.0e} per run). {hint}"
        )


def set_up(
    scene,
    params,
    obs: Observations,
    stepper,
    checkpoint_every,
    triads: bool,
    triad_weight: float,
    least_squares: bool = False,
    lab: Lab = Lab(),
    start: dict | None = None,
    extra: dict | None = None,
) -> tuple[_Problem, dict, tuple]:
    """(the problem, θ0 at the scene's values, the data `(X̂, D̂ or None, ℓ², σ, extra)`) of fitting
    `params` of `scene` to `obs`. The observed rods are concatenated along the point axis, so the loss
    and its weights are those of one rod with ΣMo_j points (and ΣM_j triads of the rods whose triads
    are compared); ℓ² is the mean squared distance of the observed points from their own rod's
    centroid. `lab` relates the observed points to the run (`Lab`); `start` holds the starting values
    of the experiment's numbers (`EXPERIMENT`) and `extra` the data the lab needs (host arrays: the
    lab times `t_lab` of a fitted t0, the initial rod's first frame, ...)."""
    # On the host in the scene's dtype (eager JAX operations would each compile a program).
    dtype = scene.rods[0].X.dtype
    X = [np.asarray(x, dtype) for x in obs.X]
    Xo = np.concatenate(X, axis=1)
    Do = np.concatenate([np.asarray(obs.D[j], dtype) for j in obs.triad_rods], axis=1) if triads else None
    dev = [x - np.mean(x, axis=1, keepdims=True) for x in X]
    scale = np.mean(np.sum(np.concatenate(dev, axis=1) ** 2, -1))
    sigma = tuple(None if s is None else to_device(s, dtype) for s in obs.sigma)
    Xo, Do, scale = (None if v is None else to_device(v, dtype) for v in (Xo, Do, scale))
    extra = {
        k: to_device(v, dtype if np.issubdtype(np.asarray(v).dtype, np.floating) else None)
        for k, v in (extra or {}).items()
    }
    n = obs.n
    if lab.t0_bounds is not None:
        # A fitted t0: every step is saved, from 0 to the last observation at the earliest t0, and the
        # observed times are interpolated (`_Problem.observed_run`).
        g, frames = 1, None
        last = int(np.ceil((float(np.max(np.asarray(extra["t_lab"]))) - lab.t0_bounds[0]) / obs.dt)) + 1
    else:
        # The run saves every g steps, g the greatest common divisor of the observed step numbers.
        g = int(np.gcd.reduce(n[n > 0]))
        frames = tuple(int(k) for k in n // g)
        if frames[-1] + 1 == len(frames) and frames == tuple(range(len(frames))):
            frames = None  # evenly spaced from t = 0: every simulated frame, as it is
        last = int(n[-1])
    host = jax.tree.map(lambda x: np.asarray(x) if eqx.is_array(x) else x, scene)
    start = start or {}
    theta0 = {}
    for p in params:
        if p in EXPERIMENT:
            theta0[p] = to_device(np.asarray(start[p], dtype))
        else:
            theta0[p] = to_device(_to_theta(scene, p, np.asarray(get_parameter(host, p), dtype)))
    P = sum(int(np.prod(np.shape(v))) for v in theta0.values())
    problem = _Problem(
        params,
        float(last * obs.dt),
        obs.dt,
        g,
        checkpoint_every,
        bool(triads),
        float(triad_weight),
        stepper,
        frames,
        obs.arclength,
        obs.closed,
        obs.triad_rods,
        forward_mode(P, least_squares),
        lab,
    )
    check_size(problem, scene, P)
    return problem, theta0, (Xo, Do, scale, sigma, extra)


# The compiled evaluations of a problem at θ.
loss_at = eqx.filter_jit(lambda problem, scene, theta, data: problem.loss(scene, theta, data))
initial_rods = eqx.filter_jit(
    lambda problem, scene, theta, data: problem._per_segment(
        lambda th, d: problem._scene(scene, th, d).rods[0], theta, data
    )
)
run_at = eqx.filter_jit(lambda problem, scene, theta, data: problem.observed_run(scene, theta, data))


def evaluate(problem: _Problem, scene, theta, data):
    """(∂r/∂θ, a dict name → `(N, *shape)`; (r `(N,)`, J, the run at the observed frames)): forward
    mode, one tangent per fitted number; r is X̃ − X̂ flattened, then D − D̂ (with triads). Traced:
    the body of `jacobian` and of the forward-mode optimizer step (`jaxrod.inverse.optimize`)."""

    def f(th):
        tr, rX, rD = problem.residuals(scene, th, data)
        r = rX.ravel() if rD is None else jnp.concatenate([rX.ravel(), rD.ravel()])
        return r, (r, problem.loss_of(rX, rD, data), tr)

    return jax.jacfwd(f, has_aux=True)(theta)


jacobian = eqx.filter_jit(evaluate)


def loss_gradient(problem: _Problem, jac, r, data) -> dict:
    """∂J/∂θ = 2 Jᵣᵀ W Ω r from the residuals `r` and their Jacobian `jac` (`evaluate`): the gradient of
    the loss J = rᵀWr (Ω = 1), or of the Huber loss (Ω the points' weights min(1, δ/|r_j|)), a dict
    name → array of θ's shape."""
    wX, wD = problem.weights(data)
    Xo = data[0]
    NX = int(np.prod(Xo.shape))
    omega = problem.robust(r[:NX].reshape(Xo.shape))
    wXv = (wX * jnp.broadcast_to(omega[..., None], Xo.shape)).ravel().astype(r.dtype)
    w = jnp.concatenate([wXv, jnp.full(r.size - NX, wD, r.dtype)])
    wr = 2 * w * r
    return {n: jnp.tensordot(wr, jac[n], axes=1) for n in problem.params}


# ------------------------------------------------------------------------------------------------------
# Uncertainties


# Singular values of the column-scaled weighted Jacobian below this fraction of the largest count as
# zero: a direction the data determine 1e7 times worse than the best one (its variance 1e14 times
# larger). Jacobian round-off (~1e-12 relative through a long run) puts an exactly flat direction at
# ~1e-12, far below; a merely weak one stays well above.
_RCOND = 1e-7


def covariance(problem: _Problem, scene, theta, r, jac, data, noise):
    """(stderr dict, covariance `(P, P)`, noise used) at θ from the residuals `r` and their Jacobian
    `jac` there (`jacobian`), in natural units (`jaxrod.inverse.fit`'s docstring)."""
    params = problem.params
    Xo = data[0]
    NX = int(np.prod(Xo.shape))
    r = np.asarray(r, np.float64)
    N = r.size
    J = np.concatenate([np.asarray(jac[n], np.float64).reshape(N, -1) for n in params], axis=1)
    P = J.shape[1]
    wX, wD = (float(w) for w in problem.weights((Xo, data[1], float(data[2]), data[3])))  # on the host
    w = np.full(N, wX)
    w[NX:] = wD
    inlier = np.ones(N, bool)
    if problem.lab.huber is not None:
        # The M-estimator's sandwich with the Huber weights at the optimum (iteratively reweighted least
        # squares there): W → W Ω; σ from the points within the scale δ.
        rX = r[:NX].reshape(Xo.shape)
        dist = np.sqrt(np.sum(rX**2, -1))
        omega = np.minimum(1.0, problem.lab.huber / np.maximum(dist, 1e-300))
        w[:NX] *= np.broadcast_to(omega[..., None], Xo.shape).ravel()
        inlier[:NX] = np.broadcast_to((dist <= problem.lab.huber)[..., None], Xo.shape).ravel()
    # A point matched to its nearest point of the simulated curve has no residual along the curve: its
    # tangential component carries no degree of freedom (1 of its d).
    d = Xo.shape[-1]
    near = [j for j, a in enumerate(problem.arclength) if a == "nearest"]
    lost = sum(int(np.prod(np.shape(data[3][j]))) for j in near) / d
    if noise is None and problem.lab.huber is not None and not problem.triads:
        dof = int(inlier.sum()) * (1 - lost / NX) - P
        sig = (math.sqrt(float(np.sum(r[inlier] ** 2)) / dof) if dof > 0 else math.inf,)
    elif noise is None:
        dof = N - lost - P
        if dof <= 0:
            sig = (math.inf,) * (2 if problem.triads else 1)
        elif problem.triads:
            # each block's RSS over its share of the degrees of freedom
            sig = tuple(math.sqrt(float(np.sum(rb**2)) / (rb.size * dof / N)) for rb in (r[:NX], r[NX:]))
        else:
            sig = (math.sqrt(float(np.sum(r**2)) / dof),)
    else:
        sig = noise
    s2 = np.full(N, sig[0] ** 2)
    if problem.triads:
        s2[NX:] = sig[1] ** 2
    # (JᵀWJ)⁺ JᵀWΣWJ (JᵀWJ)⁺ through the SVD of the column-scaled √W·J.
    Jw = np.sqrt(w)[:, None] * J
    d = np.linalg.norm(Jw, axis=0)
    d = np.where(d > 0, d, 1.0)
    U, s, Vt = np.linalg.svd(Jw / d, full_matrices=False)
    keep = s > _RCOND * s.max() if s.size and s.max() > 0 else np.zeros_like(s, bool)
    Ainv = (Vt[keep].T / s[keep] ** 2) @ Vt[keep] / np.outer(d, d)
    B = J.T @ ((w**2 * s2)[:, None] * J)
    cov = Ainv @ B @ Ainv
    undetermined = np.zeros(P, bool)
    if not np.all(keep):
        null = Vt[~keep]
        undetermined = np.sum(null**2, axis=0) > 1e-8
        names = []
        k = 0
        for n in params:
            size = int(np.prod(np.shape(theta[n])))
            if np.any(undetermined[k : k + size]):
                names.append(n)
            k += size
        warnings.warn(
            f"fit: the data do not determine {', '.join(names)} (the Gauss–Newton matrix JᵀJ is singular "
            f"or ill-conditioned, condition number of the scaled Jacobian ≥ {1 / _RCOND:.0e}): their "
            "standard errors are inf and their covariance entries nan.",
            RuntimeWarning,
            stacklevel=4,  # at the caller of fit (fit → _result → here)
        )
    # θ = log p for the positive parameters: Cov_p = diag(p) Cov_θ diag(p).
    jac_p = np.concatenate(
        [
            np.broadcast_to(
                np.exp(np.asarray(theta[n])) if is_log(scene, n) else 1.0, np.shape(theta[n])
            ).ravel()
            for n in params
        ]
    )
    cov = jac_p[:, None] * cov * jac_p[None, :]
    cov[undetermined, :] = np.nan
    cov[:, undetermined] = np.nan
    var = np.where(undetermined, np.inf, np.diag(cov))
    stderr, k = {}, 0
    for n in params:
        size = int(np.prod(np.shape(theta[n])))
        stderr[n] = to_device(np.sqrt(np.maximum(var[k : k + size], 0.0)).reshape(np.shape(theta[n])))
        k += size
    return stderr, to_device(cov), to_device(sig[0] if len(sig) == 1 else sig)
