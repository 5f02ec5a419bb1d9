"""Dry equilibrium: Newton's method on the energy of eq. (70) in (δX, δΩ) coordinates."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from .. import _checks
from ..loads.energy import energy
from ..rod.rod import Moduli, Rod
from ..rod.tangent import gradient_and_hessian, perturb, spin_symmetry, split, symmetry_generators

MAX_TURN = 0.25  # radians per iteration, per triad


class RelaxInfo(eqx.Module):
    """Outcome of `jaxrod.relax`: `steps` taken, final `residual` (see `relax`), `converged` flag and
    final `energy`."""

    steps: Int[Array, ""]
    residual: Float[Array, ""]
    converged: Bool[Array, ""]
    energy: Float[Array, ""]


def residual(rod: Rod, moduli: Moduli, g: Float[Array, " N"]) -> Float[Array, ""]:
    """Dimensionless equilibrium residual max(‖∂E/∂X‖∞ / b_max, ‖∂E/∂Ω‖∞ / (b_max Δs)).

    ∂E/∂X = f Δs is a difference of internal forces and ∂E/∂Ω = n Δs is of order Δs·F, so both ratios
    are strains: the residual is the size of the unbalanced load measured in strain units. Its
    round-off floor is ~1e-15 whatever the moduli.
    """
    gX, gO = split(rod, g)
    bmax = jnp.max(moduli.b)
    return jnp.maximum(jnp.max(jnp.abs(gX)) / bmax, jnp.max(jnp.abs(gO)) / (bmax * rod.ds))


def relax(
    rod: Rod,
    moduli: Moduli,
    *,
    tol: float = 1e-10,
    max_steps: int = 100,
    throw: bool = True,
    full_output: bool = False,
):
    """The discrete equilibrium of a rod without fluid: f = 0 and n = 0 in eqs. (84)–(85).

    Damped Newton (Levenberg–Marquardt) on E(X + δX, exp(δΩ×)D): each step solves
    (H + σ ZZᵀ + μ σ I) v = −g with the autodiff gradient g and Hessian H in (δX, δΩ) coordinates
    (`jaxrod.rod.tangent.gradient_and_hessian`), Z the orthonormalized rigid-body generators and, when it
    is a symmetry, the spin of the triads about D³ (this makes the solve non-singular without changing
    the step in the other directions), σ the mean Hessian
    diagonal and μ ≥ 0 adapted: a step is accepted when it lowers the energy (or, at round-off level,
    the residual), and μ shrinks; otherwise μ grows. Near the solution the iteration is Newton's,
    quadratically convergent, so it also converges to unstable symmetric equilibria (a twisted ring
    beyond Michell's threshold) when started on them. Triads stay orthonormal (exact rotations).
    Far from equilibrium each step is capped (no triad turns by more than 0.25 rad): eq. (68) gives
    K = 0 for neighbouring triads turned by π, spurious zero-energy states behind an energy barrier
    at π/2, and the cap with monotone energy keeps the iteration from jumping over that barrier.
    Resolve the rod so that |K|Δs ≪ 1.

    Jittable and vmappable (a `lax.while_loop`).

    **Arguments:**

    - `rod`, `moduli`: the starting configuration and the moduli.
    - `tol`: stop when the residual max(‖∂E/∂X‖∞ / b_max, ‖∂E/∂Ω‖∞ / (b_max Δs)) (dimensionless, in
      strain units; see `jaxrod.relax.residual`) is ≤ tol.
    - `max_steps`: maximum number of Newton iterations (accepted or rejected).
    - `throw`: raise (via `eqx.error_if`, also inside `jit`) if not converged.
    - `full_output`: also return a `RelaxInfo`.

    **Returns:** the relaxed `Rod`, or `(Rod, RelaxInfo)` if `full_output`.

    **Raises:** `RuntimeError`/`EquinoxRuntimeError` "relax did not converge ..." when `throw` and the
    residual is still above `tol` after `max_steps` iterations.
    """
    _checks.instance("relax", "rod", rod, Rod, "jaxrod.Rod")
    _checks.instance("relax", "moduli", moduli, Moduli, "jaxrod.Moduli")
    tol = _checks.real("relax", "tol", tol, positive=True)
    max_steps = _checks.integer("relax", "max_steps", max_steps, 1)
    throw = _checks.boolean("relax", "throw", throw)
    full_output = _checks.boolean("relax", "full_output", full_output)
    return _relax(rod, moduli, float(tol), int(max_steps), bool(throw), bool(full_output))


@eqx.filter_jit
def _relax(rod: Rod, moduli: Moduli, tol: float, max_steps: int, throw: bool, full_output: bool):
    dtype = rod.X.dtype
    N = rod.X.shape[-2] * 3 + rod.D.shape[-3] * 3
    eps = jnp.finfo(dtype).eps

    def analyse(r):
        g, H = gradient_and_hessian(r, moduli)
        return g, H, energy(r, moduli), residual(r, moduli, g)

    def cond(state):
        r, g, H, E, res, mu, k = state
        return (res > tol) & (k < max_steps)

    def body(state):
        r, g, H, E, res, mu, k = state
        Z, _ = symmetry_generators(r, spin=True)
        Q, _ = jnp.linalg.qr(Z[:6].T)
        # The spin about D³ is a symmetry only for a₁ = a₂, b₁ = b₂, κ₁ = κ₂ = 0 (a traced test, so
        # this also works under vmap over the moduli); when it is one it is regularized like the
        # rigid motions, so that round-off is not amplified along it by 1/μ.
        sp = Z[6] - Q @ (Q.T @ Z[6])
        nsp = jnp.linalg.norm(sp)
        # (For a straight rod the spin is the rigid rotation about the axis: nothing left to add.)
        indep = nsp > 1e-6 * jnp.linalg.norm(Z[6])
        sp = sp / jnp.where(indep, nsp, 1.0)
        w = (spin_symmetry(moduli) & indep).astype(dtype)
        sigma = jnp.mean(jnp.abs(jnp.diag(H)))
        A = H + sigma * (Q @ Q.T + w * jnp.outer(sp, sp)) + (mu * sigma) * jnp.eye(N, dtype=dtype)
        v = -jnp.linalg.solve(A, g)
        # Step cap: no triad turns by more than MAX_TURN in one iteration. With monotone energy this
        # keeps the iteration from jumping over the barrier at a relative rotation of π/2 between
        # neighbouring triads into the spurious zero-energy states of eq. (68) (neighbours turned by
        # π have K = 0). Newton steps near the solution are far smaller, so the cap does not slow the
        # final quadratic convergence.
        _, dO = split(r, v)
        big = jnp.max(jnp.linalg.norm(dO, axis=-1)) / MAX_TURN
        v = v / jnp.maximum(1.0, big)
        trial = perturb(r, v)
        g1, H1, E1, res1 = analyse(trial)
        floor = 1e3 * eps * jnp.abs(E) + jnp.finfo(dtype).tiny
        ok = jnp.isfinite(E1) & ((E1 < E) | ((E1 <= E + floor) & (res1 < res)))
        pick = lambda a, b: jax.tree.map(lambda x, y: jnp.where(ok, x, y), a, b)
        r, g, H, E, res = pick((trial, g1, H1, E1, res1), (r, g, H, E, res))
        mu = jnp.where(ok, mu * 0.25, jnp.maximum(mu * 8.0, 1e-6))
        return r, g, H, E, res, mu, k + 1

    g0, H0, E0, res0 = analyse(rod)
    mu0 = jnp.asarray(1e-9, dtype)
    state = (rod, g0, H0, E0, res0, mu0, jnp.asarray(0))
    r, g, H, E, res, mu, k = jax.lax.while_loop(cond, body, state)
    converged = res <= tol
    if throw:
        r = eqx.error_if(
            r,
            ~converged,
            "relax did not converge within max_steps (residual above tol). Try increasing max_steps, "
            "starting closer to equilibrium, or call with throw=False, full_output=True to inspect.",
        )
    if full_output:
        return r, RelaxInfo(steps=k, residual=res, converged=converged, energy=E)
    return r
