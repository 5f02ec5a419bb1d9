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

- `"nearest"`: each observed point against the closest point of the simulated polyline (X̃_j the
  orthogonal projection of X̂_j on its nearest segment): the residual is the point's distance vector to
  the curve, whatever the point's place along it, so tracked points need not be material points, and
  their noise along the curve is no error (the covariance counts d − 1 of each point's d components as
  degrees of freedom). The default for `jaxrod.Observations` and with `initial=`;
- `"points"`: point j against the rod's point j (needs Mo = Mx; the only comparison of triads);
- `"arclength"`: the simulated centerline is resampled at the observed points' normalized arclength
  positions. For each observed frame σ_j = s_j / S, s_j the length along the observed polyline from
  its first point to point j and S its whole length (for a closed rod the polyline is closed, so
  σ ∈ [0, 1); for an open rod σ runs from 0 to 1); X̃_j is the point at arclength σ_j·S_sim along the
  simulated polyline X[0], X[1], … (closed for a closed rod), by linear interpolation (`resample`). This
  assumes that the observed points are ordered along the centerline and that the first one is the
  rod's first material point X[0] (for an open rod, the last one is X[-1]). σ is data (computed once);
  X̃ is differentiable in X.
- `None` (default): `"nearest"` for `jaxrod.Observations` and with `initial=`; otherwise `"points"`
  when Mo = Mx, else `"arclength"`.

**Observations as a microscope gives them** (`jaxrod.Observations`, `jaxrod.inverse.experiment`): the
points may be projected on the imaging plane (`project`: the residuals are then the 2-D differences
P x̃ − x̂, resampled by arclength along the projected polylines), in a lab frame (`frame="rigid"`: x̃ =
R X̃ + T with R = exp(θ×) and T fitted as `"frame.rotation"` and `"frame.translation"`, added to `params`
by themselves and started from the best rigid alignment of the first frame with the scene's rod; with
projected data T is the (2,) translation in the image plane, the depth along the optical axis being
invisible), and on a lab clock (t − t0 is the simulated time; t0 fixed, or fitted as `"t0"`: then the
run saves every step and the centerlines are interpolated linearly in time between the steps around
each t_i − t0, exact at the steps, so t0 need not be a whole number of steps).

**The initial state as unknowns** (`initial=jaxrod.InitialState(...)`): the initial rod is built from the
first observed frame (which is then the simulated t = 0 and is not compared) and fitted coefficients:
its centerline a smooth curve through the frame's points, lifted out of the imaging plane by a fitted
depth for projected data (`"initial.depth"`), its triads the parallel-transport frame turned by a twist
angle (`"initial.twist"`) so that a closed rod's linking number is Lk: given, fitted as a continuous
relaxation (`"initial.lk"`) or scanned over integers (`jaxrod.InitialState`). These names are added to
`params` and reported with the others. With `InitialState(segments=K)` (multiple shooting) the frames
after the first are cut into K segments, each simulated from a rod built from its own first frame with
its own coefficients, side by side.

**Robust loss.** `loss="huber"` replaces each observed point's |r_j|² by Huber's ρ(|r_j|) = |r_j|² for
|r_j| ≤ δ and 2δ|r_j| − δ² beyond (δ = `huber_scale`, length units): a tracking outlier then pulls the
fit linearly, not quadratically. Its gradient is 2JᵣᵀWΩr with Ω = min(1, δ/|r_j|), and the covariance
below is the M-estimator's sandwich with W → WΩ at the optimum and σ from the points within δ.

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

- an optax optimizer (default `optax.adam(0.05)`): the gradient is exact. For up to
  `jaxrod.inverse.problem.FORWARD_MAX` (8) fitted numbers it is ∂J/∂θ = 2JᵣᵀWr from the residuals'
  Jacobian by forward mode (P tangents), the same Jacobian that gives the uncertainties, so that the
  whole fit is one compiled program (`jaxrod.inverse.problem.forward_mode`); for more, reverse mode
  through the whole run, memory-bounded by `solve`'s checkpointing;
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

**Identifiability at the start.** For projected, lab-frame or initial-state fits, a fitted number on which
the observed points do not depend at all at the starting values (its Jacobian column zero to round-off:
e.g. a motion that stays in the imaging plane and a modulus of bending out of it, or a₃ of a rod whose
twist never bends it) is refused with a `ValueError` naming it and the reason. With an initial state of
unknown twist, a₃ and Lk may be determined only as their product, the twisting moment a₃τ (τ = 2π(Lk −
Wr)/L, the twist density): `fit` warns when |ρ(a₃, Lk)| ≥ 0.9 while Lk's standard error is ≥ ½ (the
neighbouring integers within 2σ), and reports the moment with its standard error
(`FitResult.initial`).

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
fitting e.g. (`a12`, `a3`, `mu`) with b fixed is fine. With several rods "every component" means every
rod's (a bare name covers all rods, `moduli[i].…` rod i); with energy terms their energy scales scale
too, so the set is degenerate only if it also fits every term's (`AbstractTerm.energy_scales`, the
parameters the term declares with `scaling=True`: `terms[k].stiffness` of a `Contact`, `Motor` or
point `Tether`, `rotational_stiffness` of a triad `Tether`, `force` of a `BodyForce`; a term that
declares none is taken not to scale). In a `NavierStokes` scene ρ(∂u/∂t + u·∇u) breaks the invariance
unless ρ is scaled too, so `NavierStokes` declares both μ and ρ: there `fit` refuses the set only when
it also fits `rho`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array, Float

from .. import _checks
from ..integrate.drivers import stepper_for
from ..integrate.steppers import AbstractStepper
from ..output.trajectory import Trajectory
from ..scene import Scene
from . import experiment as _experiment
from . import observations as _observations
from . import optimize as _optimize
from . import problem as _problem

# Names that the tests and older code import from here.
from .experiment import InitialState
from .observations import _observed as _observed
from .observations import arclength_positions as arclength_positions
from .observations import resample as resample
from .problem import _check_identifiable as _check_identifiable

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
    - `initial`: with `initial=` (`jaxrod.InitialState`), a dict: `"rod"` the fitted initial rod; for a
      closed rod `"lk"` its linking number, `"lk_mode"` how it was found (`"scan"`, `"fit"`: the
      continuous relaxation, `"given"`), `"lk_scan"` (a scan) candidate → loss after its short fit,
      `"writhe"` its Wr, `"mirrored"` (projected data with a fitted depth) whether the depth that fitted
      best is the mirror of the starting guess (the mirror image of the whole motion, with −Lk, fits the
      projection as well); with uncertainties and a fitted a₃, `"moment"` the twisting moment a₃τ,
      τ = 2π(Lk − Wr)/L, `"moment_stderr"`, `"correlation_a3_lk"` and `"lk_stderr"` (the standard
      error of Lk's continuous relaxation); with `segments` = K > 1, `"segment_writhe"` the K segments'
      starting writhes (`"rod"`, `"writhe"` and the moment are the first segment's). `None` otherwise.

    `correlation` (a property) is the `(P, P)` correlation matrix of `covariance`. `print(result)`
    (`summary`) shows the estimates with their standard errors, e.g. after 30 Adam steps of the
    16-node Dry ring from 50% off (`scripts/bench/bench_fit_first.py`; not converged, so σ is the
    misfit's):

        FitResult: 3 parameters, 30 iterations, loss 1.295e-04 -> 1.976e-06
          a12 = 0.283428 ± 0.00092
          a3 = 0.172459 ± 0.0012
          b = (37.4184 ± 1.4, 37.5142 ± 1.5, 62.5747 ± 0.36)
          noise σ = 8.02e-04
          correlations |ρ| ≥ 0.9: none
    """

    params: dict
    scene: Scene
    loss: Float[Array, " I"]
    history: dict
    trajectory: Trajectory
    stderr: dict | None = None
    covariance: Float[Array, "P P"] | None = None
    noise: Float[Array, "*two"] | None = None
    initial: dict | None = None

    @property
    def correlation(self) -> Float[Array, "P P"] | None:
        """The `(P, P)` correlation matrix Cov_ij / √(Cov_ii Cov_jj) of `covariance`."""
        if self.covariance is None:
            return None
        d = jnp.sqrt(jnp.diag(self.covariance))
        return self.covariance / (d[:, None] * d[None, :])

    def summary(self, threshold: float = 0.9) -> str:
        """The fit in words, one line each: the number of parameters and iterations and the loss from
        the first iterate to the last; `name = value ± stderr` per parameter (`value ± stderr` per
        component of a vector; `± inf` where the data do not determine it); the noise σ used; and the
        pairs of fitted numbers whose correlation |ρ| is at least `threshold`. Values to 6 significant
        digits, standard errors and correlations to 2."""
        loss = np.asarray(self.loss)
        names = list(self.params)
        lines = [
            f"FitResult: {len(names)} parameter{'s' if len(names) != 1 else ''}, {loss.size - 1} "
            f"iteration{'s' if loss.size != 2 else ''}, loss {loss[0]:.3e} -> {loss[-1]:.3e}"
        ]
        labels = []  # the flattened entries, in covariance order
        for n in names:
            v = np.asarray(self.params[n], np.float64)
            se = None if self.stderr is None else np.asarray(self.stderr[n], np.float64)
            show = lambda i: f"{v.flat[i]:.6g}" + ("" if se is None else f" ± {se.flat[i]:.2g}")
            text = show(0) if v.ndim == 0 else f"({', '.join(show(i) for i in range(v.size))})"
            lines.append(f"  {n} = {text}")
            labels += [n] if v.ndim == 0 else [f"{n}[{i}]" for i in range(v.size)]
        if self.stderr is None:
            lines.append("  (no standard errors: the fit ran with uncertainty=False)")
        if self.noise is not None:
            sig = np.atleast_1d(np.asarray(self.noise, np.float64))
            lines.append(
                f"  noise σ = {sig[0]:.2e}"
                if sig.size == 1
                else f"  noise σ_X = {sig[0]:.2e}, σ_D = {sig[1]:.2e}"
            )
        if self.covariance is not None and len(labels) > 1:
            rho = np.asarray(self.correlation, np.float64)
            pairs = [
                f"{labels[i]} ~ {labels[j]} {rho[i, j]:+.2f}"
                for i in range(len(labels))
                for j in range(i + 1, len(labels))
                if np.isfinite(rho[i, j]) and abs(rho[i, j]) >= threshold
            ]
            lines.append(f"  correlations |ρ| ≥ {threshold:g}: {', '.join(pairs) if pairs else 'none'}")
        info = self.initial or {}
        if "lk" in info:
            how = {"scan": "scanned", "fit": "fitted, continuous", "given": "given"}[info["lk_mode"]]
            text = f"  initial rod: Lk = {info['lk']:.6g} ({how}), Wr = {info['writhe']:.4g}"
            if "lk_scan" in info:
                ranked = sorted(info["lk_scan"].items(), key=lambda kv: kv[1])[:3]
                text += "; scan losses " + ", ".join(f"{k}: {v:.3e}" for k, v in ranked)
            lines.append(text)
        if "moment" in info:
            lines.append(
                f"  twisting moment a₃τ = {info['moment']:.6g} ± {info['moment_stderr']:.2g}, "
                f"ρ(a₃, Lk) = {info['correlation_a3_lk']:+.2f}"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def _repr_pretty_(self, p, cycle) -> None:  # IPython and notebooks show the summary
        p.text(self.summary())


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
    loss: str = "squares",
    huber_scale: float | None = None,
    initial: InitialState | None = None,
) -> FitResult:
    """Fit parameters of `scene` to an `observed` trajectory (see the module docstring for the loss,
    the resampling rule, the uncertainty formula and the identifiability rule).

    **Arguments:**

    - `scene`: the `jaxrod.Scene` whose initial rod and fixed parameters the simulation uses; its values
      of the fitted parameters are the starting guess.
    - `observed`: a `jaxrod.Observations` (tracked, possibly projected centerlines in a lab frame, e.g.
      from `jaxrod.io.load_observations` or `jaxrod.observe`), a `jaxrod.Trajectory` (e.g. from
      `jaxrod.simulate` or `jaxrod.load`), or a mapping with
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
    - `checkpoint_every`: the checkpoint segments of the run, as in `jaxrod.solve`: what bounds
      reverse mode's memory. Forward mode (a least-squares solver, or at most `FORWARD_MAX` fitted
      numbers) keeps no checkpoints: by default its run takes each saved frame's steps as one segment.
    - `progress`: tqdm progress bar.
    - `stepper`: the simulation's time stepper (default `jaxrod.Midpoint()`); it must be reverse-mode
      differentiable: `jaxrod.Midpoint()`, `jaxrod.Adaptive(...)` or `jaxrod.RKC()` for stiff
      quasi-static scenes, whose stage count `fit` fixes once from the stiffness of the initial state
      (`RKC.prepare`), so that dt may be as large as the observation spacing. An iterate whose
      stiffness the fixed stages cannot follow (RKC's guard) counts as J = +inf, like an unstable
      explicit step.
    - `match`: `"points"`, `"arclength"`, `"nearest"` or `None` (nearest for `Observations` and with
      `initial=`; else points when Mo = Mx, arclength otherwise): how the simulated centerline is
      compared with the observed points (module docstring).
    - `noise`: the standard deviation σ of each observed centerline coordinate (length units), for the
      covariance; with `triads=True` a pair (σ_X, σ_D), σ_D that of each triad entry. Default: estimated
      from the residuals at the optimum, σ² = RSS/(N − P). A frame at t = 0 compares the scene's initial
      rod, which no parameter moves: if that rod was built from the observed frame 0, leave the frame
      out of `observed` (its zero residuals would bias the estimate of σ low).
    - `uncertainty`: compute `stderr` and `covariance` (one forward-mode Jacobian, P tangents, at the
      fitted values); `False` skips it (those fields are then `None`).
    - `loss`: `"squares"` (default) or `"huber"` (robust to tracking outliers; module docstring).
    - `huber_scale`: the Huber scale δ (length units; needed with `loss="huber"`), e.g. 2–3 times the
      tracking noise.
    - `initial`: a `jaxrod.InitialState`: build the initial rod from the first observed frame and fit
      its unknown coefficients (depth, twist, linking number) with the parameters (module docstring).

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
    `ValueError` also, before anything is allocated, for a run that cannot fit in memory or takes more
    than `jaxrod.inverse.problem.MAX_STEPS` steps per iteration (observed times in another unit than the
    scene's), and for params that name one value twice (`('a12', 'a12')`, or overlapping names such as
    `('a', 'a1')`); `TypeError` for params that are not a name or a tuple of names;
    `FloatingPointError` if an iterate makes the simulation non-finite (a line search's trial points
    may: they count as J = +inf and the search shortens the step; a trust region rejects them).
    """
    s = _settings(
        scene,
        params,
        optimizer,
        steps,
        triads,
        triad_weight,
        checkpoint_every,
        progress,
        stepper,
        match,
        noise,
        uncertainty,
    )
    huber = _loss(loss, huber_scale)
    prep = _experiment.prepare(scene, observed, s.params, initial, huber)
    # Tracked points are not material points: for `Observations` and with an initial rod built from them,
    # each observed point is compared with the nearest point of the simulated centerline unless match
    # says otherwise (by arclength, a tracked point's noise along the curve would move the comparison
    # point too, and every point's by the first's: biased estimates and a wrong σ).
    tracked = initial is not None or isinstance(observed, _experiment.Observations)
    match = "nearest" if tracked and s.match is None else s.match
    if initial is not None and initial.segments > 1 and match != "nearest":
        raise ValueError(
            f"fit: InitialState(segments={initial.segments}) compares each segment's points with the nearest "
            f"points of its own simulated centerline; match must be 'nearest' (or None); got match={match!r}."
        )
    obs = _observations.observations(
        scene, prep.observed, dt, match, s.triads, dim=prep.dim, steps=prep.steps
    )
    stepper = _problem.check_stepper(scene, s.stepper, obs.dt)
    least_squares = _optimize.is_least_squares(optimizer)
    problem, theta0, data = _problem.set_up(
        scene,
        prep.params,
        obs,
        stepper,
        checkpoint_every,
        s.triads,
        s.triad_weight,
        least_squares,
        lab=prep.lab,
        start=prep.start,
        extra=prep.extra,
    )
    scan = None
    if initial is not None and initial.warmup:
        theta0 = _warm_up(problem, scene, theta0, data, optimizer, initial.warmup)
    if initial is not None and initial.lk == "scan" and "lk" in data[4]:
        theta0, data, scan = _scan_lk(problem, scene, theta0, data, optimizer, initial)
    if prep.lab.projection is not None or prep.lab.initial is not None or prep.lab.rigid:
        _check_start(problem, scene, theta0, data)
    path = _optimize.minimize(problem, scene, theta0, data, optimizer, s.steps, s.progress)
    result = _result(problem, scene, data, path, s.uncertainty, s.noise)
    if initial is not None:
        result = _initial_report(problem, scene, data, result, initial, scan, s.uncertainty, s.noise)
    return result


def _loss(loss, huber_scale) -> float | None:
    """The Huber scale δ of `loss="huber"` (`None` for least squares); `ValueError` naming the argument."""
    loss = _checks.choice("fit", "loss", loss, ("squares", "huber"))
    if loss == "squares":
        if huber_scale is not None:
            raise ValueError(
                "fit: huber_scale is the scale of loss='huber'; got huber_scale = "
                f"{_checks.show(huber_scale)} with loss='squares'."
            )
        return None
    if huber_scale is None:
        raise ValueError(
            "fit: loss='huber' needs huber_scale, the distance (length units) beyond which a point's "
            "residual counts linearly, e.g. 2–3 times the tracking noise; got None."
        )
    return float(_checks.real("fit", "huber_scale", huber_scale, positive=True))


def _a3_name(problem) -> str | None:
    """The fitted name that sets the first rod's twist modulus a₃ alone or with the others (`a3`, `a`,
    `moduli[0].a3`, ...), or `None`."""
    from .parameters import _component, _parse

    for n in problem.params:
        if n in _problem.EXPERIMENT:
            continue
        comp = _component(n)
        if comp is not None and comp[0] == "a" and (comp[1] is None or comp[1] == 2):
            if _parse(n).index in (None, 0):
                return n
    return None


# |ρ(a₃, Lk)| at or above this, with Lk's standard error at or above `LK_STDERR`: the two are reported
# as not separately identifiable (their product, the twisting moment, is what the centerlines
# determine). A strong correlation alone is not enough: through buckling the two stay correlated
# (ρ ≈ −0.99 on the 64-node ring of tests/validation/test_microscope_twist.py), but the writhe's
# change pins the integer Lk (its neighbours more than 2σ away), and with Lk an integer a₃ follows.
MOMENT_CORRELATION = 0.9
LK_STDERR = 0.5


def _initial_report(problem, scene, data, result, initial, scan, uncertainty, noise) -> FitResult:
    """`FitResult.initial` for a fit with an `InitialState`: the fitted initial rod, its linking number
    (and how it was found), its writhe; with uncertainties, the standard error of Lk's continuous
    relaxation at the result (for a scanned Lk a Jacobian with Lk as one more fitted number), its
    correlation with a₃ and the twisting moment a₃τ, τ = 2π(Lk − Wr)/L, with its standard error; a
    `RuntimeWarning` when a₃ and Lk are not separately identifiable."""
    import dataclasses
    import warnings

    from ..analysis.topology import writhe

    rod0 = result.scene.rods[0]
    info = {"rod": rod0}
    if not rod0.closed:
        return dataclasses.replace(result, initial=info)
    Wr = float(writhe(rod0.X))
    L = float(np.asarray(rod0.length))
    # θ at the result (the fitted values back in the fitted form: logarithms of the positive moduli).
    theta = {
        n: _problem.to_device(_problem._to_theta(scene, n, np.asarray(result.params[n])))
        for n in problem.params
    }
    if problem.segments() > 1:
        rods = _problem.initial_rods(problem, scene, theta, data)
        info["segment_writhe"] = [float(writhe(x)) for x in np.asarray(rods.X)]
    if "initial.lk" in problem.params:
        lk, mode = float(result.params["initial.lk"]), "fit"
    elif scan is not None:
        lk, mode = int(scan["lk"]), "scan"
        info["lk_scan"] = scan["candidates"]
        if "mirrored" in scan:
            info["mirrored"] = scan["mirrored"]
    else:
        lk, mode = float(np.asarray(data[4]["lk"])), "given"
    info.update(lk=lk, lk_mode=mode, writhe=Wr)
    if mode == "scan" and uncertainty:
        # The covariance with Lk's continuous relaxation as one more fitted number, at the chosen integer.
        relaxed = dataclasses.replace(initial, lk="fit")
        problem2 = dataclasses.replace(
            problem, params=problem.params + ("initial.lk",), lab=problem.lab._replace(initial=relaxed)
        )
        theta2 = dict(theta)
        theta2["initial.lk"] = _problem.to_device(np.asarray(float(lk), np.asarray(data[2]).dtype))
        jac, (r, _, _) = _problem.jacobian(problem2, scene, theta2, data)
        stderr, cov, sig = _problem.covariance(problem2, scene, theta2, r, jac, data, noise)
        params = dict(result.params)
        params["initial.lk"] = theta2["initial.lk"]
        result = dataclasses.replace(result, params=params, stderr=stderr, covariance=cov, noise=sig)
        problem = problem2
    a3 = _a3_name(problem)
    if result.covariance is not None and a3 is not None and "initial.lk" in problem.params:
        index, k = {}, 0
        for n in problem.params:
            index[n] = k
            k += int(np.prod(np.shape(result.params[n])))
        C = np.asarray(result.covariance, np.float64)
        i, j = index[a3], index["initial.lk"]
        a3v = float(np.asarray(result.params[a3]))
        tau = 2 * np.pi * (lk - Wr) / L
        g = np.array([tau, a3v * 2 * np.pi / L])
        sub = C[np.ix_([i, j], [i, j])]
        rho = float(sub[0, 1] / np.sqrt(sub[0, 0] * sub[1, 1])) if np.all(np.isfinite(sub)) else float("nan")
        info.update(
            moment=a3v * tau,
            moment_stderr=float(np.sqrt(max(g @ sub @ g, 0.0))) if np.all(np.isfinite(sub)) else float("inf"),
            correlation_a3_lk=rho,
        )
        lk_se = float(np.sqrt(sub[1, 1])) if np.isfinite(sub[1, 1]) else float("inf")
        info["lk_stderr"] = lk_se
        if not np.isfinite(rho) or (abs(rho) >= MOMENT_CORRELATION and lk_se >= LK_STDERR):
            warnings.warn(
                f"fit: {a3} and the initial twist (Lk) are not separately identifiable from these "
                f"centerlines (correlation ρ({a3}, Lk) = {rho:+.3f}, Lk ± {lk_se:.2g}): the centerline sees "
                "the twisting "
                f"moment a₃τ = {info['moment']:.4g} ± {info['moment_stderr']:.2g} (τ = 2π(Lk − Wr)/L the "
                "twist density), not a₃ and Lk apart. Observe the rod through buckling (writhe of order 1), "
                "or fix one of them.",
                RuntimeWarning,
                stacklevel=3,
            )
    return dataclasses.replace(result, initial=info)


def _warm_up(problem, scene, theta0, data, optimizer, steps: int) -> dict:
    """θ0 with the initial state's coefficients (`"initial.depth"`, `"initial.twist"`,
    `"initial.shape"`) fitted alone for `steps` iterations at the starting values of the rest
    (`InitialState(warmup=...)`)."""
    import dataclasses

    names = tuple(n for n in problem.params if n in _problem.SEGMENT_THETA)
    if not names:
        return theta0
    # θ0's other numbers are the scene's own values (`set_up`), so the scene as it is holds them; a
    # fitted Lk's relaxation is left out here (the rod at the integer Lk₀ nearest lk_start).
    sub = dataclasses.replace(problem, params=names)
    try:
        path = _optimize.minimize(sub, scene, {n: theta0[n] for n in names}, data, optimizer, steps, False)
    except FloatingPointError:
        return theta0
    return {**theta0, **path.theta}


def _final_loss(problem, scene, path, data) -> float:
    """The loss at a loop's last θ."""
    if path.last is not None:
        return float(path.last[0])
    if path.least_squares:
        return float(path.loss[-1])
    return float(_problem.loss_at(problem, scene, path.theta, data))


def _with_lk(data, lk):
    extra = dict(data[4])
    extra["lk"] = _problem.to_device(np.asarray(lk, np.asarray(extra["lk"]).dtype))
    return (*data[:4], extra)


def _scan_lk(problem, scene, theta0, data, optimizer, initial):
    """The linking-number scan of `InitialState(lk="scan")`: `scan_steps` iterations from θ0 at each
    candidate integer (the same compiled program: Lk is data), then θ and the data at the candidate of
    least loss, and the scan's record (candidate → loss). For projected data with a fitted depth each
    candidate is also tried from the mirrored depth: reflecting the whole motion through the imaging
    plane leaves its projection unchanged and reverses the twist's handedness, so the data pair a
    depth's sign with Lk's (a mirror image with −depth and −Lk fits as well), and a fit started on the
    wrong side of the saddle at zero depth would not cross it."""
    mirrors = (1.0, -1.0) if problem.lab.projection is not None and "initial.depth" in theta0 else (1.0,)
    losses, paths = {}, {}
    for c in initial.lk_candidates:
        for m in mirrors:
            d = _with_lk(data, c)
            start = dict(theta0)
            if m < 0:
                start["initial.depth"] = -theta0["initial.depth"]
            try:
                path = _optimize.minimize(problem, scene, start, d, optimizer, initial.scan_steps, False)
                value = _final_loss(problem, scene, path, d)
            except FloatingPointError:
                value, path = float("inf"), None
            losses[int(c), m < 0] = value
            if path is not None and np.isfinite(value):
                paths[int(c), m < 0] = path
    if not paths:
        raise FloatingPointError(
            f"fit: every candidate linking number {tuple(initial.lk_candidates)} made the simulation "
            "non-finite or unstable in the scan; reduce dt or start closer."
        )
    (lk, mirrored) = best = min(paths, key=lambda k: losses[k])
    record = {int(c): min(v for (k, _), v in losses.items() if k == int(c)) for c in initial.lk_candidates}
    info = {"candidates": record, "lk": lk}
    if len(mirrors) > 1:
        info["mirrored"] = bool(mirrored)
    return paths[best].theta, _with_lk(data, lk), info


# Relative column norm of the weighted Jacobian at the start below which a fitted number counts as one
# the data do not depend on: exact symmetries (a planar motion and an out-of-plane modulus, zero depth)
# give ~1e-16; a weak but real dependence is many orders above.
_START_RTOL = 1e-9


def _check_start(problem, scene, theta0, data) -> None:
    """`ValueError` naming the fitted numbers on which the observed points do not depend at all at the
    start (a zero column of the Jacobian there), with the likely reason: projected data of a motion in
    the imaging plane (out-of-plane bending, depth), a twist modulus of an untwisted rod, a lab frame
    whose motion along the optical axis is invisible."""
    jac, (r, J, _) = _problem.jacobian(problem, scene, theta0, data)
    N = int(np.asarray(r).size)
    cols, labels = [], []
    for n in problem.params:
        Jn = np.asarray(jac[n], np.float64).reshape(N, -1)
        for i in range(Jn.shape[1]):
            cols.append(np.linalg.norm(Jn[:, i]))
            labels.append(n if Jn.shape[1] == 1 else f"{n}[{i}]")
    cols = np.asarray(cols)
    if not np.all(np.isfinite(cols)):
        return  # an unstable start: minimize says so
    flat = [lab for lab, c in zip(labels, cols) if c <= _START_RTOL * cols.max()]
    if not flat:
        return
    why = []
    if problem.lab.projection is not None:
        why.append(
            "with projected data a motion that stays in the imaging plane shows nothing of bending out of "
            "that plane (a₁ or a₂) nor of the depth"
        )
    if _a3_name(problem) in flat:
        why.append(
            "a₃ acts only through the twist, which centerlines show only once it couples into bending (a "
            "rod without twist, or whose twist is unobserved and never bends it, does not determine a₃)"
        )
    raise ValueError(
        f"fit: the observed points do not depend on {', '.join(flat)} at the start (their Jacobian columns "
        f"are zero to round-off), so the data cannot determine {'it' if len(flat) == 1 else 'them'}: "
        + ("; ".join(why) + ". " if why else "")
        + "Leave them out of params (fixed at known values), or observe a motion that involves them."
    )


class _Settings(NamedTuple):
    params: tuple
    steps: int
    triads: bool
    triad_weight: float
    progress: bool
    stepper: AbstractStepper
    match: str | None
    noise: tuple | None
    uncertainty: bool


def _settings(
    scene,
    params,
    optimizer,
    steps,
    triads,
    triad_weight,
    checkpoint_every,
    progress,
    stepper,
    match,
    noise,
    uncertainty,
) -> _Settings:
    """`fit`'s arguments other than the observed data, checked (`ValueError`/`TypeError` naming them)."""
    params = _problem.check_params(scene, params)
    steps = _checks.integer("fit", "steps", steps, 0)
    triads = _checks.boolean("fit", "triads", triads)
    progress = _checks.boolean("fit", "progress", progress)
    uncertainty = _checks.boolean("fit", "uncertainty", uncertainty)
    triad_weight = _checks.real("fit", "triad_weight", triad_weight, nonnegative=True)
    if match is not None:
        match = _checks.choice("fit", "match", match, ("points", "arclength", "nearest"))
    noise = _observations.noise(noise, triads)
    _optimize.is_least_squares(optimizer)
    if checkpoint_every is not None:
        _checks.integer("fit", "checkpoint_every", checkpoint_every, 1)
    stepper = stepper_for("fit", stepper)
    return _Settings(params, steps, triads, float(triad_weight), progress, stepper, match, noise, uncertainty)


def _result(problem, scene, data, path, uncertainty: bool, noise) -> FitResult:
    """The `FitResult` at the loop's last θ: the Jacobian there (whose primal pass also gives the loss
    and the run) or, without uncertainties, the loss and the run alone; an optax loop's lists get their
    last entries here."""
    theta, losses, hist, state = path.theta, path.loss, path.history, path.state
    fitted = fitted_scene = None
    if path.last is not None:  # evaluated by the loop's own program
        final, fitted, r, jac, trajectory, fitted_scene = path.last
    elif uncertainty:
        jac, (r, final, trajectory) = _problem.jacobian(problem, scene, theta, data)
    else:
        final = losses[-1] if path.least_squares else _problem.loss_at(problem, scene, theta, data)
        # The Gauss–Newton family keeps the aux of its accepted point, here the run.
        trajectory = getattr(state, "aux", None) if path.least_squares else None
        if not isinstance(trajectory, Trajectory):
            trajectory = _problem.run_at(problem, scene, theta, data)
    fitted = problem.values(scene, theta) if fitted is None else fitted
    if not path.least_squares:
        if not np.isfinite(float(final)):
            raise FloatingPointError(
                f"fit: the simulation turned non-finite after the last iteration ({len(losses)}): reduce dt "
                "or the optimizer's step."
            )
        losses.append(final)
        for k in problem.params:
            hist[k].append(fitted[k])
    stderr = covariance = noise_used = None
    if uncertainty:
        stderr, covariance, noise_used = _problem.covariance(problem, scene, theta, r, jac, data, noise)
    # The lists stacked on the host (each jnp.stack of a new length would compile a program).
    stack = lambda xs: _problem.to_device(np.stack([np.asarray(x) for x in xs]))
    return FitResult(
        params=fitted,
        scene=problem.scene(scene, theta, data) if fitted_scene is None else fitted_scene,
        loss=stack(losses),
        history={k: stack(v) for k, v in hist.items()},
        trajectory=trajectory,
        stderr=stderr,
        covariance=covariance,
        noise=noise_used,
    )
