"""Observations as a microscope gives them: `Observations` (tracked centerlines, possibly projected on
the imaging plane, in the lab frame, from a clock of their own) and `observe` (a synthetic "movie" of a
simulated trajectory: resampled, rotated into a lab frame, projected, noisy).

**The lab frame and the model.** The simulation runs in the scene's frame (the periodic box, the wall's
frame, ...). The observed points are in the lab frame: with `frame="rigid"` the fit compares

    x̂_j(t) ≈ P (R X̃_j(t − t0) + T)

with R = exp(θ×) a rotation (θ the fitted `"frame.rotation"` `(3,)`), T the fitted `"frame.translation"`
`(3,)`, P the `(2, 3)` projection on the imaging plane (`project`; the identity for 3-D points) and t0
the lab time of the simulation's t = 0 (`t0`, fixed or the fitted `"t0"`). `frame="box"` (default) is
R = I, T = 0: the points are in the scene's frame.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import NamedTuple

import equinox as eqx
import numpy as np

from .. import _checks

PROJECTIONS = {"xy": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))}
"""The named projections of `Observations(project=...)` (rows: the image axes in lab coordinates)."""

FRAMES = ("box", "rigid")


def projection_matrix(project, where: str = "Observations") -> np.ndarray | None:
    """The `(2, 3)` projection of `project` (`None`: no projection, 3-D points); `ValueError` for a name
    not in `PROJECTIONS`, a matrix of another shape, non-finite entries or rank < 2."""
    if project is None:
        return None
    if isinstance(project, str):
        if project not in PROJECTIONS:
            raise ValueError(
                f"{where}: project must be None (3-D points), one of {sorted(PROJECTIONS)} or a (2, 3) "
                f"projection matrix; got {project!r}."
            )
        return np.asarray(PROJECTIONS[project], np.float64)
    _checks.float_array(where, "project", project)
    P = np.asarray(project, np.float64)
    if P.shape != (2, 3) or not np.all(np.isfinite(P)) or np.linalg.matrix_rank(P) < 2:
        raise ValueError(
            f"{where}: project must be None, 'xy' or a (2, 3) projection matrix of rank 2 (its rows the "
            f"image axes in lab coordinates); got {_checks.show(project)}."
        )
    return P


class Observations(eqx.Module):
    """Tracked centerlines as an experiment gives them (`jaxrod.fit`'s `observed`).

    **Arguments:**

    - `t`: `(T,)` the observation times on the lab clock, strictly increasing.
    - `X`: `(T, Mo, 3)` centerline points per frame (`(T, Mo, 2)` with `project`), ordered along the rod,
      in any number Mo ≥ 2 (resampled by arclength as `fit` describes); for several rods a tuple of one
      array per rod.
    - `D`: optionally `(T, M, 3, 3)` triads (3-D, box frame only: a microscope does not see them).
    - `step`: optionally `(T,)` step numbers (then `fit` needs no `dt`).
    - `project`: `None` for 3-D points, `"xy"` (the lab x and y), or a `(2, 3)` matrix whose rows are the
      image axes in lab coordinates.
    - `frame`: `"box"` (default): the points are in the scene's frame; `"rigid"`: in a lab frame, related
      to the scene's by one rotation and translation that `fit` fits (`"frame.rotation"`,
      `"frame.translation"`, module docstring).
    - `t0`: the lab time of the simulation's t = 0 (default 0): the simulated time of frame i is
      t_i − t0. Fixed, or the starting guess of the fitted `"t0"`.
    - `t0_range`: `(lo, hi)` the bounds of a fitted t0 (default: from t0 − ¼ of the observed span to
      min(t0 + ¼ span, t[0]), so that every simulated time stays ≥ 0).

    **Raises:** `ValueError` for points of the wrong last dimension for `project`, times not strictly
    increasing, non-finite values, an unknown `project` or `frame`, a `t0` after the first observation,
    triads with a projection or a lab frame.
    """

    t: np.ndarray
    X: object
    D: object = None
    step: object = None
    project: object = eqx.field(static=True, default=None)
    frame: str = eqx.field(static=True, default="box")
    t0: float = 0.0
    t0_range: tuple | None = None

    def __init__(self, t, X, *, D=None, step=None, project=None, frame="box", t0=0.0, t0_range=None):
        w = "Observations"
        P = projection_matrix(project, w)
        frame = _checks.choice(w, "frame", frame, FRAMES)
        _checks.float_array(w, "t", t)
        t = np.asarray(t, np.float64)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"{w}: t must be a (T,) array of T ≥ 1 times; got shape {t.shape}.")
        if not np.all(np.isfinite(t)):
            raise ValueError(f"{w}: t must be finite; got {_checks.show(t)}.")
        if t.size > 1 and not np.all(np.diff(t) > 0):
            i = int(np.flatnonzero(~(np.diff(t) > 0))[0])
            raise ValueError(
                f"{w}: t must be strictly increasing; got t[{i}] = {t[i]} and t[{i + 1}] = {t[i + 1]}."
            )
        dim = 3 if P is None else 2
        one = not isinstance(X, (tuple, list))
        Xs = (X,) if one else tuple(X)
        out = []
        for j, x in enumerate(Xs):
            name = "X" if one else f"X[{j}]"
            _checks.float_array(w, name, x)
            x = np.asarray(x, np.float64)
            if x.ndim != 3 or x.shape[0] != t.size or x.shape[2] != dim:
                what = (
                    "3-D points (T, Mo, 3)"
                    if P is None
                    else f"projected points (T, Mo, 2) (project={project!r})"
                )
                raise ValueError(f"{w}: {name} must hold {what} for T = {t.size} times; got shape {x.shape}.")
            if not np.all(np.isfinite(x)):
                f, k = (int(v) for v in np.argwhere(~np.isfinite(x))[0][:2])
                raise ValueError(f"{w}: {name} must be finite; frame {f} point {k} holds NaN or Inf.")
            out.append(x)
        if D is not None and (P is not None or frame != "box"):
            raise ValueError(
                f"{w}: D (observed triads) is accepted only for 3-D points in the box frame (project=None, "
                f"frame='box'); got project={project!r}, frame={frame!r}."
            )
        t0 = _checks.real(w, "t0", t0)
        if t0 > t[0] + 1e-12 * max(1.0, abs(t[0])):
            raise ValueError(
                f"{w}: t0 (the lab time of the simulation's t = 0) must be ≤ the first observation t[0] = "
                f"{t[0]:g}; got t0 = {t0:g}."
            )
        if t0_range is not None:
            if not (isinstance(t0_range, (tuple, list)) and len(t0_range) == 2):
                raise ValueError(f"{w}: t0_range must be a pair (lo, hi); got {_checks.show(t0_range)}.")
            lo, hi = (_checks.real(w, f"t0_range[{i}]", v) for i, v in enumerate(t0_range))
            if not (lo <= t0 <= hi <= t[0]):
                raise ValueError(
                    f"{w}: t0_range = ({lo:g}, {hi:g}) must hold t0 = {t0:g} and end at or before the first "
                    f"observation t[0] = {t[0]:g} (lo ≤ t0 ≤ hi ≤ t[0])."
                )
            t0_range = (lo, hi)
        self.t = t
        self.X = out[0] if one else tuple(out)
        self.D = D
        self.step = step
        self.project = None if P is None else tuple(map(tuple, P.tolist()))
        self.frame = frame
        self.t0 = float(t0)
        self.t0_range = t0_range

    @property
    def projection(self) -> np.ndarray | None:
        """The `(2, 3)` projection matrix, or `None` for 3-D points."""
        return None if self.project is None else np.asarray(self.project, np.float64)

    @property
    def rods(self) -> tuple:
        """The observed points as a tuple over the rods."""
        return self.X if isinstance(self.X, tuple) else (self.X,)

    def bounds_t0(self) -> tuple[float, float]:
        """The bounds of a fitted t0 (`t0_range`, or the default of the class docstring)."""
        if self.t0_range is not None:
            return self.t0_range
        span = float(self.t[-1] - self.t[0]) if self.t.size > 1 else 1.0
        return self.t0 - 0.25 * span, min(self.t0 + 0.25 * span, float(self.t[0]))

    def as_mapping(self) -> dict:
        """The box-frame form `fit` reads (times on the simulation's clock, t − t0)."""
        out = {"t": self.t - self.t0, "X": self.X}
        if self.D is not None:
            out["D"] = self.D
        if self.step is not None:
            out["step"] = self.step
        return out


def as_observations(observed, where: str = "fit") -> Observations | None:
    """`observed` as `Observations` when it is one or a mapping with the extra keys (`project`, `frame`,
    `t0`, `t0_range`); `None` for the plain forms (a `Trajectory`, a mapping of `t`, `X`, `D`, `step`),
    which `fit` reads as 3-D box-frame data from t = 0."""
    if isinstance(observed, Observations):
        return observed
    extra = ("project", "frame", "t0", "t0_range")
    if isinstance(observed, Mapping) and any(k in observed for k in extra):
        known = ("t", "X", "D", "step", *extra)
        unknown = sorted(set(observed) - set(known))
        if unknown:
            raise ValueError(f"{where}: observed has unknown keys {unknown}; accepted: {list(known)}.")
        if "t" not in observed or "X" not in observed:
            raise ValueError(f"{where}: observed needs 't' and 'X'.")
        kw = {k: observed[k] for k in known[2:] if k in observed}
        return Observations(observed["t"], observed["X"], **kw)
    return None


def observe(
    trajectory,
    *,
    points: int | None = None,
    project=None,
    rotation=None,
    translation=None,
    noise: float = 0.0,
    seed: int = 0,
    t0: float = 0.0,
    frames=None,
    rod: int = 0,
) -> Observations:
    """A synthetic microscope "movie" of a simulated `trajectory`: what an experiment would record.

    Each frame's centerline (rod `rod`) is resampled at `points` points evenly spaced in arclength (the
    first at the rod's point X[0]; default: the rod's own points), moved into a lab frame by
    x = R X + T (R = exp(`rotation`×), a rotation vector `(3,)` or a `(3, 3)` matrix; T `translation`),
    projected (`project`, as in `Observations`), and given independent Gaussian noise of standard
    deviation `noise` on every recorded coordinate (NumPy generator `seed`). The lab clock reads
    t + `t0`. `frames` picks frames (an index array or slice; default all). The result has
    `frame="rigid"` when a rotation or translation is given, and `t0=t0`.
    """
    from ..output.trajectory import Trajectory
    from ..rod.rotation import expmap
    from .observations import resample

    w = "observe"
    _checks.instance(w, "trajectory", trajectory, Trajectory, "jaxrod.Trajectory")
    t0 = _checks.real(w, "t0", t0)
    noise = _checks.real(w, "noise", noise, nonnegative=True)
    seed = _checks.integer(w, "seed", seed, 0)
    tr = trajectory
    n_rods = len(tr.X) if isinstance(tr.X, tuple) else 1
    rod = _checks.integer(w, "rod", rod, 0, n_rods - 1)
    X = np.asarray(tr.X if not isinstance(tr.X, tuple) else tr.X[rod], np.float64)
    t = np.asarray(tr.t, np.float64)
    if X.ndim != 3:
        raise ValueError(f"{w}: trajectory must be one run (frames, points, 3); got X of shape {X.shape}.")
    if frames is not None:
        try:
            X, t = X[frames], t[frames]
        except (IndexError, TypeError) as e:
            raise ValueError(
                f"{w}: frames must pick frames of the {t.size} saved (an index array or a slice); got "
                f"{_checks.show(frames)} ({e})."
            ) from None
        if X.ndim != 3 or t.size < 1:
            raise ValueError(f"{w}: frames must pick at least one frame; got {_checks.show(frames)}.")
    closed = bool(tr.closed if not isinstance(tr.closed, tuple) else tr.closed[rod])
    if points is not None:
        points = _checks.integer(w, "points", points, 2)
        M = X.shape[1]
        sigma = np.arange(points) / (points if closed else points - 1)
        import jax
        import jax.numpy as jnp

        X = np.asarray(jax.jit(jax.vmap(lambda x: resample(x, jnp.asarray(sigma), closed)))(jnp.asarray(X)))
        del M
    R = np.eye(3)
    if rotation is not None:
        r = np.asarray(_checks.float_array(w, "rotation", rotation, np.float64))
        if r.shape == (3,) and np.all(np.isfinite(r)):
            R = np.asarray(expmap(r))
        elif (
            r.shape == (3, 3)
            and np.all(np.isfinite(r))
            and np.abs(r @ r.T - np.eye(3)).max() <= 1e-10
            and np.linalg.det(r) > 0
        ):
            R = r
        else:
            raise ValueError(
                f"{w}: rotation must be a finite rotation vector (3,) or a rotation matrix (3, 3) "
                f"(orthonormal, det +1); got {_checks.show(rotation)}."
            )
    T = np.zeros(3)
    if translation is not None:
        T = np.asarray(_checks.float_array(w, "translation", translation, np.float64))
        if T.shape != (3,) or not np.all(np.isfinite(T)):
            raise ValueError(
                f"{w}: translation must be a finite vector (3,); got {_checks.show(translation)}."
            )
    X = X @ R.T + T
    P = projection_matrix(project, w)
    if P is not None:
        X = X @ P.T
    if noise > 0:
        X = X + noise * np.random.default_rng(seed).standard_normal(X.shape)
    lab = rotation is not None or translation is not None
    return Observations(t + t0, X, project=project, frame="rigid" if lab else "box", t0=t0)


# ------------------------------------------------------------------------------------------------------
# The initial state as unknowns

LK_MODES = ("scan", "fit")


class InitialState(eqx.Module):
    """The initial rod of a `fit`, built from the first observed frame and fitted coefficients
    (`fit(..., initial=InitialState(...))`), for data that do not show the initial state in full.

    **The centerline** is a smooth curve through the first frame's points (a least-squares Fourier series
    in arclength for a closed rod, Chebyshev for an open one, `modes` terms; `jaxrod.inverse.initial`),
    resampled at the scene rod's number of points evenly in 3-D arclength. For projected data it is
    lifted out of the imaging plane by a depth z(σ) along the optical axis with `depth` fitted
    coefficients (`"initial.depth"`, length units; no constant term, a translation along the axis).

    **Shape corrections** (`shape`, for unstable motions): a buckling motion amplifies the errors of the
    initial shape that the smoothing leaves (tracking noise, too few points), so with `shape` = k the
    curve also gets a fitted correction Σ_m B_m(σ) c_m of its k lowest modes (`"initial.shape"`, (k, 3)
    coefficients in lab coordinates, no constant term).

    **The triads** are the centerline's parallel-transport (Bishop) frame rotated about the tangent by a
    twist angle φ(s): for a closed rod φ_k = 2π(Lk − Wr)·k/M plus `twist` periodic Fourier coefficients
    (`"initial.twist"`, radians), Wr the writhe of the centerline, so that the rod's linking number is
    Lk; for an open rod `twist` Chebyshev coefficients.

    **The linking number** of a closed rod (`lk`): an integer, known; `"fit"`: its continuous relaxation
    is fitted (`"initial.lk"`, from `lk_start`); `"scan"` (default): each integer of `lk_candidates` is
    fitted for `scan_steps` iterations and the one of least loss is fitted to the end; the result says
    which (`FitResult.initial`), and its standard error is that of the continuous relaxation at the
    chosen integer. **The relaxation**: only an integer Lk closes the frame, so the rod is built at the
    integer Lk₀ nearest `lk_start` and the fraction Lk − Lk₀ acts as the equivalent intrinsic twist
    κ₃ − 2π(Lk − Lk₀)/L (the energy depends on Ω₃ − κ₃ only, so for a₁ = a₂ the centerline moves
    exactly as with that much more uniform twist; with a₁ ≠ a₂ it is an approximation). The fitted
    scene then carries that κ₃.

    The rod is placed in the scene where the scene's rod is (its centroid at the scene rod's centroid):
    the lab frame is then the scene's frame moved by that translation, and the frame's rotation is not
    fitted (`frame="rigid"` with an initial state fits nothing more: the models are invariant under
    rigid motions, up to the periodic images or a wall).

    **Multiple shooting** (`segments` = K > 1, for unstable motions): the movie's frames after the first,
    T − 1 = K·m of them, are cut into K segments of m frames, and each segment is simulated from a rod
    built from the frame before it (frames 0, m, 2m, ...) by the rules above, with its own `depth`,
    `twist` and `shape` coefficients (`"initial.depth"` `(K, depth)`, `"initial.twist"` `(K, twist)`,
    `"initial.shape"` `(K, shape, 3)`) and the shared moduli and Lk (a closed rod that does not pass
    through itself keeps its linking number). The segments run side by side (one `vmap`). A buckling
    motion amplifies the starting shape's errors exponentially in time, so short segments keep them
    small; and each segment's rod carries the twist Lk − Wr_k of its own frame's writhe Wr_k, so the
    twisting moments a₃·2π(Lk − Wr_k)/L of segments at different writhes separate a₃ from Lk. The
    segments' relative times must agree (evenly spaced frames). `FitResult.initial["segment_writhe"]`
    gives the Wr_k; `FitResult.trajectory` has a leading segment axis `(K, m, ...)`, and
    `FitResult.scene` starts from the first segment's rod.

    **Arguments:** `depth` (≥ 0 coefficients, for projected data), `twist` (≥ 0), `shape` (≥ 0 modes),
    `lk`, `lk_start`,
    `lk_candidates` (a sequence of integers; default 0 to 10), `scan_steps` (≥ 1), `modes` (default:
    chosen from the number of observed points), `segments` (≥ 1, default 1: one run from the first
    frame), `warmup` (≥ 0, default 0: iterations that fit the initial state's coefficients alone, at
    the scene's moduli, before the moduli join; a depth guess far from the truth otherwise drags the
    moduli away in the first iterations).
    """

    depth: int = eqx.field(static=True, default=0)
    twist: int = eqx.field(static=True, default=0)
    shape: int = eqx.field(static=True, default=0)
    lk: object = eqx.field(static=True, default="scan")
    lk_start: float = eqx.field(static=True, default=0.0)
    lk_candidates: tuple = eqx.field(static=True, default=tuple(range(11)))
    scan_steps: int = eqx.field(static=True, default=10)
    modes: int | None = eqx.field(static=True, default=None)
    segments: int = eqx.field(static=True, default=1)
    warmup: int = eqx.field(static=True, default=0)

    def __check_init__(self):
        w = "InitialState"
        _checks.integer(w, "depth", self.depth, 0)
        _checks.integer(w, "twist", self.twist, 0)
        _checks.integer(w, "shape", self.shape, 0)
        if isinstance(self.lk, str):
            _checks.choice(w, "lk", self.lk, LK_MODES)
        else:
            if isinstance(self.lk, numbers.Integral) and not isinstance(self.lk, bool):
                pass
            else:
                raise TypeError(
                    f"{w}: lk must be an integer (the linking number), 'scan' or 'fit'; got "
                    f"{_checks.show(self.lk)}."
                )
        _checks.real(w, "lk_start", self.lk_start)
        if not isinstance(self.lk_candidates, (tuple, list, range)) or len(self.lk_candidates) < 1:
            raise ValueError(
                f"{w}: lk_candidates must be a non-empty sequence of integers; got "
                f"{_checks.show(self.lk_candidates)}."
            )
        for i, c in enumerate(self.lk_candidates):
            _checks.integer(w, f"lk_candidates[{i}]", c)
        _checks.integer(w, "scan_steps", self.scan_steps, 1)
        if self.modes is not None:
            _checks.integer(w, "modes", self.modes, 1)
        _checks.integer(w, "segments", self.segments, 1)
        _checks.integer(w, "warmup", self.warmup, 0)

    def names(self, closed: bool, projected: bool) -> tuple:
        """The fitted numbers of this builder (`"initial.shape"`, `"initial.depth"`, `"initial.twist"`,
        `"initial.lk"`)."""
        out = ["initial.shape"] if self.shape else []
        if self.depth:
            out.append("initial.depth")
        if self.twist:
            out.append("initial.twist")
        if closed and self.lk == "fit":
            out.append("initial.lk")
        return tuple(out)

    def rod(self, theta, extra, lab):
        """The initial rod at θ (traced): built from the first frame `extra["dense0"]` in the lab frame and
        moved into the scene by `extra["shift"]`."""
        from ..rod.rod import Rod
        from . import initial as _initial

        closed, nodes = lab.layout
        lk = extra.get("lk")  # an integer: the fraction of a fitted Lk acts through κ₃ (`_Problem.scene`)
        rod = _initial.build_rod(
            extra["dense0"],
            closed,
            nodes,
            P=None if lab.projection is None else np.asarray(lab.projection),
            depth=theta.get("initial.depth"),
            twist=theta.get("initial.twist"),
            lk=lk if closed else None,
            ds=extra.get("ds"),
            axis=extra["axis"],
            shape=theta.get("initial.shape"),
        )
        return Rod(rod.X - extra["shift"], rod.D, rod.ds, closed=closed)


# ------------------------------------------------------------------------------------------------------
# From the observations to the fit's problem


def _rotvec(R) -> np.ndarray:
    """The rotation vector of a rotation matrix (|θ| ≤ π)."""
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    angle = float(np.arccos(c))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-8:
        return 0.5 * v
    if np.pi - angle < 1e-6:  # near π: the axis from R + I
        w, V = np.linalg.eigh((R + R.T) / 2)
        return angle * V[:, -1]
    return angle * v / (2 * np.sin(angle))


def rigid_start(X, closed, x, P):
    """A starting guess (rotation vector `(3,)`, translation) of the lab frame: the rotation and
    translation that best align the scene's initial rod points `X` `(M, 3)`, resampled at the observed
    points' arclength positions, with the first observed frame `x` `(Mo, d)`: Kabsch's SVD solution in
    3-D; for projected data the rotation about the optical axis and the in-plane translation `(2,)`
    (2-D Procrustes), the other rotations 0."""
    from .initial import _projection
    from .observations import arclength_positions, resample_host

    Y = X if x.shape[0] == X.shape[0] else resample_host(X, arclength_positions(x, closed), closed)
    if P is None:
        a, b = Y - Y.mean(0), x - x.mean(0)
        U, _, Vt = np.linalg.svd(b.T @ a)
        d = np.sign(np.linalg.det(U @ Vt))
        R = U @ np.diag([1.0, 1.0, d]) @ Vt
        return _rotvec(R), x.mean(0) - R @ Y.mean(0)
    n = _projection(P)[2]  # the unit normal p₁ × p₂/|p₁ × p₂| of the image plane
    y2 = Y @ P.T
    a, b = y2 - y2.mean(0), x - x.mean(0)
    # the angle ψ about n that best turns a onto b (in image coordinates, right-handed about n)
    psi = float(np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b)))
    theta = psi * n
    from ..rod.rotation import expmap

    R = np.asarray(expmap(theta))
    tau = x.mean(0) - (Y @ R.T @ P.T).mean(0)
    return theta, tau


class Prepared(NamedTuple):
    """What `prepare` gives `fit`: the observed data in the mapping form `observations` reads (box-frame
    times), the points' dimension, whether the times are whole steps, the `Lab`, the fitted names (the
    experiment's added), their starting values and the lab's data."""

    observed: object
    dim: int
    steps: bool
    lab: object
    params: tuple
    start: dict
    extra: dict


def _times(t) -> str:
    return "[" + ", ".join(f"{float(x):.6g}" for x in t) + "]"


def _segment_starts(t, K: int, where: str) -> list[int]:
    """The frames that start the K segments of `InitialState(segments=K)` (0, m, 2m, ...; T − 1 = K·m);
    `ValueError` when T − 1 is not a multiple of K or the segments' relative times differ."""
    T = t.size
    if K == 1:
        return [0]
    if (T - 1) % K or T - 1 < K:
        raise ValueError(
            f"{where}: InitialState(segments={K}) cuts the {T - 1} observed frames after the first into "
            f"{K} segments of equally many frames; {T - 1} is not a multiple of {K}. Choose segments among "
            f"the divisors of {T - 1}, or drop frames."
        )
    m = (T - 1) // K
    starts = [k * m for k in range(K)]
    rel = np.stack([t[i + 1 : i + 1 + m] - t[i] for i in starts])
    tol = 1e-9 * max(float(t[-1] - t[0]), 1e-300)
    if np.max(np.abs(rel - rel[0])) > tol:
        k = int(np.argmax(np.max(np.abs(rel - rel[0]), axis=1)))
        raise ValueError(
            f"{where}: InitialState(segments={K}) runs its segments side by side, so their frames must lie "
            f"at the same times after each segment's start; segment {k} (from t = {t[starts[k]]:.6g}) has "
            f"{_times(rel[k])} against the first's {_times(rel[0])}. Use evenly spaced frames."
        )
    return starts


def prepare(scene, observed, params, initial, huber, where: str = "fit") -> Prepared:
    """The experiment's side of a fit: `Observations` (or the plain forms) and an `InitialState` turned
    into the problem's pieces (module docstring; `InitialState`)."""
    from .problem import EXPERIMENT, Lab

    exp = as_observations(observed, where)
    if exp is None and initial is None and not any(n in EXPERIMENT for n in params):
        return Prepared(observed, 3, True, Lab(huber=huber), tuple(params), {}, {})
    if initial is not None:
        _checks.instance(where, "initial", initial, InitialState, "jaxrod.InitialState")
    if exp is None:  # a Trajectory or a plain mapping: 3-D, box frame, from t = 0
        get = observed.get if isinstance(observed, Mapping) else (lambda k: getattr(observed, k, None))
        exp = Observations(get("t"), get("X"), D=get("D"), step=get("step"))
    P = exp.projection
    dim = 3 if P is None else 2
    params = list(params)
    rod = scene.rods[0]
    closed = bool(rod.closed)
    start, extra = {}, {}
    if initial is not None:
        if len(scene.rods) > 1:
            raise ValueError(f"{where}: initial= builds one rod; the scene has {len(scene.rods)}.")
        if "t0" in params:
            raise ValueError(
                f"{where}: params must not hold 't0' with initial=: the first observed frame is the initial "
                "state, at the simulation's t = 0."
            )
        if exp.t.size < 2:
            raise ValueError(
                f"{where}: initial= builds the initial rod from the first observed frame, so observed needs "
                f"at least 2 frames; got {exp.t.size}."
            )
        if initial.depth and P is None:
            raise ValueError(
                f"{where}: InitialState(depth={initial.depth}) lifts projected data out of the imaging "
                "plane; the observed points are 3-D (project=None): use depth=0."
            )
        from . import initial as _initial

        K = initial.segments
        starts = _segment_starts(exp.t, K, where)
        # The rod's length: that of the scene rod's polygon (its material length MΔs, or more if the
        # scene's rod is stretched), the length the lifted first frame must have.
        Xs = np.asarray(rod.X, np.float64)
        edges = (Xs - np.roll(Xs, 1, axis=0)) if closed else np.diff(Xs, axis=0)
        length = max(float(np.asarray(rod.length)), float(np.sum(np.linalg.norm(edges, axis=1))))
        normal = None if P is None else _initial._projection(P)[2]  # the image normal (`build_rod`'s rule)
        per = {"dense0": [], "axis": [], "shift": [], "initial.depth": []}
        for i in starts:
            dense0 = _initial.smooth_frame(exp.rods[0][i], closed, initial.modes)[1]
            depth0 = (
                _initial.depth_guess(dense0, P, closed, length, initial.depth)
                if initial.depth
                else np.zeros(0)
            )
            lifted = np.asarray(_initial.lift(dense0, P, depth0, closed)) if P is not None else dense0
            per["dense0"].append(dense0)
            # The reference axis of the transported frame (a gauge;
            # `jaxrod.inverse.initial.reference_axis`), from the data on the host.
            if P is None:
                per["axis"].append(
                    _initial.reference_axis(dense0[0] - dense0[-1] if closed else dense0[1] - dense0[0])
                )
            else:
                per["axis"].append(normal)
            per["shift"].append(np.mean(lifted, axis=0) - np.mean(Xs, axis=0))
            per["initial.depth"].append(depth0)
        # One segment: the arrays as they are; K segments: stacked along a leading segment axis.
        pick = (lambda v: np.stack(v)) if K > 1 else (lambda v: v[0])
        for k in ("dense0", "axis", "shift"):
            extra[k] = pick(per[k])
        if initial.depth:  # the rod's material length pins the depth's scale
            extra["ds"] = np.asarray(rod.ds, np.float64)
        lead = (K,) if K > 1 else ()
        if initial.depth:
            start["initial.depth"] = pick(per["initial.depth"])
        if initial.twist:
            start["initial.twist"] = np.zeros(lead + (initial.twist,))
        if initial.shape:
            start["initial.shape"] = np.zeros(lead + (initial.shape, 3))
        if closed:
            if initial.lk == "fit":
                start["initial.lk"] = np.asarray(initial.lk_start)
                extra["lk"] = np.asarray(float(np.rint(initial.lk_start)))
            else:
                extra["lk"] = np.asarray(
                    float(initial.lk_candidates[0] if initial.lk == "scan" else initial.lk)
                )
        for n in initial.names(closed, P is not None):
            if n not in params:
                params.append(n)
        # K segments of m frames: the times of the first, the points of all side by side along the point
        # axis (segment-major: `_Problem.residuals` splits them again).
        m = (exp.t.size - 1) // K
        X = tuple(np.concatenate([x[i + 1 : i + 1 + m] for i in starts], axis=1) for x in exp.rods)
        mapping = {"t": exp.t[1 : m + 1] - exp.t[0], "X": X}
        lab = Lab(exp.project, False, None, huber, initial, (closed, int(rod.n_triads)))
        return Prepared(mapping, dim, True, lab, tuple(params), start, extra)
    for n in ("initial.shape", "initial.depth", "initial.twist", "initial.lk"):
        if n in params:
            raise ValueError(f"{where}: params names {n!r}, which needs initial=jaxrod.InitialState(...).")
    rigid = exp.frame == "rigid"
    if rigid:
        for n in ("frame.rotation", "frame.translation"):
            if n not in params:
                params.append(n)
        start["frame.rotation"], start["frame.translation"] = rigid_start(
            np.asarray(rod.X, np.float64), closed, exp.rods[0][0], P
        )
    elif any(n in params for n in ("frame.rotation", "frame.translation")):
        name = next(n for n in params if n in ("frame.rotation", "frame.translation"))
        raise ValueError(
            f"{where}: params names {name!r}, the lab frame, which needs observed frame='rigid' "
            f"(jaxrod.Observations(..., frame='rigid')); got frame={exp.frame!r}."
        )
    bounds = None
    if "t0" in params:
        bounds = exp.bounds_t0()
        start["t0"] = np.asarray(exp.t0)
        extra["t_lab"] = exp.t
        t = exp.t - bounds[0]
    else:
        t = exp.t - exp.t0
    mapping = {"t": t, "X": exp.X}
    if exp.D is not None:
        mapping["D"] = exp.D
    if exp.step is not None:
        mapping["step"] = exp.step
    lab = Lab(exp.project, rigid, bounds, huber)
    return Prepared(mapping, dim, bounds is None, lab, tuple(params), start, extra)
