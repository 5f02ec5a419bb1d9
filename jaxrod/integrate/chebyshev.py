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
monotone energy at every Δt up to 3.2 (`scripts/bench/bench_stiff.py`).

**A fixed stage count, for gradients.** A stage count that changes from step to step is a loop of
traced length, which reverse-mode AD cannot follow. `jaxrod.solve` and `jaxrod.fit` therefore fix s for
the whole run from ρ₀ of the initial state (`RKC.prepare`, which `RKC.check` calls for them), keep
refining ρ by one power iteration per step (behind `lax.stop_gradient`: no derivative, nothing stored for
reverse mode), and compare each estimate with β(s) (the stiffness guard of `RKC`). The first step is
taken as geometrically growing substeps inside `RKC.step` (the start-up of `RKC`), which removes the
error of a stiff initial transient.
"""

from __future__ import annotations

import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from .. import _checks
from ..scene.state import State
from .adaptive import rotation_rates
from .steppers import FINE, MARGIN, UNSTABLE, AbstractQuasiStaticStepper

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


def chebyshev_step(F, y0, dt, s, *, damping: float = DAMPING, F0=None, bound: int | None = None):
    """One RKC step of y′ = F(y) for a pytree y, with `s` ≥ 2 stages: a Python int or a traced int32.
    The coefficients follow from the Chebyshev recursions run alongside the stages (no table). A traced
    s runs loops of dynamic length, which evaluation and forward-mode AD support but reverse-mode AD
    does not, unless a static `bound` ≥ s is given: then the loops have `bound` iterations and the
    stages past s are skipped (`lax.cond`), which reverse mode follows. `F0` = F(y0) if already
    computed."""
    return _chebyshev(F, y0, dt, s, damping, F0, bound)[0]


def _chebyshev(F, y0, dt, s, damping, F0=None, bound=None, v=None):
    """`chebyshev_step`, returning `(y, F(y0), Jv)`. Without `F0` the first stage's F(Y₀) is evaluated in
    the stage loop itself, so the step holds a single instance of F (half the compilation). With a power
    vector `v` (a pytree like F's values; needs `F0` None), the loop takes one iteration more after the
    stages, the finite-difference power iteration Jv = (F(ȳ₀ + ε v̂) − F(ȳ₀))/ε at ȳ₀ = y₀ behind
    `lax.stop_gradient`: F(Y₀), the stages and the power iteration then share the loop body
    and its single instance of the rates, instead of a second instance for the power iteration (issue
    31: compile time). Jv carries no derivative; it is `None` without `v`."""
    dtype = jax.tree.leaves(y0)[0].dtype
    s_f = jnp.asarray(s, dtype)
    w0 = 1 + damping / s_f**2

    def cheb(j, c):  # (T_{j−1}, T_{j−2}, T′_{j−1}, T′_{j−2}, T″_{j−1}, T″_{j−2}) → index j
        T1, T0, d1, d0, dd1, dd0 = c
        return 2 * w0 * T1 - T0, T1, 2 * T1 + 2 * w0 * d1 - d0, d1, 4 * d1 + 2 * w0 * dd1 - dd0, dd1

    one, zero = jnp.ones((), dtype), jnp.zeros((), dtype)
    start = (w0, one, one, zero, zero, zero)  # T₁, T₀, T₁′, T₀′, T₁″, T₀″
    if bound is None:
        Ts = jax.lax.fori_loop(2, s + 1, cheb, start)
    else:
        masked = lambda j, c: jax.tree.map(lambda a, b: jnp.where(j <= s, a, b), cheb(j, c), c)
        Ts = jax.lax.fori_loop(2, bound + 1, masked, start)
    w1 = Ts[2] / Ts[4]  # T_s′(w₀)/T_s″(w₀)
    b2 = 1 / (4 * w0**2)  # T₂″/T₂′² with T₂′ = 4w₀, T₂″ = 4; b₀ = b₁ = b₂
    fold = F0 is None
    powered = v is not None
    if powered:
        assert fold, "the power iteration in the loop needs F(Y₀) from the loop"
        sg = jax.lax.stop_gradient
        yn = sg(y0)
        eps = _eps(yn)

    def stage(j, c, Fj=None):
        ym2, ym1, cs, b1, b0, f0 = c[
            :6
        ]  # Y_{j−2}, Y_{j−1}, the recursion state at j − 1, b_{j−1}, b_{j−2}, F(Y₀)
        if Fj is None:
            Fj = F(ym1)
        a1 = 1 - b1 * cs[0]  # a_{j−1} = 1 − b_{j−1} T_{j−1}
        cs_j = cheb(j, cs)
        bj = cs_j[4] / cs_j[2] ** 2
        mu, nu, mut = 2 * bj * w0 / b1, -bj / b0, 2 * bj * w1 / b1
        gam = -a1 * mut
        if fold:  # stage 1 in the same loop: Y₁ = Y₀ + b₂w₁Δt F(Y₀), the recursion state stays at index 1
            first = j == 1
            f0 = jax.tree.map(lambda f, g: jnp.where(first, f, g), Fj, f0)
            mu, nu, gam = (jnp.where(first, zero, x) for x in (mu, nu, gam))
            mut = jnp.where(first, b2 * w1, mut)
            cs_j = tuple(jnp.where(first, x, y) for x, y in zip(cs, cs_j))
            bj = jnp.where(first, b2, bj)
        yj = jax.tree.map(
            lambda a0, a, b, f, g: (1 - mu - nu) * a0 + mu * a + nu * b + mut * dt * f + gam * dt * g,
            y0,
            ym1,
            ym2,
            Fj,
            f0,
        )
        return (ym1, yj, cs_j, bj, b1, f0, *c[6:])

    def staged_or_power(j, c):  # j ≤ s: stage j; j = s + 1: the power iteration at ȳ₀
        last = j == s + 1
        vc = c[6]
        probe = jax.tree.map(lambda a, b: a + (eps / _norm(vc)) * b, yn, vc)
        Fj = F(_select(last, probe, c[1]))
        after = stage(jnp.minimum(j, s), c, Fj)  # (at j = s + 1 the stage's values are not kept)
        Jv = sg(jax.tree.map(lambda a, b: (a - b) / eps, Fj, sg(c[5])))
        return (*_select(last, c[:6], after[:6]), _select(last, Jv, vc))

    body = staged_or_power if powered else stage
    extra = 1 if powered else 0
    if fold:
        c0, j0 = (y0, y0, start, b2, b2, jax.tree.map(jnp.zeros_like, y0)), 1
    else:
        y1 = jax.tree.map(lambda y, f: y + b2 * w1 * dt * f, y0, F0)
        c0, j0 = (y0, y1, start, b2, b2, F0), 2
    if powered:
        c0 = (*c0, v)
    if bound is None:
        out = jax.lax.fori_loop(j0, s + 1 + extra, body, c0)
    else:
        guarded = lambda j, c: jax.lax.cond(j <= s + extra, lambda c: body(j, c), lambda c: c, c)
        out = jax.lax.fori_loop(j0, bound + 1 + extra, guarded, c0)
    return out[1], out[5], (out[6] if powered else None)


def _estimated_step(F, y0, h_of, v, rho, warm, safety, damping, max_stages):
    """One RKC step of y′ = F(y) with the stage count from a refined spectral-radius estimate, as one
    loop whose body evaluates F once: iteration 0 F(Y₀); iterations 1 … `warm` power iterations that
    warm the vector `v` up (a run's first step: `RKC.init` leaves them to it); iteration `warm` + 1 the
    power iteration of the step, the step h = `h_of(ρ_w)` (ρ_w the estimate before it: |v| after a
    warm-up, else `rho`, the previous step's), the stage count s and Y₁; then the stages Y₂ … Y_s. The
    power iterations carry no derivative. A compiled step then holds a single instance of the rates
    instead of three, and `init` none (issue 28: compile time).

    **Returns:** `(y, v, rho, need, rho_w, h)`: Y_s, the new power vector, its estimate ρ, the stage
    count asked for (s = min(need, max_stages)), ρ_w and h.

    The loop works on y flattened into one vector (every rod's X and θ, and τ): one array per stage
    combination instead of one per leaf."""
    eps = _eps(jax.lax.stop_gradient(y0))
    y0, unravel = ravel_pytree(y0)  # v, F(y) and y have one structure
    v = ravel_pytree(v)[0]
    F_tree = F
    F = lambda y: ravel_pytree(F_tree(unravel(y)))[0]
    dtype = y0.dtype
    one, zero = jnp.ones((), dtype), jnp.zeros((), dtype)
    sg = jax.lax.stop_gradient
    yn = sg(y0)
    b2 = lambda w0: 1 / (4 * w0**2)  # T₂″/T₂′² with T₂′ = 4w₀, T₂″ = 4; b₀ = b₁ = b₂

    def cheb(w0):
        def rec(j, c):  # (T_{j−1}, T_{j−2}, T′_{j−1}, T′_{j−2}, T″_{j−1}, T″_{j−2}) → index j
            T1, T0, d1, d0, dd1, dd0 = c
            return 2 * w0 * T1 - T0, T1, 2 * T1 + 2 * w0 * d1 - d0, d1, 4 * d1 + 2 * w0 * dd1 - dd0, dd1

        return rec

    start = lambda w0: (w0, one, one, zero, zero, zero)  # T₁, T₀, T₁′, T₀′, T₁″, T₀″
    power = lambda c, Fj: sg(jax.tree.map(lambda a, b: (a - b) / eps, Fj, sg(c["f0"])))

    def evaluated(c, Fj):  # iteration 0: F(Y₀)
        return {**c, "j": c["j"] + 1, "f0": Fj}

    def warmed(c, Fj):  # iterations 1 … warm: the warm-up
        return {**c, "j": c["j"] + 1, "v": power(c, Fj)}

    def estimated(c, Fj):  # iteration warm + 1: the power iteration, h, the stage count, Y₁
        rho_w = jnp.where(warm > 0, _norm(c["v"]), rho)
        h = h_of(rho_w)
        v = power(c, Fj)
        rho_new = _norm(v)
        need = stages_for(rho_new * h, safety, damping)
        s = jnp.minimum(need, max_stages)
        w0 = 1 + damping / jnp.asarray(s, dtype) ** 2
        Ts = jax.lax.fori_loop(2, s + 1, cheb(w0), start(w0))
        w1 = Ts[2] / Ts[4]  # T_s′(w₀)/T_s″(w₀)
        y1 = jax.tree.map(lambda y, f: y + b2(w0) * w1 * h * f, y0, c["f0"])
        return {
            **c, "j": c["j"] + 1, "s": s, "need": need, "v": v, "rho": rho_new, "rho_w": rho_w, "h": h,
            "w0": w0, "w1": w1, "ym2": y0, "ym1": y1, "cs": start(w0), "b1": b2(w0), "b0": b2(w0),
        }  # fmt: skip

    def staged(c, Fj):  # iterations warm + j, j = 2 … s: Y_j from Y_{j−1}, Y_{j−2}
        j, h, w0, w1, cs, b1, b0 = c["j"] - warm, c["h"], c["w0"], c["w1"], c["cs"], c["b1"], c["b0"]
        a1 = 1 - b1 * cs[0]  # a_{j−1} = 1 − b_{j−1} T_{j−1}
        cs_j = cheb(w0)(j, cs)
        bj = cs_j[4] / cs_j[2] ** 2
        mu, nu, mut = 2 * bj * w0 / b1, -bj / b0, 2 * bj * w1 / b1
        gam = -a1 * mut
        yj = jax.tree.map(
            lambda a0, a, b, f, g: (1 - mu - nu) * a0 + mu * a + nu * b + mut * h * f + gam * h * g,
            y0, c["ym1"], c["ym2"], Fj, c["f0"],
        )  # fmt: skip
        return {**c, "j": c["j"] + 1, "ym2": c["ym1"], "ym1": yj, "cs": cs_j, "b1": bj, "b0": b1}

    def body(c):
        j = c["j"]
        probe = jax.tree.map(lambda a, b: a + (eps / _norm(c["v"])) * b, yn, c["v"])
        x = _select(j == 0, y0, _select(j <= warm + 1, probe, c["ym1"]))
        phase = jnp.where(j == 0, 0, jnp.where(j <= warm, 1, jnp.where(j == warm + 1, 2, 3)))
        return jax.lax.switch(phase, (evaluated, warmed, estimated, staged), c, F(x))

    i32 = jnp.int32
    w = jnp.ones((), dtype)
    c0 = {
        "j": jnp.zeros((), i32), "s": jnp.full((), 2, i32), "need": jnp.full((), 2, i32), "v": v,
        "rho": jnp.zeros((), dtype), "rho_w": jnp.zeros((), dtype), "h": jnp.zeros((), dtype), "w0": w,
        "w1": w, "ym2": y0, "ym1": y0, "cs": start(w), "b1": w, "b0": w,
        "f0": jax.tree.map(jnp.zeros_like, y0),
    }  # fmt: skip
    out = jax.lax.while_loop(lambda c: (c["j"] < warm + 2) | (c["j"] - warm <= c["s"]), body, c0)
    return unravel(out["ym1"]), unravel(out["v"]), out["rho"], out["need"], out["rho_w"], out["h"]


def _norm(v):
    return jnp.sqrt(sum(jnp.sum(x * x) for x in jax.tree.leaves(v)))


def _eps(y0):
    """The finite-difference step of the power iteration, √ε_mach (1 + rms X)."""
    X = jax.tree.leaves(y0[0])
    dtype = X[0].dtype
    return jnp.sqrt(jnp.finfo(dtype).eps) * (
        1 + jnp.sqrt(sum(jnp.sum(x**2) for x in X) / sum(x.size for x in X))
    )


def _select(first, a, b):
    """The pytree `a` where `first`, else `b` (leaf by leaf)."""
    return jax.tree.map(lambda x, y: jnp.where(first, x, y), a, b)


def initial_vector(state: State):
    """A deterministic start vector for the power iteration (every component of every rod excited; the
    time component of `rotation_rates` zero)."""
    rods = state.rods
    vX, vT, off = [], [], 0
    for r in rods:
        X = r.X
        i = jnp.arange(X.size, dtype=X.dtype).reshape(X.shape) + off
        j = jnp.arange(r.D.shape[0] * 3, dtype=X.dtype).reshape(r.D.shape[:-1]) + off
        vX.append(jnp.cos(1.7 * i) + 0.3)
        vT.append(jnp.sin(2.3 * j) + 0.3)
        off += X.size
    return (tuple(vX), tuple(vT), jnp.zeros((), rods[0].X.dtype))


def spectral_radius(scene, state: State, iters: int = 30, v=None):
    """Estimate of ρ, the largest |eigenvalue| of the Jacobian of (U, dexp⁻¹_θ Ω) at `state`, by
    `iters` finite-difference power iterations (from `v` or `initial_vector`). For the midpoint method
    the stability limit is Δt = 2/ρ, which is what `jaxrod.stable_dt` estimates in closed form.

    **Returns:** `(rho, v)`, ρ a scalar array and v the last iterate (a warm start for later calls)."""
    _require_quasi_static(scene, "spectral_radius", state)
    return _spectral_radius(scene, state, iters, v)


def _spectral_radius(scene, state: State, iters: int, v=None):
    """`spectral_radius` without the checks (the state of a run, in any form)."""
    F, _, y0 = rotation_rates(scene, state.rods, state.t)
    v = initial_vector(state) if v is None else v
    eps = _eps(y0)

    def it(i, c):  # one evaluation of F per iteration: F(y₀) first (i = 0), then the power iterations
        v, F0 = c
        first = i == 0
        Fx = F(_select(first, y0, jax.tree.map(lambda a, b: a + (eps / _norm(v)) * b, y0, v)))
        F0 = _select(first, Fx, F0)
        return _select(first, v, jax.tree.map(lambda a, b: (a - b) / eps, Fx, F0)), F0

    # A single instance of the rates in the program (one compiled copy instead of two: issue 28).
    v = jax.lax.fori_loop(0, iters + 1, it, (v, jax.tree.map(jnp.zeros_like, y0)))[0]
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
    """One RKC step Δt of a `Stokes` or `Dry` scene (module docstring): the step of
    `RKC(safety, damping, max_stages)` after its first (one code path): refines the spectral-radius
    estimate by one power iteration from `v`, picks s from it, and takes the s-stage step.

    **Arguments:** `scene`, `state` (its rod `(Mx, 3)`, `(M, 3, 3)`), `dt`, `v` the power-iteration
    vector (`initial_vector(state)` or the previous step's), `safety` (β(s) ≥ safety·ρΔt), `damping` ε,
    `max_stages` (a sanity bound: a step that would need more stages is taken with `max_stages` and its
    state made NaN, as in the stepper; the returned s then exceeds `max_stages`).

    **Returns:** `(state, v, rho, s)`: the new state, the new power vector, the estimate ρ (no
    derivative: the power iteration is a diagnostic) and the stage count the step needed.
    """
    _require_quasi_static(scene, "rkc_step", state)
    stepper = RKC(safety, damping, max_stages)
    carry = stepper._carry(v, jnp.zeros((), state.t.dtype), fresh=False)
    new, carry, _, need, _ = stepper._advance_estimated(scene, state, lambda rho_w: dt, carry)
    return new, carry.v, carry.rho, need


def _require_quasi_static(scene, where, state=None):
    from .step import _check_scene_state

    if state is not None:
        _check_scene_state(where, scene, state)
    if not scene.fluid.quasi_static:
        raise ValueError(f"{where}: defined for Stokes and Dry scenes; got {type(scene.fluid).__name__}.")


class _Carry(eqx.Module):
    """What `RKC` carries from step to step: the power-iteration vector `v` (a pytree like the rates),
    the latest spectral-radius estimate `rho`, the largest one so far, `rho_max`, and `rho_onset`
    (scalars), the largest stage count asked for, whether the next step is a run's first, and how many
    warm-up power iterations it takes first."""

    v: tuple
    rho: jax.Array
    rho_max: jax.Array
    rho_onset: jax.Array  # the estimate at the first step whose ρh exceeded β(s) (NaN: none did)
    need: jax.Array  # stages chosen per step: the largest count asked for (0 with fixed stages)
    fresh: jax.Array  # the next step is the first of a run from t = 0: the start-up substeps
    warm: jax.Array  # power iterations still to warm `v` up, taken by the next step (stages chosen per step)


def _frozen(tree):
    """`tree` with every array leaf behind `lax.stop_gradient`: the power iteration that tracks the
    stiffness is a diagnostic and carries no derivative (reverse mode stores nothing for it)."""
    return jax.tree.map(lambda x: jax.lax.stop_gradient(x) if eqx.is_array(x) else x, tree)


def _all_finite(tree):
    return jnp.all(jnp.asarray([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree)]))


def startup_fractions(k: int) -> tuple:
    """The substeps of the first step as fractions of Δt: 2⁻ᵏ, 2⁻ᵏ, 2⁻ᵏ⁺¹, …, ½ (k + 1 of them, summing
    to 1; none for k = 0)."""
    if k == 0:
        return (1.0,)
    return (2.0**-k,) + tuple(2.0 ** (j - k) for j in range(k))


def substep_stages(s: int, fraction: float) -> int:
    """The stage count of a substep of `fraction`·Δt when s stages suit Δt: the smallest sⱼ ≥ 2 with
    β(sⱼ) ≥ fraction·β(s) (β ∝ s² − 1), so the substep keeps the step's margin."""
    return max(2, math.ceil(math.sqrt((s * s - 1) * fraction + 1) - 1e-12))


class RKC(AbstractQuasiStaticStepper):
    """Runge–Kutta–Chebyshev steps of a `Stokes` or `Dry` scene (module docstring): second order, explicit,
    with as many stages per step as the stiffness needs, so Δt is not bound by `jaxrod.stable_dt`.

    **Arguments** (static settings):

    - `safety`: the stages satisfy β(s) ≥ safety·ρΔt (default 2, measured: module docstring);
    - `damping`: ε (default 2/13);
    - `max_stages`: a sanity bound; more stages are refused (`ValueError` when chosen on the host; when
      chosen in the step, the state of that step is made NaN, which stops the run there, and the driver
      raises `jaxrod.StabilityError` naming the stage count needed);
    - `stages`: the stage count. `None` (default): in `jaxrod.solve` and `jaxrod.fit` it is fixed for
      the whole run from the spectral radius ρ₀ of the concrete initial state (`check` with
      `differentiate=True`, which calls `prepare`), which makes the solve a static scan that reverse
      mode differentiates; in `jaxrod.simulate` and `jaxrod.ensemble` (and in a `solve` traced by the
      caller's `jit`/`vmap`/`grad`, where ρ₀ is not concrete) every step picks s from an estimate of ρ
      refined by one power iteration per step (forward only: a traced stage count). To differentiate a
      `solve` you trace yourself, build the stepper outside with `RKC().prepare(scene, dt)`. A fixed
      integer s ≥ 2: s stages every step;
    - `startup`: k, the number of halvings of the first step (**Start-up** below); `0`: no start-up.
      `None` (default): the smallest k with ρΔt/2ᵏ ≤ 1, with ρ = ρ₀ when `prepare` chooses the stages,
      ρ = β(s)/(safety·Δt) for given `stages` (what they were chosen for), and the first step's
      estimate when every step picks its stages.

    **The stiffness guard.** With a fixed s every step still refines ρ by one power iteration (one more
    rate evaluation per step; no derivative), and every step reports (its `info`) whether ρh exceeded
    β(s) (`UNSTABLE`: the stage count was unstable, and `solve` raises `jaxrod.StabilityError`), whether
    the state turned non-finite after the estimate had risen past the planned margin β(s)/safety (one
    power iteration per step lags a fast rise: `UNSTABLE` too), or whether ρh exceeded β(s)/√safety (more
    than half the margin, in ratio, used up: `MARGIN`, a `jaxrod.StabilityWarning`). The messages
    (`failure`) give ρ₀, the largest ρ and a stage count that would do.

    **Start-up.** An initial rod off the slow manifold (a shear or stretch strain that relaxes at rate
    ~ρ) is damped by the stability polynomial only by a factor |R_s| ≲ 1 per step instead of e^{−ρΔt},
    so at large ρΔt such a transient lingers for many steps: on the Stokes ring of `jaxrod.fit`'s
    documentation (ρΔt ≈ 127) the centerline error at t = 6 was 30% of the motion. The first step is
    therefore taken as k + 1 substeps Δt·(2⁻ᵏ, 2⁻ᵏ, 2⁻ᵏ⁺¹, …, ½), each with the stages that keep the
    margin (`substep_stages`); the smallest resolves the transient (ρΔt·2⁻ᵏ ≤ 1) and the error dropped
    to that of a rod started on the slow manifold (0.5% of the motion). It costs about 3.4 steps' stages,
    once: `step` takes it when its carry says the step is the first of a run from t = 0 (`init` sets
    that flag from the state's time), so a resumed run does not repeat it.
    """

    safety: float = eqx.field(static=True)
    damping: float = eqx.field(static=True)
    max_stages: int = eqx.field(static=True)
    stages: int | None = eqx.field(static=True)
    startup: int | None = eqx.field(static=True)

    name: ClassVar[str] = "rkc"

    def __init__(
        self,
        safety: float = SAFETY,
        damping: float = DAMPING,
        max_stages: int = MAX_STAGES,
        stages: int | None = None,
        startup: int | None = None,
    ):
        self.safety = _checks.real("RKC", "safety", safety, positive=True)
        self.damping = _checks.real("RKC", "damping", damping, nonnegative=True)
        self.max_stages = _checks.integer("RKC", "max_stages", max_stages, 2)
        self.stages = None if stages is None else _checks.integer("RKC", "stages", stages, 2, self.max_stages)
        self.startup = None if startup is None else _checks.integer("RKC", "startup", startup, 0, 60)

    @property
    def differentiable(self) -> bool:
        """Reverse mode needs a fixed stage count: `stages`, or one fixed by `check(...,
        differentiate=True)` (which `solve` and `fit` call on a concrete scene)."""
        return self.stages is not None

    @property
    def evaluations_per_step(self) -> float:
        """s + 1 with a fixed stage count (the stages and the power iteration); 2 otherwise (unknown)."""
        return 2.0 if self.stages is None else float(self.stages + 1)

    def check(self, scene, dt, where, *, check_dt="off", differentiate=False, noise=False) -> RKC:
        """The quasi-static check (no thermal noise: `noise` is refused); for a run to be differentiated
        (`differentiate`) of a concrete scene, the stepper with its stage count fixed (`prepare`), else
        itself."""
        super().check(scene, dt, where, noise=noise)
        if differentiate and self.stages is None and not _checks.is_traced(scene):
            return self.prepare(scene, dt)
        return self

    def prepare(self, scene, dt) -> RKC:
        """This stepper with the stage count and start-up fixed for a run of `scene` at `dt`, from the
        spectral radius ρ₀ of the concrete initial state (30 power iterations): s the smallest with
        β(s) ≥ safety·ρ₀Δt, k (unless given) the smallest with ρ₀Δt/2ᵏ ≤ 1. With `stages` given it
        returns itself, so a run inside `jax.grad` (traced, never prepared) and the same run on concrete
        values take the same steps. What `check(scene, dt, where, differentiate=True)` returns.

        **Raises:** `ValueError` if s would exceed `max_stages`."""
        if self.stages is not None:  # nothing left to choose (the start-up follows from the stages)
            return self
        from .step import initial_state

        rho = float(_rho0(scene, initial_state(scene)))
        s = int(stages_for(rho * float(dt), self.safety, self.damping))
        if s > self.max_stages:
            raise ValueError(
                f"RKC: a step dt = {float(dt):g} needs {s} stages (spectral radius {rho:.4g}, safety "
                f"{self.safety:g}), more than max_stages = {self.max_stages}; reduce dt or raise "
                "max_stages."
            )
        k = self.startup
        if k is None:
            k = _halvings(rho * float(dt))
        return RKC(self.safety, self.damping, self.max_stages, stages=s, startup=k)

    def _carry(self, v, rho, *, fresh, warm=0):
        nan = jnp.full((), jnp.nan, rho.dtype)
        i32 = lambda x: jnp.asarray(x, jnp.int32)
        return _Carry(v, rho, rho, nan, i32(0), jnp.asarray(fresh), i32(warm))

    def init(self, scene, state: State, dt):
        """The power-iteration vector, warmed up on the initial state (20 rate evaluations; 10 with a
        fixed stage count, where it only feeds the guard), its estimate, and the start-up flag: set
        when the state is at t = 0 (a run from the start, not a resumed one). With stages chosen per
        step the warm-up is left to the first step (`warm`), whose loop evaluates the rates anyway: the
        compiled `init` then holds no rates (issue 28: compile time); its estimate is NaN until then."""
        if self.stages is None:
            v = initial_vector(state)
            nan = jnp.full((), jnp.nan, state.t.dtype)
            return self._carry(v, nan, fresh=state.t == 0, warm=20)
        rho, v = _spectral_radius(_frozen(scene), _frozen(state), iters=10)
        return self._carry(v, rho, fresh=state.t == 0)

    def _advance_estimated(self, scene, state: State, h_of, carry: _Carry):
        """One RKC step with the stage count from the refined estimate (after the warm-up the carry asks
        for), of length `h_of(ρ_w)` (`_estimated_step`): `(state, carry, info, stages needed, ρ_w, h)`."""
        F, rods_at, y0 = rotation_rates(scene, state.rods, state.t)
        y, v, rho, need, rho_w, h = _estimated_step(
            F, y0, h_of, carry.v, carry.rho, carry.warm, self.safety, self.damping, self.max_stages
        )
        # More than max_stages: the step is taken with max_stages and its state poisoned (NaN), so the
        # run stops there and `failure` names the cause from `need` (no host callback in the compiled
        # step, which would keep it out of JAX's persistent compilation cache).
        s = jnp.minimum(need, self.max_stages)
        y = jax.tree.map(lambda x: jnp.where(need > self.max_stages, jnp.nan, x), y)
        info = jnp.where(need > self.max_stages, UNSTABLE, FINE).astype(jnp.int32)
        step_need = need.astype(jnp.int32)
        # β(s) of the stages taken (2/3)(s² − 1)(1 − 2ε/15): the first step beyond it is the onset.
        b = beta(jnp.asarray(s, rho.dtype), self.damping)
        onset = jnp.where(jnp.isnan(carry.rho_onset) & (rho * h > b), rho, carry.rho_onset)
        rho_max = jnp.fmax(jnp.fmax(carry.rho_max, rho_w), rho)
        new = _Carry(
            v, rho, rho_max, onset, jnp.maximum(carry.need, step_need), jnp.zeros((), bool),
            jnp.zeros((), jnp.int32),
        )  # fmt: skip
        return state.evolved(rods_at(y), None, state.t + h), new, info, step_need, (rho_w, h)

    def _advance(self, scene, state: State, h, s, carry: _Carry, bound=None):
        """One RKC step of length `h` with a fixed count of `s` stages (traced: at most the static
        `bound`) and one power iteration: `(state, carry, info, stages needed)`. F(Y₀) comes from the
        stage loop, the estimate after it. (Stages chosen per step: `_advance_estimated`.)"""
        F, rods_at, y0 = rotation_rates(scene, state.rods, state.t)
        need = carry.need
        # F(Y₀), the stages and the power iteration in one loop: one instance of the rates
        y, _, v = _chebyshev(F, y0, h, s, self.damping, None, bound, v=carry.v)
        rho = _norm(v)
        step_need = jnp.asarray(s, jnp.int32)
        # β(s) of the stages taken (2/3)(s² − 1)(1 − 2ε/15): the first step beyond it is the onset.
        b = beta(jnp.asarray(s, rho.dtype), self.damping)
        onset = jnp.where(jnp.isnan(carry.rho_onset) & (rho * h > b), rho, carry.rho_onset)
        rho_max = jnp.fmax(carry.rho_max, rho)
        # the guard of a fixed stage count
        x = rho_max * h
        lagged = ~_all_finite(y) & (x > b / self.safety)  # blew up past the planned margin
        info = jnp.where(
            (rho * h > b) | lagged, UNSTABLE, jnp.where(x > b / math.sqrt(self.safety), MARGIN, FINE)
        ).astype(jnp.int32)
        new = _Carry(v, rho, rho_max, onset, need, jnp.zeros((), bool), carry.warm)
        return state.evolved(rods_at(y), None, state.t + h), new, info, step_need

    def step(self, scene, state: State, dt, carry: _Carry):
        """One step Δt; the start-up substeps instead when the carry says it is a run's first."""
        if self.stages is None:  # one loop of substeps: a regular step is the loop's single substep
            return self._start(scene, state, dt, carry)
        regular = lambda st, c: self._advance(scene, st, dt, self.stages, c)[:3]
        if self._halvings_fixed() == 0:
            return regular(state, carry)
        return jax.lax.cond(carry.fresh, lambda st, c: self._start(scene, st, dt, c), regular, state, carry)

    def _halvings_fixed(self) -> int:
        """k for a fixed stage count: `startup`, or what the stages were chosen for."""
        if self.startup is not None:
            return self.startup
        return _halvings(beta(self.stages, self.damping) / self.safety)

    def _start(self, scene, state: State, dt, carry):
        """The first step of a run, as the start-up substeps (class docstring)."""
        if self.stages is not None:
            fr = startup_fractions(self._halvings_fixed())
            ss = [substep_stages(self.stages, f) for f in fr]
            dtype = state.t.dtype
            xs = (jnp.asarray(fr, dtype), jnp.asarray(ss, jnp.int32))

            def sub(c, x):  # one compiled body for every substep: its stages are bounded by the largest
                new, v, info, _ = self._advance(scene, c[0], x[0] * dt, x[1], c[1], bound=max(ss))
                return (new, v, jnp.maximum(c[2], info)), None

            return jax.lax.scan(sub, (state, carry, jnp.zeros((), jnp.int32)), xs)[0]
        # A traced stage count: k from the warmed-up estimate ρ_w (known once the first substep has
        # warmed the power vector up), the substeps in a loop of traced length; k = 0 (one substep of
        # Δt) for every step but a run's first, so that the start-up and the regular step are one
        # compiled body (issue 28: compile time).
        dtype = state.t.dtype

        def halvings(rho_w):
            if self.startup is not None:
                k = jnp.asarray(self.startup, jnp.int32)
            else:
                k = jnp.ceil(jnp.log2(jnp.maximum(rho_w * dt, 1.0)) - 1e-9).astype(jnp.int32)
            return jnp.where(carry.fresh, k, 0)

        def sub(c):
            st, cr, info, j, k, h0 = c
            first = j == 0
            h_of = lambda rho_w: jnp.where(
                first, dt * jnp.exp2(-halvings(rho_w).astype(dtype)), h0 * jnp.exp2((j - 1).astype(dtype))
            )
            new, cr, inf, _, (rho_w, h) = self._advance_estimated(scene, st, h_of, cr)
            k, h0 = jnp.where(first, halvings(rho_w), k), jnp.where(first, h, h0)
            return new, cr, jnp.maximum(info, inf), j + 1, k, h0

        i32 = lambda x: jnp.asarray(x, jnp.int32)
        c0 = (state, carry, i32(0), i32(0), i32(0), jnp.zeros((), dtype))
        return jax.lax.while_loop(lambda c: c[3] <= c[4], sub, c0)[:3]

    def failure(self, code: int, carry, dt: float, where: str) -> str:
        """The stiffness guard's message (class docstring), on the host, from the final `carry` of a run
        (batched over ensemble members: the largest estimate counts). With stages chosen per step: a
        step needed more than `max_stages` (its state was made NaN to stop the run there)."""
        if self.stages is None:
            need = int(np.max(np.asarray(carry.need)))
            rho = float(np.nanmax(np.asarray(carry.rho_max)))
            return (
                f"{where}: RKC: a step needed {need} stages, more than max_stages = {self.max_stages} "
                f"(the spectral radius reached {rho:.4g}, dt = {float(dt):g}); the run stopped there. "
                "Reduce dt or raise max_stages."
            )
        onset = np.asarray(carry.rho_onset, np.float64).ravel()
        onset = onset[np.isfinite(onset)]
        rho = float(np.min(onset)) if onset.size else float(np.nanmax(np.asarray(carry.rho_max)))
        s, b = self.stages, beta(self.stages, self.damping)
        x = rho * float(dt)
        need = int(stages_for(x, self.safety, self.damping)) if np.isfinite(x) else self.max_stages + 1
        redo = f"jaxrod.RKC(stages={need})" if need <= self.max_stages else "a smaller dt"
        what = (
            f"{where}: the stiffness rose during the run: the spectral radius reached {rho:.4g}, and "
            f"ρΔt = {x:.4g} against the stability interval β({s}) = {b:.4g} of the fixed {s} stages"
        )
        if code == MARGIN:
            return (
                f"{what}: stable, with less than √safety of margin left. {redo} keeps the margin "
                f"safety = {self.safety:g}."
            )
        then = (
            ", so the steps were unstable from there on"
            if onset.size
            else ", beyond the margin the stages were chosen with, and the run then turned non-finite (the "
            "estimate, one power iteration per step, lags a fast rise): the steps were unstable"
        )
        return (
            f"{what}{then}. Rerun with {redo} (safety {self.safety:g})"
            f"{' or a smaller dt' if need <= self.max_stages else ''}."
        )


def _halvings(rho_dt: float) -> int:
    """The smallest k ≥ 0 with ρΔt/2ᵏ ≤ 1."""
    return 0 if not rho_dt > 1 else int(math.ceil(math.log2(rho_dt) - 1e-9))


@eqx.filter_jit
def _rho0(scene, state):
    return _spectral_radius(scene, state, iters=30)[0]


def stability_interval(s: int, damping: float = DAMPING, points: int = 4001) -> float:
    """The measured stability boundary: the largest x with |R_s(z)| ≤ 1 on [−x, 0] (sampled), for
    comparison with `beta`."""
    w0, w1, a_s, b_s = coefficients(s, damping)
    z = np.linspace(0.0, -1.2 * beta(s, damping) - 2, points)
    R = a_s + b_s * np.polynomial.chebyshev.Chebyshev.basis(s)(w0 + w1 * z)
    bad = np.nonzero(np.abs(R) > 1 + 1e-12)[0]
    return float(-z[bad[0] - 1]) if bad.size else float(-z[-1])
