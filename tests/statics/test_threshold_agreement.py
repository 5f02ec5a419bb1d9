"""The growth-rate threshold of a twist sweep in Stokes flow equals the discrete linear-stability threshold
(issue 16).

Why they must agree. In Stokes flow the rod's velocities are linear in its loads, (U, W) = M·(F, N), with
F = −∂E/∂X and N = −∂E/∂Ω the loads of eq. (70) in the (δX, δΩ) coordinates of eq. (37) (`jaxrod.step`),
and the mobility M = S*L⁻¹S (spread, periodic Stokes solve, interpolate, with the couple terms of
eq. 98) symmetric positive semi-definite. Linearized about an equilibrium (`jaxrod.relax`), the dynamics
are the gradient flow δẋ = −M·H·δx of the same Hessian H that `jaxrod.stability` diagonalizes (checked
on this test's ring, by forward differentiation: M symmetric to 2e-16 relative, its eigenvalues ≥ 0 to
round-off, and the Jacobian of the rates of `jaxrod.step` equal to −M·H to 2e-14). Where M is definite,
M·H is similar to M^½·H·M^½, which is congruent to H, so the leading rate of −M·H changes sign exactly
where the lowest eigenvalue of H's restriction does (at the threshold H's null vectors, the critical pair
cos 2θ / sin 2θ, are null vectors of M·H). The explicit midpoint step keeps a zero rate at zero. So a
sweep of the excess twist started from relaxed equilibria must cross zero at `jaxrod.michell_threshold`
of the same ring, up to the errors of measuring the crossing, bounded below.

How the members start. Each starts at its relaxed circle perturbed along the critical (lowest) eigenpair
of H, oriented so that its out-of-plane displacement is ∝ cos 2θ. A bare out-of-plane bump
z = ε cos 2θ on the unrelaxed circle (what `scripts/validation/sweep_twist.py` did before) is not the
unstable mode: it also excites slowly decaying stable mode-2 modes, so over the fitting window the fitted
rate is that of a transient, not σ. Measured on the sweep's ring at its linear threshold, 2.639 turns, where
σ = 0: the fitted rate over t ∈ [4, 16] was −0.0096, and the local slope of log A₂ was still drifting, −0.0105
at t = 8, −0.0069 at 16, −0.0050 at 40 (the same from the relaxed circle: the unrelaxed start is not
the cause); with σ' ≈ 0.19 per turn that moved the zero crossing to 2.691 turns, 2% off. Along the
critical pair the transient's amplitude vanishes at the threshold itself, so it cannot shift the crossing.

CI size. The sweep's ring (48 nodes, R = 2.5, box L = 10 at n = 16) halved: 24 nodes, R = 1.25, L = 5,
n = 8, so Δs = 0.327, h = 0.625 and Δs/h are the sweep's, the grid 8 times smaller and the run 4 times
shorter (t1 = 4: the fit needs no e-folds, only a clean exponential). Twist 0 (all excess twist through
κ₃; `michell_threshold`'s default): at 24 nodes three turns of twist would put K₃Δs at 0.79 rad per link.
"""

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod import diagnostics, presets
from jaxrod.rod import tangent
from jaxrod.scene import centered

NODES, R, L, N, TWIST = 24, 1.25, 5.0, 8, 0
A, A3, B = 0.3, 0.2, 54.0  # ex4's moduli, as in the preset
AMP = 0.01  # largest out-of-plane displacement of the initial perturbation (the sweep's)
# Explicit midpoint step: the estimate of the largest stable Δt (`jaxrod.stable_dt`) is 0.0074 here.
DT, T1, EVERY = 0.005, 4.0, 20  # 800 steps, 41 frames; |σ|·T1 = 0.017-0.053 at the members
FRACTIONS = np.array([0.97, 0.99, 1.01, 1.03])  # members at ±1% and ±3% of the linear threshold


def critical_perturbation(rod, moduli, amplitude):
    """The relaxed `rod` perturbed along the lowest eigenpair of the reduced Hessian (`jaxrod.stability`),
    the member of the pair whose out-of-plane displacement is closest to cos 2θ (the projection of
    δz = cos 2θ onto the pair), scaled to a largest out-of-plane displacement `amplitude`. Also returns
    the lowest eigenvalue."""
    st = jaxrod.stability(rod, moduli, spin=True)
    theta = jnp.arctan2(rod.X[:, 1], rod.X[:, 0])  # the ring is centred at the origin
    p = jnp.zeros(tangent.n_dof(rod)).at[2 : 3 * NODES : 3].set(jnp.cos(2 * theta))
    V = st.modes[:2]  # the degenerate cos 2θ / sin 2θ pair
    v = V.T @ (V @ p)
    dz = tangent.split(rod, v)[0][:, 2]
    return tangent.perturb(rod, amplitude * v / jnp.max(jnp.abs(dz))), st.eigenvalues


@pytest.mark.slow  # a study: ~75 s on 2 cores of dynamic runs (the make test budget, issue 19)
def test_stokes_sweep_crosses_zero_at_the_linear_stability_threshold():
    t0 = time.perf_counter()
    # Two rounds of 8 eigenvalue scans: the final bracket is h = 0.016 turns wide, and with the lowest
    # eigenvalue's λ''/λ' ≈ 0.04 per turn (measured at the members) its interpolated root errs by at most
    # h²λ''/(8λ') ≈ 1e-6 turns, far below the tolerance.
    thr = jaxrod.michell_threshold(NODES, R, A, A3, B, twist=TWIST, rounds=2)
    assert thr.mode == 2
    excess = thr.excess_twist * FRACTIONS
    kappa3 = (TWIST - excess) / R

    cfg = presets.config(
        "michell", model="stokes", n=N, length=L, nodes=NODES, radius=R, twist=TWIST, amplitude=0.0
    )
    scene = presets.build(cfg)
    ring0 = jaxrod.ring(NODES, R, TWIST)
    rods, lowest = [], []
    for k3 in kappa3:
        m = eqx.tree_at(lambda mm: mm.kappa, scene.moduli, scene.moduli.kappa.at[2].set(k3))
        eq = jaxrod.relax(ring0, m)  # the calls of `michell_threshold`: compiled once
        rod, lam = critical_perturbation(eq, m, AMP)
        # The critical eigenvalue is a degenerate pair (the ring's discrete rotations); the eigh of a
        # matrix with entries O(b/Δs²) ≈ 500 resolves equal eigenvalues to ~1e-13·500.
        assert abs(float(lam[1] - lam[0])) < 1e-9
        rods.append(centered(rod, L))
        lowest.append(float(lam[0]))
    rods = jax.tree.map(lambda *x: jnp.stack(x), *rods)

    ens = jaxrod.ensemble(scene, {"kappa3": jnp.asarray(kappa3), "rod": rods}, T1, DT, save_every=EVERY)
    t = np.asarray(ens.t[0])
    B_, T_ = ens.X.shape[:2]
    amp = diagnostics.mode_series(ens.X.reshape((B_ * T_,) + ens.X.shape[2:]), (2,)).reshape(B_, T_)
    # σ from the last three quarters of the run: the first quarter lets the small transient excited by
    # the ±1-3% mismatch between H's critical pair and the eigenvectors of M·H die out.
    sigma = np.array([diagnostics.growth_rate(t, a, skip=0.25) for a in amp])

    # The theorem member by member: the amplitude grows exactly where H has a negative eigenvalue.
    assert np.array_equal(np.sign(sigma), -np.sign(lowest)), (sigma, lowest)
    i = int(np.flatnonzero((sigma[:-1] < 0) & (sigma[1:] >= 0))[0])
    assert FRACTIONS[i] < 1 < FRACTIONS[i + 1]
    x0, x1, s0, s1 = excess[i], excess[i + 1], sigma[i], sigma[i + 1]
    crossing = x0 - s0 * (x1 - x0) / (s1 - s0)
    rel = (crossing - thr.excess_twist) / thr.excess_twist

    # The error budget of the crossing (all well inside 0.5%):
    # - linear interpolation over a bracket h = x1 − x0 (2% of the threshold) errs by at most
    #   h²|σ''|/(8|σ'|); σ'' and σ' from the four members' divided differences. Asserted below 0.05%
    #   (measured 0.004%: σ is nearly linear in the excess twist, σ' ≈ 0.18 per turn, σ'' ≈ 0.06 per
    #   turn²).
    # - the finite perturbation: the buckling is nonlinear at relative order (m·AMP/R)² = 2.6e-4 and
    #   (subcritical) lowers the apparent threshold. Measured: −7.7e-4, −2.2e-4, −0.85e-4 at AMP = 0.02,
    #   0.01, 0.005, i.e. −3.7e-5 − 1.8·AMP²: quadratic in AMP, plus an AMP-independent −3.7e-5;
    # - transients: they vanish at the threshold (module docstring), so they tilt σ(excess) but do not
    #   move its zero to first order.
    d1 = np.diff(sigma) / np.diff(excess)
    d2 = 2 * np.diff(d1) / (excess[2:] - excess[:-2])
    interp_bound = (x1 - x0) ** 2 * np.max(np.abs(d2)) / (8 * abs(d1[i])) / thr.excess_twist
    print(
        f"sigma {sigma}, lowest eigenvalues {lowest}; crossing {crossing:.5f} vs linear stability "
        f"{thr.excess_twist:.5f}: {rel:+.2e} (interpolation bound {interp_bound:.1e}); "
        f"{time.perf_counter() - t0:.1f} s"
    )
    assert interp_bound < 5e-4, interp_bound
    # The tolerance: the budget above sums to < 1e-3 (measured −2.2e-4); 0.5% is the agreement issue 16
    # asks for, 4 times tighter than the old sweep's 2% gap. The old start (the bump z = AMP·cos 2θ on
    # the unrelaxed circle) fails here already at the sign check: all four σ came out negative
    # (−0.104 … −0.073), the fit at t ≤ 4 seeing only the bump's decaying transient.
    assert abs(rel) < 5e-3, (crossing, thr.excess_twist, rel)
