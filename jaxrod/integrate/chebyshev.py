"""Runge–Kutta–Chebyshev (RKC) steps for stiff quasi-static scenes: the `RKC` stepper
(`simulate(method="rkc")` is its alias).

**Why.** In `Stokes` and `Dry` scenes the rod follows a gradient flow, (U, Ω) = −M ∂E with a symmetric
positive mobility M (for `Stokes` by the adjoint pair spread/interpolate of eq. 96 and the symmetric
Stokes solve), so the Jacobian J of the rates is similar to −M^½ H M^½: its stiff eigenvalues are real
and negative. The shear/stretch penalties b put them at |λ| ~ ρ ≈ 2/`stable_dt` (`jaxrod.timestep`),
while the physics (the Michell growth, σ ≈ 0.3) lives at |λ| ≲ 1. An explicit method is bound by
Δt ≤ 2/ρ; RKC methods are explicit too, but their s stages buy a stability interval [−β(s), 0] that
grows like s², so a step of any Δt costs s ~ √(ρΔt) rate evaluations instead of ρΔt/2.

**The scheme** (second order, damped; van der Houwen & Sommeijer, ZAMM 60:479, 1980; Verwer,
Hundsdorfer & Sommeijer, Numer. Math. 57:157, 1990; Sommeijer, Shampine & Verwer, J. Comput. Appl.
Math. 88:315, 1998). With T_j the Chebyshev polynomials, damping ε, w₀ = 1 + ε/s², w₁ = T_s′(w₀)/T_s″(w₀),
b_j = T_j″(w₀)/T_j′(w₀)² (b₀ = b₁ = b₂), a_j = 1 − b_j T_j(w₀):

    Y₀ = yⁿ,  Y₁ = Y₀ + μ̃₁ Δt F(Y₀),  μ̃₁ = b₁ w₁,
    Y_j = (1 − μ_j − ν_j) Y₀ + μ_j Y_{j−1} + ν_j Y_{j−2} + μ̃_j Δt F(Y_{j−1}) + γ̃_j Δt F(Y₀),  j = 2 … s,
    μ_j = 2 b_j w₀/b_{j−1},  ν_j = −b_j/b_{j−2},  μ̃_j = 2 b_j w₁/b_{j−1},  γ̃_j = −a_{j−1} μ̃_j,
    yⁿ⁺¹ = Y_s.

For y′ = λy one step multiplies y by R_s(z) = a_s + b_s T_s(w₀ + w₁z), z = λΔt, which is
1 + z + z²/2 + O(z³) (second order) and has |R_s| ≤ 1 on [−β(s), 0] with
β(s) ≈ (2/3)(s² − 1)(1 − 2ε/15) (0.65 s² for the default ε = 2/13).

**On the rod.** As in `jaxrod.integrate.adaptive`, each step writes Dⁱ = exp(θ×) Dⁱ(tⁿ) with θ(tⁿ) = 0 and
integrates (Ẋ, θ̇) = (U, dexp⁻¹_θ Ω) in that vector space, so the stages' linear combinations are
legitimate and the triads stay exactly orthonormal.

**Stages from a spectral-radius estimate.** ρ is not fixed: in the Michell ring it grew from 253 to
over 400 as buckled strands approached each other (measured with `spectral_radius`), which is what makes
explicit runs at the linear limit blow up after buckling. So every step refines ρ by one
finite-difference power iteration, v ← (F(y + εv̂) − F(y))/ε, warm-started from the previous step's
vector, and takes the smallest s with β(s) ≥ safety·ρΔt. The default safety 2 was measured: with 1.2 the
Michell ring (Stokes, n = 16) at Δt = 0.4 blew up after buckling, with 2 it ran to t = 100 with a
monotone energy at every Δt up to 3.2 (`scripts/bench_stiff.py`).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from ..scene.state import State
from .adaptive import rotation_rates
from .steppers import AbstractQuasiStaticStepper

DAMPING = 2.0 / 13.0
SAFETY = 2.0
MAX_STAGES = 400


def beta(s: int, damping: float = DAMPING) -> float:
    """The approximate stability boundary β(s) = (2/3)(s² − 1)(1 − 2ε/15) of the s-stage scheme."""
    return (2.0 / 3.0) * (s * s - 1) * (1.0 - 2.0 * damping / 15.0)


def coefficients(s: int, damping: float = DAMPING):
    """(w₀, w₁, a_s, b_s) of the s-stage scheme (module docstring), computed on the host in float64: one
    step of y′ = λy multiplies y by R_s(z) = a_s + b_s T_s(w₀ + w₁z). `chebyshev_step` runs the same
    recursions in the graph alongside its stages; this host copy is the reference for
    `stability_interval` and the tests."""
    if s < 2:
        raise ValueError(f"chebyshev: the number of stages must be ≥ 2; got {s}.")
    w0 = 1.0 + damping / s**2
    T, dT, ddT = [1.0, w0], [0.0, 1.0], [0.0, 0.0]
    for _ in range(2, s + 1):
        T.append(2 * w0 * T[-1] - T[-2])
        dT.append(2 * T[-2] + 2 * w0 * dT[-1] - dT[-2])
        ddT.append(4 * dT[-2] + 2 * w0 * ddT[-1] - ddT[-2])
    b_s = ddT[s] / dT[s] ** 2
    return w0, dT[s] / ddT[s], 1.0 - b_s * T[s], b_s


def stages_for(rho_dt, safety: float = SAFETY, damping: float = DAMPING):
    """The smallest s ≥ 2 with β(s) ≥ safety·ρΔt (works on traced values; an int32 array)."""
    x = 1.0 + 1.5 * safety * rho_dt / (1.0 - 2.0 * damping / 15.0)
    return jnp.maximum(jnp.ceil(jnp.sqrt(x)).astype(jnp.int32), 2)


def chebyshev_step(F, y0, dt, s, *, damping: float = DAMPING, F0=None):
    """One RKC step of y′ = F(y) for a pytree y, with `s` ≥ 2 stages: a Python int or a traced int32.
    The coefficients follow from the Chebyshev recursions run alongside the stages (no table), so a
    traced s runs a `fori_loop` of dynamic length, which evaluation and forward-mode AD support but
    reverse-mode AD does not. `F0` = F(y0) if already computed."""
    dtype = jax.tree.leaves(y0)[0].dtype
    s_f = jnp.asarray(s, dtype)
    w0 = 1 + damping / s_f**2

    def cheb(j, c):  # (T_{j−1}, T_{j−2}, T′_{j−1}, T′_{j−2}, T″_{j−1}, T″_{j−2}) → index j
        T1, T0, d1, d0, dd1, dd0 = c
        return 2 * w0 * T1 - T0, T1, 2 * T1 + 2 * w0 * d1 - d0, d1, 4 * d1 + 2 * w0 * dd1 - dd0, dd1

    one, zero = jnp.ones((), dtype), jnp.zeros((), dtype)
    start = (w0, one, one, zero, zero, zero)  # T₁, T₀, T₁′, T₀′, T₁″, T₀″
    Ts = jax.lax.fori_loop(2, s + 1, cheb, start)
    w1 = Ts[2] / Ts[4]  # T_s′(w₀)/T_s″(w₀)
    b2 = 1 / (4 * w0**2)  # T₂″/T₂′² with T₂′ = 4w₀, T₂″ = 4; b₀ = b₁ = b₂
    F0 = F(y0) if F0 is None else F0
    y1 = jax.tree.map(lambda y, f: y + b2 * w1 * dt * f, y0, F0)

    def stage(j, c):
        ym2, ym1, cs, b1, b0 = c  # Y_{j−2}, Y_{j−1}, the recursion state at j − 1, b_{j−1}, b_{j−2}
        a1 = 1 - b1 * cs[0]  # a_{j−1} = 1 − b_{j−1} T_{j−1}
        cs = cheb(j, cs)
        bj = cs[4] / cs[2] ** 2
        mu, nu, mut = 2 * bj * w0 / b1, -bj / b0, 2 * bj * w1 / b1
        gam = -a1 * mut
        Fj = F(ym1)
        yj = jax.tree.map(
            lambda a0, a, b, f, f0: (1 - mu - nu) * a0 + mu * a + nu * b + mut * dt * f + gam * dt * f0,
            y0,
            ym1,
            ym2,
            Fj,
            F0,
        )
        return ym1, yj, cs, bj, b1

    return jax.lax.fori_loop(2, s + 1, stage, (y0, y1, start, b2, b2))[1]


def _norm(v):
    return jnp.sqrt(sum(jnp.sum(x * x) for x in jax.tree.leaves(v)))


def _power(F, y0, F0, v):
    """One finite-difference power iteration: (F(y₀ + ε v̂) − F(y₀))/ε, v̂ = v/|v|."""
    dtype = y0[0].dtype
    eps = jnp.sqrt(jnp.finfo(dtype).eps) * (1 + jnp.sqrt(jnp.mean(y0[0] ** 2)))
    n = _norm(v)
    Fv = F(jax.tree.map(lambda a, b: a + (eps / n) * b, y0, v))
    return jax.tree.map(lambda a, b: (a - b) / eps, Fv, F0)


def initial_vector(state: State):
    """A deterministic start vector for the power iteration (every component excited)."""
    X = state.rod.X
    i = jnp.arange(X.size, dtype=X.dtype).reshape(X.shape)
    j = jnp.arange(state.rod.D.shape[0] * 3, dtype=X.dtype).reshape(state.rod.D.shape[:-1])
    return (jnp.cos(1.7 * i) + 0.3, jnp.sin(2.3 * j) + 0.3)


def spectral_radius(scene, state: State, iters: int = 30, v=None):
    """Estimate of ρ, the largest |eigenvalue| of the Jacobian of (U, dexp⁻¹_θ Ω) at `state`, by
    `iters` finite-difference power iterations (from `v` or `initial_vector`). For the midpoint method
    the stability limit is Δt = 2/ρ, which is what `jaxrod.stable_dt` estimates in closed form.

    **Returns:** `(rho, v)`, ρ a scalar array and v the last iterate (a warm start for later calls)."""
    _require_quasi_static(scene, "spectral_radius", state)
    F, _, y0 = rotation_rates(scene, state.rod)
    F0 = F(y0)
    v = initial_vector(state) if v is None else v
    v = jax.lax.fori_loop(0, iters, lambda i, v: _power(F, y0, F0, v), v)
    return _norm(v), v  # v = J v̂ for the previous unit iterate v̂, so |v| is the estimate


def rkc_step(
    scene,
    state: State,
    dt,
    v,
    *,
    safety: float = SAFETY,
    damping: float = DAMPING,
    max_stages: int = MAX_STAGES,
):
    """One RKC step Δt of a `Stokes` or `Dry` scene (module docstring): refines the spectral-radius
    estimate by one power iteration from `v`, picks s from it, and takes the s-stage step.

    **Arguments:** `scene`, `state` (its rod `(Mx, 3)`, `(M, 3, 3)`), `dt`, `v` the power-iteration
    vector (`initial_vector(state)` or the previous step's), `safety` (β(s) ≥ safety·ρΔt), `damping` ε,
    `max_stages` (a sanity bound: the step raises through `eqx.error_if` when it would need more).

    **Returns:** `(state, v, rho, s)`: the new state, the new power vector, the estimate ρ and the stage
    count used.
    """
    _require_quasi_static(scene, "rkc_step", state)
    F, rod_at, y0 = rotation_rates(scene, state.rod)
    F0 = F(y0)
    v = _power(F, y0, F0, v)
    rho = _norm(v)
    s = stages_for(rho * dt, safety, damping)
    s = eqx.error_if(
        s,
        s > max_stages,
        f"rkc: the step needs more than max_stages = {max_stages} stages (spectral radius × dt too large); "
        "reduce dt or raise max_stages.",
    )
    y = chebyshev_step(F, y0, dt, s, damping=damping, F0=F0)
    return State(rod_at(y), None), v, rho, s


def _require_quasi_static(scene, where, state=None):
    from .step import _check_scene_state

    if state is not None:
        _check_scene_state(where, scene, state)
    if not scene.fluid.quasi_static:
        raise ValueError(f"{where}: defined for Stokes and Dry scenes; got {type(scene.fluid).__name__}.")


class RKC(AbstractQuasiStaticStepper):
    """Runge–Kutta–Chebyshev steps of a `Stokes` or `Dry` scene (module docstring): second order, explicit,
    with as many stages per step as the stiffness needs, so Δt is not bound by `jaxrod.stable_dt`.

    **Arguments** (static settings):

    - `safety`: the stages satisfy β(s) ≥ safety·ρΔt (default 2, measured: module docstring);
    - `damping`: ε (default 2/13);
    - `max_stages`: a sanity bound; a step that would need more raises through `eqx.error_if`;
    - `stages`: `None` (default) picks s every step from the spectral-radius estimate ρ, refined by one
      power iteration per step from a vector carried from step to step; a fixed integer s ≥ 2 takes s
      stages every step with no estimate, which makes the step reverse-mode differentiable (`jaxrod.fit`;
      a traced stage count is not) — choose s with β(s) ≥ safety·ρΔt yourself (`spectral_radius`).
    """

    safety: float = eqx.field(static=True)
    damping: float = eqx.field(static=True)
    max_stages: int = eqx.field(static=True)
    stages: int | None = eqx.field(static=True)

    name: ClassVar[str] = "rkc"
    explicit: ClassVar[bool] = False

    def __init__(
        self,
        safety: float = SAFETY,
        damping: float = DAMPING,
        max_stages: int = MAX_STAGES,
        stages: int | None = None,
    ):
        self.safety = _checks.real("RKC", "safety", safety, positive=True)
        self.damping = _checks.real("RKC", "damping", damping, nonnegative=True)
        self.max_stages = _checks.integer("RKC", "max_stages", max_stages, 2)
        self.stages = None if stages is None else _checks.integer("RKC", "stages", stages, 2, self.max_stages)

    @property
    def differentiable(self) -> bool:
        """Reverse mode needs a fixed stage count (`stages`)."""
        return self.stages is not None

    def init(self, scene, state: State):
        """The power-iteration vector, warmed up on the initial state (20 rate evaluations); `None` with
        a fixed stage count."""
        if self.stages is not None:
            return None
        return spectral_radius(scene, state, iters=20)[1]

    def step(self, scene, state: State, dt, carry):
        if self.stages is None:
            new, v, _, _ = rkc_step(
                scene, state, dt, carry, safety=self.safety, damping=self.damping, max_stages=self.max_stages
            )
            return new, v
        F, rod_at, y0 = rotation_rates(scene, state.rod)
        y = chebyshev_step(F, y0, dt, self.stages, damping=self.damping)
        return State(rod_at(y), None), carry


def stability_interval(s: int, damping: float = DAMPING, points: int = 4001) -> float:
    """The measured stability boundary: the largest x with |R_s(z)| ≤ 1 on [−x, 0] (sampled), for
    comparison with `beta`."""
    w0, w1, a_s, b_s = coefficients(s, damping)
    z = np.linspace(0.0, -1.2 * beta(s, damping) - 2, points)
    R = a_s + b_s * np.polynomial.chebyshev.Chebyshev.basis(s)(w0 + w1 * z)
    bad = np.nonzero(np.abs(R) > 1 + 1e-12)[0]
    return float(-z[bad[0] - 1]) if bad.size else float(-z[-1])
