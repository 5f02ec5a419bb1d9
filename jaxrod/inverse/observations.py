"""The observed data of `jaxrod.fit`, in the one form used inside it: a tuple over the scene's rods.

`observations` checks an observed `Trajectory` or mapping (times, step numbers, centerlines, triads),
turns the one-rod form (one `"X"` array) into a tuple of one, checks the number of observed rods against
the scene's, and matches each observed rod with its simulated rod (`match`: point by point, or by
arclength with `resample`). `noise` checks the user's σ. The rules are in `jaxrod.inverse.fit`'s
docstring.
"""

from __future__ import annotations

from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks
from ..output.trajectory import Trajectory

# ------------------------------------------------------------------------------------------------------
# Arclength resampling


def arclength_positions(X, closed: bool) -> np.ndarray:
    """The normalized arclength positions σ_j = s_j / S of the points of polylines (NumPy, on the host).

    **Arguments:** `X` `(..., Mo, 3)` points ordered along each polyline; `closed`: whether the polyline
    closes (then S includes the segment from the last point back to the first, and σ ∈ [0, 1); open:
    σ_0 = 0, σ_{Mo−1} = 1). **Returns:** `(..., Mo)`. Coincident consecutive points get equal σ (which
    `resample` cannot tell apart); `fit` refuses them.
    """
    X = np.asarray(X, np.float64)
    Y = np.concatenate([X, X[..., :1, :]], axis=-2) if closed else X
    L = np.linalg.norm(np.diff(Y, axis=-2), axis=-1)
    c = np.concatenate([np.zeros(L.shape[:-1] + (1,)), np.cumsum(L, axis=-1)], axis=-1)
    return c[..., : X.shape[-2]] / c[..., -1:]


def resample_host(X, sigma, closed: bool) -> np.ndarray:
    """`resample` in NumPy, on the host (set-up and file reading, outside any traced program): the
    points at normalized arclength positions `sigma` `(Mo,)` along the polyline `X` `(Mx, d)`."""
    X = np.asarray(X, np.float64)
    Y = np.concatenate([X, X[:1]]) if closed else X
    c = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Y, axis=0), axis=1))])
    s = np.asarray(sigma, np.float64) * c[-1]
    return np.stack([np.interp(s, c, Y[:, i]) for i in range(X.shape[1])], axis=-1)


def resample(X: Float[Array, "Mx 3"], sigma: Float[Array, " Mo"], closed: bool) -> Float[Array, "Mo 3"]:
    """The points at normalized arclength positions `sigma` along the polyline `X` (closed if `closed`).

    The point at σ lies at arclength σ·S along X[0], X[1], … (and back to X[0] when closed), S the
    whole length, by linear interpolation within its segment: differentiable in `X` (the segment index,
    found by `searchsorted` on the cumulative length, is locally constant). σ = 0 gives X[0]; for an
    open polyline σ = 1 gives X[-1]. Batched `X` `(..., Mx, 3)` with `sigma` `(..., Mo)` map over the
    leading axes.
    """
    if X.ndim > 2:
        return jax.vmap(lambda x, s: resample(x, s, closed))(X, sigma)
    Y = jnp.concatenate([X, X[:1]]) if closed else X
    seg = Y[1:] - Y[:-1]
    L = jnp.sqrt(jnp.sum(seg**2, -1))
    c = jnp.concatenate([jnp.zeros((1,), X.dtype), jnp.cumsum(L)])
    s = sigma * c[-1]
    k = jnp.searchsorted(jax.lax.stop_gradient(c), jax.lax.stop_gradient(s), side="right") - 1
    k = jnp.clip(k, 0, seg.shape[0] - 1)
    w = (s - c[k]) / L[k]
    return Y[k] + w[:, None] * seg[k]


def nearest(X: Float[Array, "T Mx d"], Y: Float[Array, "T Mo d"], closed: bool) -> Float[Array, "T Mo d"]:
    """The closest point of the polyline X (closed if `closed`) to each observed point Y, frame by frame:
    for each point the segment whose closest point is nearest (a locally constant choice), then the
    point's orthogonal projection on it, clamped to its ends. Differentiable in X; `Y − nearest(X, Y)`
    is the point's distance vector to the curve, which does not depend on where along the curve the
    point was tracked."""
    A = X if closed else X[:, :-1]
    e = (jnp.roll(X, -1, axis=1) if closed else X[:, 1:]) - A  # (T, S, d)
    w = Y[:, :, None, :] - A[:, None, :, :]  # (T, Mo, S, d)
    u = jnp.clip(jnp.sum(w * e[:, None], -1) / jnp.sum(e * e, -1)[:, None], 0.0, 1.0)
    P = A[:, None] + u[..., None] * e[:, None]
    k = jnp.argmin(jax.lax.stop_gradient(jnp.sum((P - Y[:, :, None]) ** 2, -1)), axis=-1)
    return jnp.take_along_axis(P, k[..., None, None], axis=2)[:, :, 0]


# ------------------------------------------------------------------------------------------------------
# Reading and checking


class _Naming:
    """How messages name rod j and its observed arrays: for a scene of one rod `X`, `D`, "the rod"; for
    several `X[j]`, `D[j]`, "rod j" (the words of the form the user gives)."""

    def __init__(self, one: bool):
        self.one = one

    def key(self, k: str, j: int) -> str:
        return k if self.one else f"{k}[{j}]"

    def rod(self, j: int) -> str:
        return "the rod" if self.one else f"rod {j}"

    def scene_rod(self, j: int) -> str:
        return "the scene's rod" if self.one else f"rod {j}"

    def triads_of(self, j: int) -> str:
        return "triads" if self.one else f"rod {j}'s triads"

    def leave_out(self, j: int) -> str:
        return "" if self.one else f" (give D[{j}] = None to leave its triads out)"


def _count(where: str, n_rods: int, key: str, shape: str, value, entries: str, unit: str = ""):
    """`ValueError` unless `value` (an array, or a tuple or list) gives one entry per rod of the scene."""
    several = isinstance(value, (tuple, list))
    if n_rods == 1:
        if several and len(value) != 1:
            raise ValueError(
                f"{where}: the scene has one rod, so observed {key!r} must be one {shape} array (or a tuple "
                f"of one); got a tuple of {len(value)}."
            )
        return
    if not several or len(value) != n_rods:
        got = f"a tuple of {len(value)}{unit}" if several else f"one array of shape {np.shape(value)}"
        raise ValueError(
            f"{where}: the scene has {n_rods} rods, so observed {key!r} must be a tuple of {n_rods} "
            f"{entries}; got {got}."
        )


def _observed(observed, dt, where="fit", n_rods=None, dim=3, steps=True):
    """(t, X, D, dt, n) from a Trajectory or a mapping with "t", "X" (and "D", "step"): `X` a tuple of
    `(T, Mo_j, 3)` arrays (one rod's single array becomes a tuple of one: the one place where the
    one-rod form is read), `D` a tuple of `(T, M_j, 3, 3)` arrays or `None` entries (all `None` without
    "D"), and n the step number of each observed frame. With `n_rods`, the number of observed rods must
    be that; each rod's arrays are checked like one rod's. `dim`: the points' dimension (2 for projected
    data); `steps=False` (a fitted t0): the times need not be whole steps of `dt` (which must be given),
    and n is `None`."""
    if not isinstance(observed, (Trajectory, Mapping)):
        raise TypeError(
            f"{where}: observed must be a jaxrod.Trajectory or a mapping with 't' and 'X'; got "
            f"{type(observed).__name__}."
        )
    get = (lambda k: getattr(observed, k, None)) if isinstance(observed, Trajectory) else observed.get
    t, X, D, step = (get(k) for k in ("t", "X", "D", "step"))
    if t is None or X is None:
        raise ValueError(
            f"{where}: observed needs the saved times 't' (T,) and centerline points 'X' (T, Mo, 3)."
        )
    t = np.asarray(_checks.float_array(where, "observed 't'", t, np.float64))
    one = not isinstance(X, (tuple, list))
    if not one and not X:
        raise ValueError(f"{where}: observed 'X' is an empty tuple; give one (T, Mo, 3) array per rod.")
    if n_rods is not None:
        entries = "centerline arrays (T, Mo_j, 3), one per rod in the scene's order"
        _count(where, n_rods, "X", "(T, Mo, 3)", X, entries, " arrays")
        if D is not None:
            _count(
                where,
                n_rods,
                "D",
                "(T, M, 3, 3)",
                D,
                "entries, a (T, M_j, 3, 3) array or None for each rod in the scene's order",
            )
    Xs = (X,) if one else tuple(X)
    Ds = (None,) * len(Xs) if D is None else tuple(D) if isinstance(D, (tuple, list)) else (D,)
    label = _Naming(one).key
    Xs = tuple(
        np.asarray(_checks.float_array(where, f"observed {label('X', j)!r}", x)) for j, x in enumerate(Xs)
    )
    for j, X in enumerate(Xs):
        if t.ndim != 1 or t.size < 1 or X.ndim != 3 or X.shape[0] != t.size or X.shape[2] != dim:
            raise ValueError(
                f"{where}: observed needs T ≥ 1 times t (T,) and centerline points {label('X', j)} of shape "
                f"(T, Mo, {dim}); got t {t.shape}, {label('X', j)} {X.shape}."
            )
        if X.shape[1] < 2:
            raise ValueError(
                f"{where}: observed {label('X', j)} needs at least 2 points per frame (Mo ≥ 2); got Mo = "
                f"{X.shape[1]}."
            )
    Ds = tuple(
        None if d is None else np.asarray(_checks.float_array(where, f"observed {label('D', j)!r}", d))
        for j, d in enumerate(Ds)
    )
    checked = (("t", t),) + tuple((label("X", j), x) for j, x in enumerate(Xs))
    checked += tuple((label("D", j), d) for j, d in enumerate(Ds) if d is not None)
    for name, v in checked:
        v = np.asarray(v, np.float64)
        if not np.all(np.isfinite(v)):
            index = tuple(int(k) for k in np.argwhere(~np.isfinite(v))[0])
            raise ValueError(
                f"{where}: observed {name!r} must be finite; frame {index[0]} holds NaN or Inf: {v[index]} "
                f"at index {index}."
            )
    if t[0] < 0:
        raise ValueError(
            f"{where}: the observed times must be ≥ 0 (t = 0 is the scene's initial rod); got t[0] = {t[0]}."
        )
    if t.size > 1 and not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(~(np.diff(t) > 0))[0])
        raise ValueError(
            f"{where}: the observed times must be strictly increasing; got t[{i}] = {t[i]} and "
            f"t[{i + 1}] = {t[i + 1]}."
        )
    if not steps:
        if dt is None:
            raise ValueError(f"{where}: pass dt (a fitted t0 needs the simulation's step).")
        return t, Xs, Ds, float(_checks.real(where, "dt", dt, positive=True)), None
    if dt is not None:
        dt = _checks.real(where, "dt", dt, positive=True)
        q = t / dt
        n = np.rint(q)
        bad = np.abs(q - n) > 1e-6 * np.maximum(1.0, n)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{where}: every observed time must be a whole number of steps dt = {dt:g} (to a relative "
                f"1e-6); got t[{i}] = {t[i]:.10g} = {q[i]:.10g} dt."
            )
        n = n.astype(np.int64)
        if np.any(np.diff(n) <= 0):
            i = int(np.flatnonzero(np.diff(n) <= 0)[0])
            raise ValueError(
                f"{where}: the observed times t[{i}] = {t[i]:.10g} and t[{i + 1}] = {t[i + 1]:.10g} fall on "
                f"the same step of dt = {dt:g}; the times must be distinct whole numbers of steps."
            )
    else:
        if step is None:
            raise ValueError(f"{where}: pass dt (the observed data carry no step numbers).")
        s = np.asarray(step)
        if s.shape != t.shape or not np.issubdtype(s.dtype, np.number) or np.iscomplexobj(s):
            raise ValueError(
                f"{where}: observed 'step' must hold the step number of each frame, shape {t.shape}; got "
                f"{_checks.show(step)}."
            )
        sf = s.astype(np.float64)
        if not np.all(np.isfinite(sf)) or np.any(sf < 0) or np.any(sf != np.rint(sf)):
            raise ValueError(
                f"{where}: observed 'step' must hold non-negative whole step numbers; got "
                f"{_checks.show(step)}."
            )
        n = sf.astype(np.int64)
        k = int(np.argmax(n))
        if n[k] <= 0:
            raise ValueError(
                f"{where}: observed 'step' are all 0: pass dt (the step numbers cannot give it)."
            )
        dt = float(t[k] / n[k])
        bad = np.abs(t / dt - n) > 1e-6 * np.maximum(1.0, n)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{where}: observed step numbers are inconsistent with t: t = step·dt must hold with dt = "
                f"{dt:g} (from the last frame), but frame {i} has step {n[i]} and t = {t[i]:.10g} "
                f"(step·dt = {n[i] * dt:.10g}); pass dt explicitly if the steps are not those of t."
            )
    if n[-1] < 1:
        raise ValueError(
            f"{where}: observed needs at least one frame after t = 0 (frame 0 is the scene's initial rod)."
        )
    return t, Xs, Ds, float(dt), n


# ------------------------------------------------------------------------------------------------------
# Matching the observed rods with the simulated ones


def _match_positions(X, closed, where="fit"):
    """σ `(T, Mo)` of the observed frames; `ValueError` at a zero-length polyline segment."""
    Y = np.concatenate([X, X[:, :1]], axis=1) if closed else X
    L = np.linalg.norm(np.diff(Y, axis=1), axis=-1)
    # "Coincident" relative to the frame's mean segment: σ would be ill-defined there.
    tiny = L <= 1e-12 * np.mean(L, axis=1, keepdims=True)
    if np.any(tiny):
        f, j = (int(v) for v in np.argwhere(tiny)[0])
        j1 = (j + 1) % X.shape[1]
        raise ValueError(
            f"{where}: observed frame {f} has coincident consecutive points {j} and {j1} (a zero-length "
            "polyline segment, so the arclength positions are undefined there); resampling by arclength "
            "needs distinct consecutive points."
        )
    return arclength_positions(X, closed)


def _match_rods(rods, X, D, match, triads, where="fit"):
    """(closed, arclength, triad_rods, σ): tuples over the rods (`triad_rods` the rods whose triads are
    compared), each observed rod matched with its simulated rod by `match` (module docstring of
    `jaxrod.inverse.fit`; `None`: points when Mo = Mx, else arclength)."""
    name = _Naming(len(rods) == 1)
    closed, arclength, sigma = [], [], []
    for j, (rod, Xj) in enumerate(zip(rods, X)):
        Mx, Mo = rod.X.shape[0], Xj.shape[1]
        mj = match if match is not None else ("points" if Mo == Mx else "arclength")
        if mj == "nearest":
            closed.append(bool(rod.closed))
            arclength.append("nearest")
            sigma.append(np.asarray(Xj))
            continue
        if mj == "points" and Xj.shape[1] != rod.X.shape[0]:
            x = name.key("X", j)
            raise ValueError(
                f"{where}: match='points' needs observed {x} frames of {name.rod(j)}'s shape: observed {x} "
                f"frames have shape {Xj.shape[1:]}; {name.scene_rod(j)} has {rod.X.shape} (use "
                "match='arclength' or None to resample the simulated centerline by arclength)."
            )
        closed.append(bool(rod.closed))
        arclength.append(mj == "arclength")
        at = where if name.one else f"{where}: rod {j}"
        sigma.append(_match_positions(Xj, rod.closed, at) if mj == "arclength" else None)
    triad_rods = ()
    if triads:
        given = tuple(j for j, d in enumerate(D) if d is not None)
        if not given and not name.one:
            raise ValueError(
                f"{where}: triads=True needs observed triads 'D' of at least one rod (a tuple with a "
                "(T, M_j, 3, 3) array for each rod whose triads are compared, None for the others); got none."
            )
        # Several rods: those whose triads are observed; one rod: its own, which must be observed.
        triad_rods = given or (0,)
        for j in triad_rods:
            rod, Mo = rods[j], X[j].shape[1]
            if arclength[j] is not False:
                raise ValueError(
                    f"{where}: triads=True compares {name.triads_of(j)} point by point, which needs "
                    f"match='points' and observed {name.key('X', j)} of the rod's shape ({rod.X.shape[0]}, "
                    f"3); got match={'arclength' if arclength[j] is True else 'nearest'!r} with Mo = "
                    f"{Mo}{name.leave_out(j)}."
                )
            if D[j] is None or D[j].shape[1:] != rod.D.shape:
                raise ValueError(
                    f"{where}: triads=True needs observed triads {name.key('D', j)!r} of shape (T, M, 3, 3) "
                    f"matching {name.rod(j)}, (T, {rod.D.shape[0]}, 3, 3); got "
                    f"{None if D[j] is None else D[j].shape}."
                )
    return tuple(closed), tuple(arclength), triad_rods, tuple(sigma)


class Observations(eqx.Module):
    """The observed data of a `fit`, matched with the scene's rods; tuples over the rods.

    **Fields:** `t` `(T,)` the observed times; `n` `(T,)` the step number of each; `dt` the step;
    `X` one `(T, Mo_j, 3)` array per rod; `D` one `(T, M_j, 3, 3)` array or `None` per rod; `closed`
    whether each rod is closed; `arclength` whether its simulated centerline is resampled by arclength
    (then `sigma[j]` holds the `(T, Mo_j)` arclength positions of its observed points; `None`
    otherwise); `triad_rods` the rods whose triads are compared (empty without `triads`).
    """

    t: np.ndarray
    n: np.ndarray
    dt: float
    X: tuple
    D: tuple
    closed: tuple
    arclength: tuple
    sigma: tuple
    triad_rods: tuple


def observations(scene, observed, dt, match, triads: bool, where="fit", dim=3, steps=True) -> Observations:
    """The checked `observed` data of `scene` (a `Trajectory` or a mapping; `fit`'s docstring), in the
    tuple form over the rods, each observed rod matched with the scene's (`match`); `dim` and `steps`
    as in `_observed`."""
    rods = scene.rods
    t, X, D, dt, n = _observed(observed, dt, where, n_rods=len(rods), dim=dim, steps=steps)
    closed, arclength, triad_rods, sigma = _match_rods(rods, X, D, match, triads, where)
    return Observations(t, n, dt, X, D, closed, arclength, sigma, triad_rods)


def noise(noise, triads, where="fit"):
    """The user's σ as a tuple: `(σ_X,)`, or `(σ_X, σ_D)` with `triads`; `None` for none given."""
    if noise is None:
        return None
    if triads:
        if not (isinstance(noise, (tuple, list)) and len(noise) == 2):
            raise ValueError(
                f"{where}: with triads=True, noise must be a pair (σ_X, σ_D) of positive numbers (the "
                f"centerline and triad-entry noise); got {_checks.show(noise)}."
            )
        return tuple(_checks.real(where, f"noise[{i}]", v, positive=True) for i, v in enumerate(noise))
    if isinstance(noise, (tuple, list)):
        raise ValueError(
            f"{where}: noise must be one positive number (the σ of each observed centerline coordinate) "
            f"unless triads=True; got {_checks.show(noise)}."
        )
    return (_checks.real(where, "noise", noise, positive=True),)
