"""`fit`: estimate rod moduli (and optionally κ and μ) from an observed trajectory, with standard errors.

**The loss.** The simulation is `jaxrod.solve` of the scene with parameters θ from the scene's initial
rod; it is compared with the observed centerlines (and, optionally, the triads) at the T observed times:

    J(θ) = (1/T) Σ_t [ (1/Mo) Σ_j |X̃_j(t; θ) − X̂_j(t)|² / ℓ² + w_D (1/M) Σ_k ‖D_k(t; θ) − D̂_k(t)‖²_F ],

X̂_j(t) the Mo observed points, X̃_j the simulated centerline at the same places (below), ℓ² the mean
squared distance of the observed points from their centroid (so J is dimensionless) and w_D the
`triad_weight`.

**Observations as experiments deliver them.** The observed times may start after 0 and be unevenly
spaced: they must be strictly increasing, t ≥ 0, and whole numbers n_i of steps dt (to a relative
1e-6). The simulation saves every g steps, g the greatest common divisor of the n_i, and the loss picks
the observed frames out of its frames; evenly spaced frames from t = 0 are compared as they are. The
observed centerlines may have another number of points Mo ≥ 2 than the rod's Mx (`match`):

- `"points"`: point j against the rod's point j (needs Mo = Mx; the only comparison of triads);
- `"arclength"`: the simulated centerline is resampled at the observed points' normalized arclength
  positions. For each observed frame σ_j = s_j / S, s_j the length along the observed polyline from
  its first point to point j and S its whole length (for a closed rod the polyline is closed, so
  σ ∈ [0, 1); for an open rod σ runs from 0 to 1); X̃_j is the point at arclength σ_j·S_sim along the
  simulated polyline X[0], X[1], … (closed for a closed rod), by linear interpolation (`resample`). This
  assumes that the observed points are ordered along the centerline and that the first one is the
  rod's first material point X[0] (for an open rod, the last one is X[-1]). σ is data (computed once);
  X̃ is differentiable in X.
- `None` (default): `"points"` when Mo = Mx, else `"arclength"`.

**Several rods.** For a scene of a tuple of rods the observed `"X"` is a tuple of one `(T, Mo_j, 3)`
array per rod, in the scene's order (a several-rod `Trajectory` has it), each matched as above on its
own rod (`match=None` chooses per rod); `"D"` is optionally a tuple of a `(T, M_j, 3, 3)` array or `None`
per rod, and `triads=True` compares the triads of the rods that have them. The residuals of all rods are
concatenated along the point axis: J is the formula above over the Σ_j Mo_j observed points (and the
Σ M_j compared triads), with ℓ² the mean squared distance of the observed points from their own rod's
centroid, so its weights and the covariance below keep their form.

**Optimization.** Positive parameters (the moduli a, b, and the fluid's and terms' parameters whose
declaration says so, `jaxrod.Parameter.fit_log`: by default the positive ones, such as the fluid
coefficients and the stiffnesses) are optimized as their logarithms, which keeps them positive and
makes the step sizes relative; κ, rates, forces and targets are optimized as they are. Two kinds of optimizer:

- an optax optimizer (default `optax.adam(0.05)`): the gradient is exact (reverse mode through the
  whole run, memory-bounded by `solve`'s checkpointing);
- an optimistix least-squares solver (`optimistix.LevenbergMarquardt`, `optimistix.GaussNewton`, …):
  J = Σ ρ² over the weighted residual vector ρ(θ) (the centerline residuals over √(T·Mo·ℓ²), the
  triad residuals times √(w_D/(T·M))), one solver step per iteration (its Jacobian by forward mode).
  The solver's `terminate` stops the fit early, so `loss` and `history` may be shorter than steps + 1.

**Uncertainties** (Gauss–Newton, or Laplace, approximation at the optimum). r(θ) is the residual vector
(X̃ − X̂ flattened, in length units; with triads also D − D̂), J_r = ∂r/∂θ its Jacobian by forward mode
(`jax.jacfwd` through the solve), W the loss's weights of its entries (J = rᵀWr) and σ² the noise
variance of each entry. The covariance of the fitted θ is the sandwich (JᵣᵀWJᵣ)⁻¹ JᵣᵀWΣWJᵣ (JᵣᵀWJᵣ)⁻¹,
Σ = diag(σ²); without triads W is uniform and it is the familiar σ²(JᵣᵀJᵣ)⁻¹. σ is the user's `noise`
or, if not given, the residual standard deviation σ² = RSS/(N − P) (N entries, P fitted numbers; with
triads each block's RSS over its share of N − P). It is computed in θ = log p and transformed,
Cov_p = diag(p) Cov_θ diag(p) (identical to computing it in p: the Jacobians differ by that diagonal).

**Identifiability.** In a quasi-static scene (`Stokes`, `Dry`) the rod follows the gradient flow
(U, Ω) = −M ∂E: E is linear in the moduli a, b (κ, a rest curvature, is not a scale) and the mobility
M is inversely proportional to μ (`Stokes`: −μΔu + ∇p = f; with `couples=False` the rotational drag is
8πμa_r³) or to the drags ζ, ζ_r (`Dry`: `drag`, `rotational_drag`). Scaling every a_i, b_i and every
mobility parameter by the same λ leaves the rates, hence the trajectory and J, unchanged, so they
cannot all be fitted together. `fit` raises `ValueError` when `params` cover that whole direction:
every component of a and b is fitted (through any of `a`, `a1`, …, `a12`, `b`, `b12`, …) or is not
fitted but 0, and every mobility parameter is fitted. The mobility parameters are those the fluid
model declares with `scaling=True` (`AbstractFluid.mobility_scales`: `mu`; or both `drag` and
`rotational_drag`; or those of a model of your own). Fix one of them (e.g. μ at its known value);
fitting e.g. (`a`, `a3`, `mu`) with b fixed is fine. With several rods "every component" means every
rod's (a bare name covers all rods, `moduli[i].…` rod i); with energy terms their energy scales scale
too, so the set is degenerate only if it also fits every term's (`AbstractTerm.energy_scales`, the
parameters the term declares with `scaling=True`: `terms[k].stiffness` of a `Contact`, `Motor` or
point `Tether`, `rotational_stiffness` of a triad `Tether`, `force` of a `BodyForce`; a term that
declares none is taken not to scale). In a `NavierStokes` scene ρ(∂u/∂t + u·∇u) breaks the invariance
unless ρ is scaled too, so `NavierStokes` declares both μ and ρ: there `fit` refuses the set only when
it also fits `rho`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array, Float

from .. import _checks
from ..integrate.drivers import _default_checkpoint, _solve_run, stepper_for
from ..integrate.steppers import UNSTABLE, AbstractStepper
from ..output.trajectory import Trajectory
from ..scene import Scene
from .parameters import _component, _fit_log, _parse, _set, check_name, get_parameter

if TYPE_CHECKING:
    import optimistix as optx


class FitResult(eqx.Module):
    """What `fit` returns.

    **Fields:**

    - `params`: the fitted values, a dict name → array (`()` or `(3,)`).
    - `scene`: the scene with them.
    - `loss`: `(I,)` the loss at the parameters of each iteration, the last entry at the returned
      parameters; I = steps + 1, or fewer when a least-squares solver stopped early.
    - `history`: a dict name → `(I, ...)` of the parameter values along the way.
    - `trajectory`: the `Trajectory` of the fitted scene at the observed times (the rod's own points).
    - `stderr`: a dict name → array of the parameter's shape, the standard errors of the fitted values
      (`inf` for a value the data do not determine; `None` with `uncertainty=False`).
    - `covariance`: `(P, P)` the covariance of the fitted values flattened in `params` order (vectors
      flattened), in natural units (not logarithms); `nan` rows and columns for undetermined values.
    - `noise`: the σ used for the covariance: `()` for the centerline, `(2,)` (σ_X, σ_D) with triads.

    `correlation` (a property) is the `(P, P)` correlation matrix of `covariance`.
    """

    params: dict
    scene: Scene
    loss: Float[Array, " I"]
    history: dict
    trajectory: Trajectory
    stderr: dict | None = None
    covariance: Float[Array, "P P"] | None = None
    noise: Float[Array, "*two"] | None = None

    @property
    def correlation(self) -> Float[Array, "P P"] | None:
        """The `(P, P)` correlation matrix Cov_ij / √(Cov_ii Cov_jj) of `covariance`."""
        if self.covariance is None:
            return None
        d = jnp.sqrt(jnp.diag(self.covariance))
        return self.covariance / (d[:, None] * d[None, :])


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


# ------------------------------------------------------------------------------------------------------
# Observed data


def _observed(observed, dt, where="fit"):
    """(t, X, D or None, dt, n) from a Trajectory or a mapping with "t", "X" (and "D", "step"); n the
    step number of each observed frame. For several rods `X` is a tuple of `(T, Mo_j, 3)` arrays, and `D`
    (if given) a tuple of `(T, M_j, 3, 3)` arrays or `None` entries; each is checked like one rod's."""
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
    several = isinstance(X, (tuple, list))
    if several and not X:
        raise ValueError(f"{where}: observed 'X' is an empty tuple; give one (T, Mo, 3) array per rod.")
    Xs = tuple(X) if several else (X,)
    Ds = (tuple(D) if isinstance(D, (tuple, list)) else (D,)) if D is not None else (None,) * len(Xs)
    label = (lambda k, j: f"{k}[{j}]") if several else (lambda k, j: k)
    Xs = tuple(
        np.asarray(_checks.float_array(where, f"observed {label('X', j)!r}", x)) for j, x in enumerate(Xs)
    )
    for j, X in enumerate(Xs):
        if t.ndim != 1 or t.size < 1 or X.ndim != 3 or X.shape[0] != t.size or X.shape[2] != 3:
            raise ValueError(
                f"{where}: observed needs T ≥ 1 times t (T,) and centerline points {label('X', j)} of shape "
                f"(T, Mo, 3); got t {t.shape}, {label('X', j)} {X.shape}."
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
            frame = int(np.flatnonzero(~np.isfinite(v.reshape(len(v), -1)).all(1))[0])
            raise ValueError(f"{where}: observed {name!r} must be finite; frame {frame} holds NaN or Inf.")
    X = Xs if several else Xs[0]
    D = Ds if isinstance(D, (tuple, list)) else Ds[0]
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
    return t, X, D, float(dt), n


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


def _per_rod(scene, X, D, where="fit"):
    """(X, D) as the scene's rods need them: for several rods a tuple of one X per rod (and D a tuple of
    one entry per rod, `None` where a rod's triads are not observed); for one rod one array (a tuple of
    one is unwrapped). `ValueError` for a wrong number of observed rods."""
    n = len(scene.rods)
    if not scene.several:
        return _single(where, "X", "(T, Mo, 3)", X), _single(where, "D", "(T, M, 3, 3)", D)
    if not isinstance(X, tuple) or len(X) != n:
        got = f"a tuple of {len(X)} arrays" if isinstance(X, tuple) else f"one array of shape {np.shape(X)}"
        raise ValueError(
            f"{where}: the scene has {n} rods, so observed 'X' must be a tuple of {n} centerline arrays "
            f"(T, Mo_j, 3), one per rod in the scene's order; got {got}."
        )
    if D is None:
        return X, (None,) * n
    if not isinstance(D, tuple) or len(D) != n:
        got = f"a tuple of {len(D)}" if isinstance(D, tuple) else f"one array of shape {np.shape(D)}"
        raise ValueError(
            f"{where}: the scene has {n} rods, so observed 'D' must be a tuple of {n} entries, a (T, M_j, 3, "
            f"3) array or None for each rod in the scene's order; got {got}."
        )
    return X, D


def _match_rods(scene, X, D, match, triads, where="fit"):
    """For several rods: (closed, arclength, triad_rods, σ), tuples over the rods (`triad_rods` the rods
    whose triads are compared), each rod matched as one rod is (`match`, module docstring)."""
    closed, arclength, sigma = [], [], []
    for j, (rod, Xj) in enumerate(zip(scene.rods, X)):
        Mx, Mo = rod.X.shape[0], Xj.shape[1]
        mj = match if match is not None else ("points" if Mo == Mx else "arclength")
        if mj == "points" and Xj.shape[1:] != rod.X.shape:
            raise ValueError(
                f"{where}: match='points' needs observed X[{j}] frames of rod {j}'s shape: they have shape "
                f"{Xj.shape[1:]}; rod {j} has {rod.X.shape} (use match='arclength' or None to resample the "
                "simulated centerline by arclength)."
            )
        closed.append(bool(rod.closed))
        arclength.append(mj == "arclength")
        sigma.append(_match_positions(Xj, rod.closed, f"{where}: rod {j}") if mj == "arclength" else None)
    triad_rods = ()
    if triads:
        triad_rods = tuple(j for j, d in enumerate(D) if d is not None)
        if not triad_rods:
            raise ValueError(
                f"{where}: triads=True needs observed triads 'D' of at least one rod (a tuple with a "
                "(T, M_j, 3, 3) array for each rod whose triads are compared, None for the others); got none."
            )
        for j in triad_rods:
            rod = scene.rods[j]
            if arclength[j]:
                raise ValueError(
                    f"{where}: triads=True compares rod {j}'s triads point by point, which needs "
                    f"match='points' and observed X[{j}] of the rod's shape ({rod.X.shape[0]}, 3); got Mo "
                    f"= {X[j].shape[1]} (give D[{j}] = None to leave its triads out)."
                )
            if D[j].shape[1:] != rod.D.shape:
                raise ValueError(
                    f"{where}: observed triads D[{j}] must have shape (T, {rod.D.shape[0]}, 3, 3), matching "
                    f"rod {j}; got {D[j].shape}."
                )
    return tuple(closed), tuple(arclength), triad_rods, tuple(sigma)


# ------------------------------------------------------------------------------------------------------
# The problem


def _to_theta(scene, name, v):
    """θ of parameter `name`: its logarithm where the declaration says so (`jaxrod.Parameter.fit_log`,
    the positive moduli a, b), the value itself otherwise."""
    return jnp.log(v) if _fit_log(scene, name) else v


def _from_theta(scene, name, v):
    return jnp.exp(v) if _fit_log(scene, name) else v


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
    # The simulated frames compared (None: all of them, the evenly spaced case) and whether the
    # centerline is resampled by arclength (then `data` holds σ).
    frames: tuple | None = eqx.field(static=True, default=None)
    arclength: bool | tuple = eqx.field(static=True, default=False)
    closed: bool | tuple = eqx.field(static=True, default=True)
    # Several rods: `arclength` and `closed` are tuples over the rods, and the triads of the rods
    # `triad_rods` are compared (with `triads`).
    triad_rods: tuple = eqx.field(static=True, default=())

    def scene(self, scene, theta):
        for n in self.params:
            scene = _set(scene, n, _from_theta(scene, n, theta[n]))
        return scene

    def run(self, scene, theta):
        """The simulation at θ. Where the stepper's own check fails (RKC's stiffness guard: fixed stages
        that the stiffness outgrew), the frames are NaN, so the loss is +inf like that of an unstable
        explicit step: line searches shorten the step, and `fit` says so if an iterate lands there."""
        sc = self.scene(scene, theta)
        dt = jnp.asarray(self.dt, sc.rods[0].X.dtype)
        K = _default_checkpoint(sc, self.checkpoint_every, "fit", self.stepper)
        tr, _, code = _solve_run(sc, dt, round(self.t1 / self.dt), self.save_every, K, self.stepper)
        bad = code >= UNSTABLE
        return eqx.tree_at(lambda t: t.X, tr, jax.tree.map(lambda x: jnp.where(bad, jnp.nan, x), tr.X))

    def observed_run(self, scene, theta):
        """The run at the observed frames."""
        return _select(self.run(scene, theta), self.frames)

    def residuals(self, scene, theta, data):
        """(the run at the observed frames, X̃ − X̂ `(T, Mo, 3)`, D − D̂ `(T, M, 3, 3)` or None), the
        residuals in the data's units."""
        Xo, Do, _, sigma = data
        tr = self.observed_run(scene, theta)
        if isinstance(tr.X, tuple):  # several rods: concatenated along the point axis
            parts = zip(tr.X, sigma, self.closed, self.arclength)
            X = jnp.concatenate([resample(x, s, c) if a else x for x, s, c, a in parts], axis=1)
            D = jnp.concatenate([tr.D[j] for j in self.triad_rods], axis=1) if self.triads else None
            return tr, X - Xo, (D - Do) if self.triads else None
        X = resample(tr.X, sigma, self.closed) if self.arclength else tr.X
        return tr, X - Xo, (tr.D - Do) if self.triads else None

    def weights(self, data):
        """The loss's weights of the two residual blocks (J = wX Σ|rX|² + wD Σ‖rD‖²)."""
        Xo, Do, scale, _ = data
        T, Mo = Xo.shape[:2]
        wD = self.triad_weight / (T * Do.shape[1]) if self.triads else 0.0
        return 1.0 / (T * Mo * scale), wD

    def loss_of(self, rX, rD, data):
        """J from the residuals."""
        scale = data[2]
        J = jnp.mean(jnp.sum(rX**2, -1)) / scale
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
        frames)."""
        tr, rX, rD = self.residuals(scene, theta, data)
        wX, wD = self.weights(data)
        rho = jnp.sqrt(wX) * rX.ravel()
        if self.triads:
            rho = jnp.concatenate([rho, math.sqrt(wD) * rD.ravel()])
        return rho, tr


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


@eqx.filter_jit
def _update(problem: _Problem, opt, scene, theta, state, data):
    loss = lambda th: problem.loss(scene, th, data)
    value, grad = jax.value_and_grad(loss)(theta)
    upd, state = opt.update(grad, state, theta, value=value, grad=grad, value_fn=loss)
    return optax.apply_updates(theta, upd), state, value


_loss = eqx.filter_jit(lambda problem, scene, theta, data: problem.loss(scene, theta, data))
_run = eqx.filter_jit(lambda problem, scene, theta: problem.observed_run(scene, theta))
_DEFAULT_OPTIMIZER = optax.adam(0.05)


@eqx.filter_jit
def _jacobian(problem: _Problem, scene, theta, data):
    """(∂r/∂θ, a dict name → `(N, *shape)`; (r `(N,)`, J, the run at the observed frames)): forward
    mode, one tangent per fitted number; r is X̃ − X̂ flattened, then D − D̂ (with triads)."""

    def f(th):
        tr, rX, rD = problem.residuals(scene, th, data)
        r = rX.ravel() if rD is None else jnp.concatenate([rX.ravel(), rD.ravel()])
        return r, (r, problem.loss_of(rX, rD, data), tr)

    return jax.jacfwd(f, has_aux=True)(theta)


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


# ------------------------------------------------------------------------------------------------------
# Identifiability


def _check_identifiable(scene, params, where="fit"):
    """`ValueError` when `params` cover the scaling direction of a gradient-flow scene (module docstring):
    every modulus a_i, b_i of every rod, every energy scale of the terms (`AbstractTerm.energy_scales`)
    and every mobility parameter of the fluid model (`AbstractFluid.mobility_scales`, the parameters it
    declares with `scaling=True`)."""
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
# Uncertainties


def _noise(noise, triads, where="fit"):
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


# Singular values of the column-scaled weighted Jacobian below this fraction of the largest count as
# zero: a direction the data determine 1e7 times worse than the best one (its variance 1e14 times
# larger). Jacobian round-off (~1e-12 relative through a long run) puts an exactly flat direction at
# ~1e-12, far below; a merely weak one stays well above.
_RCOND = 1e-7


def _covariance(problem, params, theta, r, jac, data, noise, scene):
    """(stderr dict, covariance `(P, P)`, noise used) in natural units (module docstring)."""
    Xo = data[0]
    NX = int(np.prod(Xo.shape))
    r = np.asarray(r, np.float64)
    N = r.size
    J = np.concatenate([np.asarray(jac[n], np.float64).reshape(N, -1) for n in params], axis=1)
    P = J.shape[1]
    wX, wD = (float(w) for w in problem.weights(data))
    w = np.full(N, wX)
    w[NX:] = wD
    if noise is None:
        dof = N - P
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
            stacklevel=3,
        )
    # θ = log p for the positive parameters: Cov_p = diag(p) Cov_θ diag(p).
    jac_p = np.concatenate(
        [
            np.broadcast_to(
                np.exp(np.asarray(theta[n])) if _fit_log(scene, n) else 1.0, np.shape(theta[n])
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
        stderr[n] = jnp.asarray(np.sqrt(np.maximum(var[k : k + size], 0.0)).reshape(np.shape(theta[n])))
        k += size
    return stderr, jnp.asarray(cov), jnp.asarray(sig[0] if len(sig) == 1 else np.asarray(sig))


# ------------------------------------------------------------------------------------------------------
# fit


def fit(
    scene: Scene,
    observed,
    params=("a", "b"),
    *,
    optimizer: optax.GradientTransformation | optx.AbstractLeastSquaresSolver | None = None,
    steps: int = 300,
    dt: float | None = None,
    triads: bool = False,
    triad_weight: float = 1.0,
    checkpoint_every: int | None = None,
    progress: bool = False,
    stepper: AbstractStepper | None = None,
    match: str | None = None,
    noise=None,
    uncertainty: bool = True,
) -> FitResult:
    """Fit parameters of `scene` to an `observed` trajectory (see the module docstring for the loss,
    the resampling rule, the uncertainty formula and the identifiability rule).

    **Arguments:**

    - `scene`: the `jaxrod.Scene` whose initial rod and fixed parameters the simulation uses; its values
      of the fitted parameters are the starting guess.
    - `observed`: a `jaxrod.Trajectory` (e.g. from `jaxrod.simulate` or `jaxrod.load`), or a mapping with
      `"t"` `(T,)` strictly increasing times t ≥ 0, each a whole number of steps dt (not necessarily
      evenly spaced nor starting at 0; a frame at t = 0 is compared with the scene's initial rod), `"X"`
      `(T, Mo, 3)` centerline points (Mo ≥ 2, ordered along the rod from X[0]) and optionally `"D"`
      `(T, M, 3, 3)` triads and `"step"` `(T,)` step numbers. For several rods `"X"` is a tuple of one
      `(T, Mo_j, 3)` array per rod (in the scene's order) and `"D"` a tuple of `(T, M_j, 3, 3)` arrays or
      `None` (module docstring).
    - `params`: names of the parameters to fit (see `jaxrod.parameters`): e.g. `("a12", "a3", "b")`,
      `("a", "b", "kappa3")`, `("a", "mu")`; for several rods and terms e.g. `("moduli[1].a12",
      "terms[0].stiffness")`.
    - `optimizer`: an optax optimizer (default `optax.adam(0.05)`: on log-parameters, steps of about 5%;
      optimizers that need the loss, `optax.lbfgs` and line searches, get `value`, `grad` and
      `value_fn`), or an `optimistix.AbstractLeastSquaresSolver` such as
      `optimistix.LevenbergMarquardt(rtol=1e-8, atol=1e-10)`: one solver step per iteration on the
      weighted residuals; its termination criterion may stop the fit before `steps` iterations.
    - `steps`: number of iterations (at most, for a least-squares solver).
    - `dt`: time step of the simulation (default: t / step from the observed step numbers, which must
      then satisfy t = step·dt).
    - `triads`: also fit the observed triads, with weight `triad_weight` (pointwise only: needs Mo = Mx).
    - `checkpoint_every`: passed to `jaxrod.solve`.
    - `progress`: tqdm progress bar.
    - `stepper`: the simulation's time stepper (default `jaxrod.Midpoint()`); it must be reverse-mode
      differentiable: `jaxrod.Midpoint()`, `jaxrod.Adaptive(...)` or `jaxrod.RKC()` for stiff
      quasi-static scenes, whose stage count `fit` fixes once from the stiffness of the initial state
      (`RKC.prepare`), so that dt may be as large as the observation spacing. An iterate whose
      stiffness the fixed stages cannot follow (RKC's guard) counts as J = +inf, like an unstable
      explicit step.
    - `match`: `"points"`, `"arclength"` or `None` (points when Mo = Mx, else arclength): how the
      simulated centerline is compared with the observed points (module docstring).
    - `noise`: the standard deviation σ of each observed centerline coordinate (length units), for the
      covariance; with `triads=True` a pair (σ_X, σ_D), σ_D that of each triad entry. Default: estimated
      from the residuals at the optimum, σ² = RSS/(N − P). A frame at t = 0 compares the scene's initial
      rod, which no parameter moves: if that rod was built from the observed frame 0, leave the frame
      out of `observed` (its zero residuals would bias the estimate of σ low).
    - `uncertainty`: compute `stderr` and `covariance` (one forward-mode Jacobian, P tangents, at the
      fitted values); `False` skips it (those fields are then `None`).

    **Returns:** a `FitResult`: the fitted values, the loss and parameter history, the fitted scene's
    trajectory at the observed times, and the Gauss–Newton standard errors and covariance
    Cov = (JᵣᵀWJᵣ)⁻¹ JᵣᵀWΣWJᵣ (JᵣᵀWJᵣ)⁻¹ (σ²(JᵣᵀJᵣ)⁻¹ without triads). If JᵣᵀWJᵣ is singular or
    ill-conditioned, a `RuntimeWarning` names the undetermined parameters, whose standard errors are
    `inf` and covariance entries `nan`.

    **Raises:** `ValueError` for unknown parameter names, for a parameter set that covers the scaling
    invariance of the scene (a quasi-static scene: every a_i and b_i fitted, or not fitted but 0, and
    every mobility parameter, μ or both drags, fitted), and for observed data that do not match the
    scene (shapes, Mo < 2, times negative, not increasing or not whole numbers of steps, step numbers
    inconsistent with t, NaN/Inf, coincident consecutive points for `"arclength"`, `"points"` with
    Mo ≠ Mx, triads without pointwise data, a number of observed rods other than the scene's);
    `TypeError` for an optimizer of neither kind;
    `FloatingPointError` if an iterate makes the simulation non-finite (a line search's trial points
    may: they count as J = +inf and the search shortens the step; a trust region rejects them).
    """
    params = (params,) if isinstance(params, str) else tuple(params)
    if not params:
        raise ValueError("fit: params must name at least one parameter.")
    for name in params:
        check_name(scene, name, where="fit")
        if name == "rod":
            raise ValueError(
                "fit: params must not hold 'rod': the initial rod is not a fitted parameter (the observed "
                "frame 0 is it)."
            )
    _checks.instance("fit", "scene", scene, Scene, "jaxrod.Scene")
    _check_identifiable(scene, params)
    steps = _checks.integer("fit", "steps", steps, 0)
    triads = _checks.boolean("fit", "triads", triads)
    progress = _checks.boolean("fit", "progress", progress)
    uncertainty = _checks.boolean("fit", "uncertainty", uncertainty)
    triad_weight = _checks.real("fit", "triad_weight", triad_weight, nonnegative=True)
    if match is not None:
        match = _checks.choice("fit", "match", match, ("points", "arclength"))
    noise = _noise(noise, triads)
    least_squares = False
    if optimizer is not None and not (
        callable(getattr(optimizer, "init", None)) and callable(getattr(optimizer, "update", None))
    ):
        import optimistix as optx

        least_squares = isinstance(optimizer, optx.AbstractLeastSquaresSolver)
        if not least_squares:
            raise TypeError(
                f"fit: optimizer must be an optax.GradientTransformation (with init and update) or an "
                f"optimistix.AbstractLeastSquaresSolver; got {type(optimizer).__name__} "
                f"{_checks.show(optimizer)}."
            )
    if checkpoint_every is not None:
        _checks.integer("fit", "checkpoint_every", checkpoint_every, 1)
    stepper = stepper_for("fit", stepper)
    t, X, D, dt, n = _observed(observed, dt)
    # RKC(): the stage count fixed from the initial stiffness (a static scan that reverse mode follows).
    stepper = stepper.check(scene, dt, "fit", differentiate=True)
    if not stepper.differentiable:
        raise ValueError(
            f"fit: the stepper must be reverse-mode differentiable; got {type(stepper).__name__}, whose "
            "differentiable property is False. Use jaxrod.Midpoint(), jaxrod.Adaptive(...) or jaxrod.RKC()."
        )
    X, D = _per_rod(scene, X, D)
    dtype = scene.rods[0].X.dtype
    triad_rods = ()
    if scene.several:
        # One (T, Mo_j, 3) array per rod, each matched as a single rod's; the residuals of all rods are
        # concatenated along the point axis, so the loss and its weights are those of one rod with
        # ΣMo_j points (and ΣM_j triads of the rods whose triads are compared).
        closed, arclength, triad_rods, sigma = _match_rods(scene, X, D, match, triads)
        Xo = jnp.concatenate([jnp.asarray(x, dtype) for x in X], axis=1)
        Do = jnp.concatenate([jnp.asarray(D[j], dtype) for j in triad_rods], axis=1) if triads else None
        dev = [jnp.asarray(x, dtype) - jnp.mean(jnp.asarray(x, dtype), axis=1, keepdims=True) for x in X]
        scale = jnp.mean(jnp.sum(jnp.concatenate(dev, axis=1) ** 2, -1))
        sigma = tuple(None if s_ is None else jnp.asarray(s_, dtype) for s_ in sigma)
    else:
        Mx, Mo = scene.rod.X.shape[0], X.shape[1]
        closed = bool(scene.rod.closed)
        if match is None:
            match = "points" if Mo == Mx else "arclength"
        if triads and match != "points":
            raise ValueError(
                f"fit: triads=True compares triads point by point, which needs match='points' and observed X "
                f"of the rod's shape ({Mx}, 3); got match={match!r} with Mo = {Mo}."
            )
        if match == "points" and X.shape[1:] != scene.rod.X.shape:
            raise ValueError(
                "fit: match='points' needs observed X frames of the rod's shape: observed X frames have "
                f"shape {X.shape[1:]}; the scene's rod has {scene.rod.X.shape} (use match='arclength' or "
                "None to resample the simulated centerline by arclength)."
            )
        if triads and (D is None or D.shape[1:] != scene.rod.D.shape):
            raise ValueError(
                f"fit: triads=True needs observed triads 'D' of shape (T, M, 3, 3) matching the rod, "
                f"(T, {scene.rod.D.shape[0]}, 3, 3); got {None if D is None else D.shape}."
            )
        sigma = _match_positions(X, closed) if match == "arclength" else None
        arclength = match == "arclength"
        Xo = jnp.asarray(X, dtype)
        Do = jnp.asarray(D, dtype) if triads else None
        scale = jnp.mean(jnp.sum((Xo - jnp.mean(Xo, axis=1, keepdims=True)) ** 2, -1))
        sigma = None if sigma is None else jnp.asarray(sigma, dtype)

    g = int(np.gcd.reduce(n[n > 0]))
    frames = tuple(int(k) for k in n // g)
    if frames == tuple(range(frames[-1] + 1)):
        frames = None  # evenly spaced from t = 0: every simulated frame, as it is

    problem = _Problem(
        params,
        float(n[-1] * dt),
        dt,
        g,
        checkpoint_every,
        bool(triads),
        float(triad_weight),
        stepper,
        frames,
        arclength,
        closed,
        triad_rods,
    )
    data = (Xo, Do, scale, sigma)
    theta0 = {n_: _to_theta(scene, n_, jnp.asarray(get_parameter(scene, n_), dtype)) for n_ in params}
    values = lambda theta: {n_: _from_theta(scene, n_, theta[n_]) for n_ in params}

    losses, hist = [], {n_: [] for n_ in params}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(steps), desc="jaxrod fit", unit="it")

    why = f"the steps of {stepper} are unstable there"

    def nonfinite(i, current):
        vals = {k: np.asarray(v).tolist() for k, v in current.items()}
        return FloatingPointError(
            f"fit: the simulation turned non-finite at iteration {i} with parameters {vals} "
            f"({why}): reduce dt or the optimizer's step, or start closer."
        )

    def tick(value):
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(value):.3e}")

    if least_squares:
        import optimistix as optx

        fn, args = _Residual(problem), (scene, data)
        state = _lsq_init(optimizer, fn, theta0, args)
        # The solver's first step evaluates at θ0 and accepts it: loss[0].
        theta, state, done, result, value = _lsq_step(optimizer, fn, theta0, args, state)
        done, i = bool(done), 0
        while True:
            value = _loss(problem, scene, theta, data) if value is None else value
            current = values(theta)
            if not np.isfinite(float(value)):
                raise nonfinite(i, current)
            for k in params:
                hist[k].append(current[k])
            losses.append(value)
            if i > 0:
                tick(value)
            if i == int(steps) or done:
                break
            theta, state, done, result, value = _lsq_step(optimizer, fn, theta, args, state)
            done, i = bool(done), i + 1
            if result != optx.RESULTS.successful:
                warnings.warn(
                    f"fit: the least-squares solver stopped at iteration {i}: {optx.RESULTS[result]}",
                    RuntimeWarning,
                    stacklevel=2,
                )
                done = True
    else:
        opt = _DEFAULT_OPTIMIZER if optimizer is None else optimizer
        theta, state = theta0, opt.init(theta0)
        for _ in range(int(steps)):
            current = values(theta)
            for k in params:
                hist[k].append(current[k])
            theta, state, value = _update(problem, opt, scene, theta, state, data)
            if not np.isfinite(float(value)):
                raise nonfinite(len(losses), current)
            losses.append(value)
            tick(value)
    if bar is not None:
        bar.close()
    # At the returned parameters: the Jacobian (whose primal pass also gives the loss and the run) or,
    # without uncertainties, the loss and the run alone.
    if uncertainty:
        jac, (r, final, trajectory) = _jacobian(problem, scene, theta, data)
    else:
        final = _loss(problem, scene, theta, data) if not least_squares else losses[-1]
        # The Gauss–Newton family keeps the aux of its accepted point, here the run.
        trajectory = getattr(state, "aux", None) if least_squares else None
        if not isinstance(trajectory, Trajectory):
            trajectory = _run(problem, scene, theta)
    if not least_squares:
        if not np.isfinite(float(final)):
            raise FloatingPointError(
                f"fit: the simulation turned non-finite after the last iteration ({len(losses)}): reduce dt "
                "or the optimizer's step."
            )
        losses.append(final)
        fitted = values(theta)
        for k in params:
            hist[k].append(fitted[k])
    fitted = values(theta)
    stderr = covariance = noise_used = None
    if uncertainty:
        stderr, covariance, noise_used = _covariance(problem, params, theta, r, jac, data, noise, scene)
    return FitResult(
        params=fitted,
        scene=problem.scene(scene, theta),
        loss=jnp.stack(losses),
        history={k: jnp.stack(v) for k, v in hist.items()},
        trajectory=trajectory,
        stderr=stderr,
        covariance=covariance,
        noise=noise_used,
    )


def _single(where: str, key: str, shape: str, value):
    """The observed array of a one-rod scene: `value` itself, or the entry of a tuple of one."""
    if not isinstance(value, tuple):
        return value
    if len(value) != 1:
        raise ValueError(
            f"{where}: the scene has one rod, so observed {key!r} must be one {shape} array (or a tuple of "
            f"one); got a tuple of {len(value)}."
        )
    return value[0]
