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

from collections.abc import Mapping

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
    P = np.asarray(_checks.float_array(where, "project", project, np.float64))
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
        t = np.asarray(_checks.float_array(w, "t", t, np.float64))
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
            x = np.asarray(_checks.float_array(w, name, x, np.float64))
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
    from ..rod.rotation import expmap
    from .observations import resample

    w = "observe"
    tr = trajectory
    X = np.asarray(tr.X if not isinstance(tr.X, tuple) else tr.X[rod], np.float64)
    t = np.asarray(tr.t, np.float64)
    if frames is not None:
        X, t = X[frames], t[frames]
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
        r = np.asarray(rotation, np.float64)
        R = np.asarray(expmap(r)) if r.shape == (3,) else r
    T = np.zeros(3) if translation is None else np.asarray(translation, np.float64)
    X = X @ R.T + T
    P = projection_matrix(project, w)
    if P is not None:
        X = X @ P.T
    noise = _checks.real(w, "noise", noise, nonnegative=True)
    if noise > 0:
        X = X + noise * np.random.default_rng(seed).standard_normal(X.shape)
    lab = rotation is not None or translation is not None
    return Observations(t + t0, X, project=project, frame="rigid" if lab else "box", t0=t0)
