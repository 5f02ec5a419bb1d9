"""Dry equilibria by jaxrod.relax: convergence to the homework's Part 2 at second order in Δs, the
relaxed helix of an open rod with intrinsic curvature, failure reporting, and vmap."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import helix_problem
from scipy.stats import linregress

import jaxrod
from jaxrod import analytic

R, A, A3, B = 2.5, 0.3, 0.2, 54.0  # IBAMR ex4's moduli


def ring_observables(rod, moduli):
    F, _ = jaxrod.internal_loads(rod, moduli)
    R_eq = jnp.mean(jnp.linalg.norm(rod.X[:, :2], axis=1))
    tilt = jnp.mean(-jnp.arcsin(rod.D[:, 2, 2]))
    return float(R_eq), F, float(tilt)


@pytest.mark.parametrize("twist", [2, 5])
def test_relaxed_ring_converges_to_part2_at_second_order(twist):
    moduli = jaxrod.Moduli(a=(A, A, A3), b=B)
    exact = analytic.twisted_ring(R, A, A3, B, twist)
    ns = [25, 50, 100, 200]
    err_R, err_F, err_t = [], [], []
    for n in ns:
        rod, info = jaxrod.relax(jaxrod.ring(n, R, twist), moduli, full_output=True)
        assert bool(info.converged) and float(info.residual) <= 1e-10
        R_eq, F, tilt = ring_observables(rod, moduli)
        # f = 0 (eq. 84) makes the lab-frame force the same at every triad, and it lies along e_z.
        # Equilibrium to residual 1e-10 in strain units means |dF| <= 1e-10 b per link.
        Fz = float(jnp.mean(F[:, 2]))
        assert float(jnp.max(jnp.abs(F[:, 2] - Fz))) < 1e-9 * B
        assert float(jnp.max(jnp.abs(F[:, :2]))) < 1e-9 * B
        err_R.append(abs(R_eq - float(exact.R_eq)))
        err_F.append(abs(Fz - float(exact.F_axial)))
        err_t.append(abs(tilt - float(exact.tilt)))
    for errs in (err_R, err_F, err_t):
        order = -linregress(np.log(ns), np.log(errs)).slope
        assert 1.8 <= order <= 2.2, (errs, order)
    # The leading O(Δs²) error of R_eq is the chord-arc difference: unstretched chords of length Δs on
    # a circle of n points need R_eq (π/n)/sin(π/n) ≈ R_eq (1 + π²/(6n²)). It accounts for the error
    # to within 5% at n = 200 (the rest is O(Δs²)·(tilt, twist) and O(Δs⁴)).
    for n, e in zip(ns[-2:], err_R[-2:]):
        chord = np.pi**2 / (6 * n**2)
        assert abs(e / float(exact.R_eq) - chord) < 0.05 * chord


@pytest.mark.slow  # about 50 s (three resolutions of Newton relaxation); run with the slow studies
def test_open_rod_relaxes_to_its_helix():
    # A straight open rod with intrinsic curvatures (0, kappa, tau) relaxes to the zero-energy helix.
    L, moduli, chord = helix_problem()  # end-to-end distance of the continuum helix: chord
    ns, errs = [40, 80, 160], []
    for n in ns:
        rod, info = jaxrod.relax(jaxrod.straight(n, L), moduli, full_output=True, max_steps=200)
        assert bool(info.converged)
        # Zero-energy state: every strain equals its rest value (energy at round-off, squared).
        assert float(info.energy) < 1e-16
        assert float(jnp.max(jnp.abs(jaxrod.curvatures(rod) - moduli.kappa))) < 1e-8
        errs.append(abs(float(jnp.linalg.norm(rod.X[-1] - rod.X[0])) - chord))
    order = -linregress(np.log(ns), np.log(errs)).slope
    assert 1.8 <= order <= 2.2, (errs, order)


def test_relax_reports_failure():
    moduli = jaxrod.Moduli(a=1.0, b=100.0, kappa=(0.0, 1.0, 0.5))
    rod = jaxrod.straight(20, 6.0)
    out, info = jaxrod.relax(rod, moduli, max_steps=2, throw=False, full_output=True)
    assert not bool(info.converged) and int(info.steps) == 2 and float(info.residual) > 1e-10
    with pytest.raises(Exception, match="relax did not converge"):
        jaxrod.relax(rod, moduli, max_steps=2)
    with pytest.raises(ValueError, match="tol must be positive"):
        jaxrod.relax(rod, moduli, tol=0.0)
    with pytest.raises(ValueError, match="max_steps must be a positive integer"):
        jaxrod.relax(rod, moduli, max_steps=0)


def test_relax_keeps_triads_orthonormal_and_vmaps():
    rod = jaxrod.ring(30, R, 2, perturbation=(2, 0.05))
    bs = jnp.array([20.0, 54.0, 200.0])

    def one(b):
        return jaxrod.relax(rod, jaxrod.Moduli(a=jnp.array([A, A, A3]), b=b), tol=1e-13)

    batched = jax.jit(jax.vmap(one))(bs)
    for i, b in enumerate(bs):
        single = one(b)
        # Both are converged to a residual of 1e-13 (strain units), so they agree to ~1e-13 R/stiffness;
        # vmap changes only the reduction order inside the linear solves.
        np.testing.assert_allclose(batched.X[i], single.X, atol=1e-13)
        D = single.D
        assert float(jnp.max(jnp.abs(jnp.einsum("kij,klj->kil", D, D) - jnp.eye(3)))) < 1e-13
    # The perturbed ring relaxed back to a circle (twist 2 is below Michell's threshold, 2.6 turns).
    assert float(jnp.max(jnp.abs(batched.X[..., 2] - jnp.mean(batched.X[..., 2])))) < 1e-8
    eqx.tree_check(batched)
