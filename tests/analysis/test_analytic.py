"""The homework solved in closed form (jaxrod.analytic): the formulas must satisfy the continuum
equations of the notes, checked here by differentiating the returned fields in s."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod import analytic

# float64 round-off on O(1) quantities after a handful of transcendental evaluations.
ROUNDOFF = 1e-12

CASES = [
    dict(radius=2.5, a=0.3, a3=0.2, b=54.0, twist=5, kappa3=0.0),  # IBAMR ex4
    dict(radius=1.0, a=1.0, a3=2.0, b=7.0, twist=-2, kappa3=0.3),
    dict(radius=1.7, a=0.5, a3=0.5, b=np.inf, twist=3, kappa3=0.0),  # Part 1 (constrained)
]


def d_ds(fn, s):
    return jax.jacfwd(fn)(s)


@pytest.mark.parametrize("case", CASES)
def test_fields_satisfy_equilibrium_and_kinematics(case):
    ring = analytic.twisted_ring(**case)
    a = jnp.array([case["a"], case["a"], case["a3"]])
    kappa = jnp.array([0.0, 0.0, case["kappa3"]])
    for s in np.linspace(0.0, 2 * np.pi * case["radius"], 7):
        s = jnp.asarray(s)
        D = ring.triad(s)
        # Orthonormal, right-handed triad.
        np.testing.assert_allclose(D @ D.T, np.eye(3), atol=ROUNDOFF)
        np.testing.assert_allclose(jnp.cross(D[0], D[1]), D[2], atol=ROUNDOFF)
        # eq. (19): dD^i/ds = K x D^i.
        dD = d_ds(ring.triad, s)
        np.testing.assert_allclose(dD, jnp.cross(ring.K_lab(s), D), atol=ROUNDOFF)
        # eq. (16)/(55) with n = 0: dN/ds + X' x F = 0.
        dN = d_ds(ring.N_lab, s)
        np.testing.assert_allclose(
            dN + jnp.cross(d_ds(ring.centerline, s), ring.F_lab(s)), 0.0, atol=ROUNDOFF
        )
        # eq. (33): K_i = dD^j/ds . D^k, (i, j, k) cyclic, from the derivative of the triad field (not
        # from K_lab); it matches the closed form K_triad.
        K = jnp.stack([dD[1] @ D[2], dD[2] @ D[0], dD[0] @ D[1]])
        np.testing.assert_allclose(K, ring.K_triad(s), atol=ROUNDOFF)
        # eq. (21) with intrinsic twist: the moment N_lab, obtained by integrating the balance eq. (55),
        # has triad components N . D^i = a_i (K_i - kappa_i) with the curvatures of eq. (33).
        np.testing.assert_allclose(D @ ring.N_lab(s), a * (K - kappa), atol=ROUNDOFF)
        if np.isfinite(case["b"]):
            # eq. (40)/(65): F = b (X' - D^3) for b1 = b2 = b3 = b, the force of the stretch and shear
            # strains of the returned centerline and triad fields ...
            strain_force = lambda s: case["b"] * (d_ds(ring.centerline, s) - ring.triad(s)[2])
            np.testing.assert_allclose(ring.F_lab(s), strain_force(s), atol=1e-10)
            # ... and eq. (15) with f = 0: that force is constant along the ring. Its s-derivative is
            # b (X'' - dD^3/ds) = b (cos(tilt)/R - R_eq/R^2) r, zero only if R_eq = R cos(tilt): this checks
            # R_eq against the equations (tolerance: b = 54 times the round-off of the derivatives).
            np.testing.assert_allclose(d_ds(strain_force, s), 0.0, atol=1e-10)
        else:
            # Constrained rod, eq. (18): X' = D^3.
            np.testing.assert_allclose(d_ds(ring.centerline, s), D[2], atol=ROUNDOFF)
    # Periodicity of the triads with the integer twist.
    L = 2 * np.pi * case["radius"]
    np.testing.assert_allclose(ring.triad(jnp.asarray(L)), ring.triad(jnp.asarray(0.0)), atol=1e-12)


def test_part1_closed_forms():
    R, a, a3, Tw = 1.7, 0.5, 0.8, 3
    ring = analytic.twisted_ring(R, a, a3, np.inf, Tw)
    assert float(ring.R_eq) == R and float(ring.tilt) == 0.0
    assert float(ring.F) == pytest.approx(a3 * Tw / R**2, rel=1e-15)
    s = jnp.asarray(0.37)
    psi = Tw * s / R
    np.testing.assert_allclose(ring.K_triad(s), [-np.sin(psi) / R, -np.cos(psi) / R, Tw / R], atol=ROUNDOFF)
    # The force points along the ring's axis e_z.
    np.testing.assert_allclose(ring.F_lab(s), [0, 0, a3 * Tw / R**2], atol=ROUNDOFF)


def test_part2_tends_to_part1_as_b_grows():
    R, a, a3, Tw = 2.5, 0.3, 0.2, 5
    p1 = analytic.twisted_ring(R, a, a3, np.inf, Tw)
    errs, tilts, shrink = [], [], []
    bs = [1e2, 1e3, 1e4, 1e5]
    for b in bs:
        p2 = analytic.twisted_ring(R, a, a3, b, Tw)
        errs.append(abs(float(p2.F - p1.F)))
        tilts.append(abs(float(p2.tilt)))
        shrink.append(float(R - p2.R_eq))
    # Behaviour as b -> inf (the notes ask for it). F(b) - F(inf) = O(1/b) (the a3 - a term of the
    # denominator); the tilt of D^3 out of the tangent plane is O(1/b) (eq. 65: the shear strain is F/b);
    # R - R_eq = O(1/b^2) (a tilted but unstretched D^3 shortens the projected centerline at second order
    # in the tilt). Slopes -1, -1, -2 in log-log, up to O(1/b) relative corrections: 0.01 at b >= 100.
    # (That the tilt and R_eq at finite b satisfy the equations is checked by eq. (15) above and by the
    # discrete equilibrium in test_closed_form_is_the_limit_of_discrete_equilibria.)
    for values, slope in ((errs, -1.0), (tilts, -1.0), (shrink, -2.0)):
        fitted = np.polyfit(np.log(bs), np.log(values), 1)[0]
        assert fitted == pytest.approx(slope, abs=0.01), (values, fitted)


@eqx.filter_jit
def max_loads(rod, moduli):
    """max |f| and max |n| of eqs. (84)-(85) (loads per unit length) of a rod with no fluid."""
    gX, tau = jaxrod.energy_gradient(rod, moduli)
    return jnp.max(jnp.linalg.norm(gX, axis=1)) / rod.ds, jnp.max(jnp.linalg.norm(tau, axis=1)) / rod.ds


@pytest.mark.parametrize("case", [c for c in CASES if np.isfinite(c["b"])])
def test_closed_form_is_the_limit_of_discrete_equilibria(case):
    """The closed form sampled on the discrete layout (`TwistedRing.rod`) is an equilibrium of the
    discrete energy (eq. 70 with intrinsic twist) up to O(Δs²): the loads of eqs. (84)–(85),
    f = −∂E/∂X/Δs and n = −τ/Δs, vanish at second order over n = 50, 100, 200 (fitted order in
    [1.8, 2.2]; measured f: 2.00, 2.00 and n: 1.94, 1.99 for the two cases; n = 25 is pre-asymptotic
    for 5 turns of twist). This checks the geometry of the closed form, R_eq and the tilt (F and N⁰
    follow from it by eqs. 65 and 21, checked above), against the equations rather than against their
    own definitions: in the second case (tilt −0.61 rad) setting R_eq = R or scaling the tilt by 0.9
    leaves O(1) loads at every n (measured order ≈ 0)."""
    ring = analytic.twisted_ring(**case)
    moduli = jaxrod.Moduli([case["a"], case["a"], case["a3"]], case["b"], [0.0, 0.0, case["kappa3"]])
    ns = [50, 100, 200]
    f, n = np.array([max_loads(ring.rod(m), moduli) for m in ns]).T
    for loads in (f, n):
        order = -np.polyfit(np.log(ns), np.log(loads), 1)[0]
        assert 1.8 <= order <= 2.2, (loads, order)


def test_michell_twist_and_errors():
    # The published criterion (Michell 1889; Zajac 1962): mode m of a closed inextensible ring with
    # a1 = a2 = a buckles at sqrt(m^2 - 1) a/a3 turns of excess twist. This pins the function to the
    # literature value; the check against the discrete equations (the relaxed ring's Hessian changing
    # sign there as n and b grow) is tests/statics/test_stability.py.
    assert analytic.michell_twist(0.3, 0.2) == pytest.approx(np.sqrt(3) * 1.5, rel=1e-15)
    assert analytic.michell_twist(1.0, 1.0, mode=3) == pytest.approx(np.sqrt(8), rel=1e-15)
    with pytest.raises(ValueError, match="mode must be an integer ≥ 2"):
        analytic.michell_twist(1.0, 1.0, mode=1)
    with pytest.raises(ValueError, match="twist must be an integer"):
        analytic.twisted_ring(1.0, 1.0, 1.0, 1.0, 0.5)
    with pytest.raises(ValueError, match="no circular equilibrium"):
        analytic.twisted_ring(1.0, 1.0, 1.0, 0.5, 10)
    with pytest.raises(ValueError, match="b must be positive"):
        analytic.twisted_ring(1.0, 1.0, 1.0, 0.0, 1)
