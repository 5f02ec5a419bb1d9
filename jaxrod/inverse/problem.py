"""The problem set-up of `jaxrod.fit`: the fitted parameters as θ and back, the identifiability check,
and `_Problem`, the static description of a fit whose methods give the run, the residuals and the loss
at θ; the covariance of the fitted values at the optimum. The formulas are in `jaxrod.inverse.fit`'s
docstring.
"""

from __future__ import annotations

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from ..integrate.drivers import _default_checkpoint, _solve_run
from ..integrate.steppers import UNSTABLE, AbstractStepper
from ..output.trajectory import Trajectory
from ..scene import Scene
from .observations import Observations, resample
from .parameters import _component, _fit_log, _parse, _set, check_name, get_parameter

# ------------------------------------------------------------------------------------------------------
# The parameters


def check_params(scene, params, where="fit") -> tuple[str, ...]:
    """`params` as a tuple of names: each a parameter of `scene` (not the initial rod), and together
    identifiable (`_check_identifiable`); `TypeError` for a `scene` that is not a `jaxrod.Scene`."""
    params = (params,) if isinstance(params, str) else tuple(params)
    if not params:
        raise ValueError(f"{where}: params must name at least one parameter.")
    for name in params:
        check_name(scene, name, where=where)
        if name == "rod":
            raise ValueError(
                f"{where}: params must not hold 'rod': the initial rod is not a fitted parameter (the "
                "observed frame 0 is it)."
            )
    _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
    _check_identifiable(scene, params, where)
    return params


def _to_theta(scene, name, v):
    """θ of parameter `name`: its logarithm where the declaration says so (`jaxrod.Parameter.fit_log`,
    the positive moduli a, b), the value itself otherwise."""
    return jnp.log(v) if _fit_log(scene, name) else v


def _from_theta(scene, name, v):
    return jnp.exp(v) if _fit_log(scene, name) else v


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
    scan that reverse mode follows); `ValueError` for one that reverse mode cannot follow."""
    stepper = stepper.check(scene, dt, where, differentiate=True)
    if not stepper.differentiable:
        raise ValueError(
            f"{where}: the stepper must be reverse-mode differentiable; got {type(stepper).__name__}, whose "
            "differentiable property is False. Use jaxrod.Midpoint(), jaxrod.Adaptive(...) or jaxrod.RKC()."
        )
    return stepper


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

    def values(self, scene, theta) -> dict:
        """The parameters' values at θ, a dict name → array."""
        return {n: _from_theta(scene, n, theta[n]) for n in self.params}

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
        """(the run at the observed frames, X̃ − X̂ `(T, ΣMo_j, 3)`, D − D̂ `(T, ΣM_j, 3, 3)` or None), the
        residuals in the data's units, the rods' concatenated along the point axis."""
        Xo, Do, _, sigma = data
        tr = self.observed_run(scene, theta)
        rods = [tr.part(j) for j in range(len(self.closed))]  # each rod's frames (`part(0)` of one rod: tr)
        parts = zip(rods, sigma, self.closed, self.arclength)
        X = jnp.concatenate([resample(r.X, s, c) if a else r.X for r, s, c, a in parts], axis=1)
        if not self.triads:
            return tr, X - Xo, None
        return tr, X - Xo, jnp.concatenate([rods[j].D for j in self.triad_rods], axis=1) - Do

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


def set_up(
    scene, params, obs: Observations, stepper, checkpoint_every, triads: bool, triad_weight: float
) -> tuple[_Problem, dict, tuple]:
    """(the problem, θ0 at the scene's values, the data `(X̂, D̂ or None, ℓ², σ)`) of fitting `params`
    of `scene` to `obs`. The observed rods are concatenated along the point axis, so the loss and its
    weights are those of one rod with ΣMo_j points (and ΣM_j triads of the rods whose triads are
    compared); ℓ² is the mean squared distance of the observed points from their own rod's centroid."""
    dtype = scene.rods[0].X.dtype
    X = [jnp.asarray(x, dtype) for x in obs.X]
    Xo = jnp.concatenate(X, axis=1)
    Do = jnp.concatenate([jnp.asarray(obs.D[j], dtype) for j in obs.triad_rods], axis=1) if triads else None
    dev = [x - jnp.mean(x, axis=1, keepdims=True) for x in X]
    scale = jnp.mean(jnp.sum(jnp.concatenate(dev, axis=1) ** 2, -1))
    sigma = tuple(None if s is None else jnp.asarray(s, dtype) for s in obs.sigma)
    # The run saves every g steps, g the greatest common divisor of the observed step numbers.
    n = obs.n
    g = int(np.gcd.reduce(n[n > 0]))
    frames = tuple(int(k) for k in n // g)
    if frames == tuple(range(frames[-1] + 1)):
        frames = None  # evenly spaced from t = 0: every simulated frame, as it is
    problem = _Problem(
        params,
        float(n[-1] * obs.dt),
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
    )
    theta0 = {p: _to_theta(scene, p, jnp.asarray(get_parameter(scene, p), dtype)) for p in params}
    return problem, theta0, (Xo, Do, scale, sigma)


# The compiled evaluations of a problem at θ.
loss_at = eqx.filter_jit(lambda problem, scene, theta, data: problem.loss(scene, theta, data))
run_at = eqx.filter_jit(lambda problem, scene, theta: problem.observed_run(scene, theta))


@eqx.filter_jit
def jacobian(problem: _Problem, scene, theta, data):
    """(∂r/∂θ, a dict name → `(N, *shape)`; (r `(N,)`, J, the run at the observed frames)): forward
    mode, one tangent per fitted number; r is X̃ − X̂ flattened, then D − D̂ (with triads)."""

    def f(th):
        tr, rX, rD = problem.residuals(scene, th, data)
        r = rX.ravel() if rD is None else jnp.concatenate([rX.ravel(), rD.ravel()])
        return r, (r, problem.loss_of(rX, rD, data), tr)

    return jax.jacfwd(f, has_aux=True)(theta)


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
            stacklevel=4,  # at the caller of fit (fit → _result → here)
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
