"""The homework solved in closed form (jaxrod.analytic): the formulas must satisfy the continuum
equations of the notes, checked here by differentiating the returned fields in s."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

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
        # eq. (15) with f = 0: the internal force is constant.
        np.testing.assert_allclose(d_ds(ring.F_lab, s), 0.0, atol=ROUNDOFF)
        # eq. (16)/(55) with n = 0: dN/ds + X' x F = 0.
        dN = d_ds(ring.N_lab, s)
        np.testing.assert_allclose(
            dN + jnp.cross(d_ds(ring.centerline, s), ring.F_lab(s)), 0.0, atol=ROUNDOFF
        )
        # eq. (21) with intrinsic twist: N_i = a_i (K_i - kappa_i), N = sum N_i D^i.
        np.testing.assert_allclose(ring.N_triad(s), a * (ring.K_triad(s) - kappa), atol=ROUNDOFF)
        np.testing.assert_allclose(ring.N_triad(s) @ D, ring.N_lab(s), atol=ROUNDOFF)
        if np.isfinite(case["b"]):
            # eq. (40)/(65): F = b (X' - D^3) for b1 = b2 = b3 = b.
            np.testing.assert_allclose(
                ring.F_lab(s), case["b"] * (d_ds(ring.centerline, s) - D[2]), atol=1e-10
            )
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
    errs = []
    bs = [1e2, 1e3, 1e4, 1e5]
    for b in bs:
        p2 = analytic.twisted_ring(R, a, a3, b, Tw)
        errs.append(abs(float(p2.F - p1.F)))
        # sin(tilt) = F/b and R_eq = R cos(tilt) -> R.
        assert float(p2.tilt) == pytest.approx(np.arcsin(float(p2.F) / b), rel=1e-14)
        assert float(R - p2.R_eq) == pytest.approx(R * (1 - np.cos(float(p2.tilt))), rel=1e-8)
    # F(b) - F(inf) = O(1/b): slope -1 in log-log, exactly for this rational formula up to O(1/b^2).
    slope = np.polyfit(np.log(bs), np.log(errs), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.01)


def test_michell_twist_and_errors():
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
