"""Rod, Moduli and the constructors: layout, validation, dtype, and the discrete curvatures (eq. 68)
of the constructed shapes."""

import jax.numpy as jnp
import numpy as np
import pytest
from jaxrod.analytic import helix_curvatures
from scipy.stats import linregress

import jaxrod

# float64 round-off of a few dozen flops on O(1) numbers.
ROUNDOFF = 1e-13


def orthonormality_defect(D):
    return float(jnp.max(jnp.abs(jnp.einsum("kij,klj->kil", D, D) - jnp.eye(3))))


@pytest.mark.parametrize("twist", [0, 1, 5, -3])
def test_ring_layout_and_frames(twist):
    n, R = 40, 2.5
    rod = jaxrod.ring(n, R, twist)
    assert rod.X.shape == (n, 3) and rod.D.shape == (n, 3, 3) and rod.closed
    assert orthonormality_defect(rod.D) < ROUNDOFF
    assert np.all(np.linalg.det(np.asarray(rod.D)) > 0)
    assert float(rod.ds) == pytest.approx(2 * np.pi * R / n, rel=1e-15)
    # Centerline points at theta = (k + 1/2) 2pi/n on the circle of radius R.
    th = 2 * np.pi * (np.arange(n) + 0.5) / n
    np.testing.assert_allclose(rod.X[:, 0], R * np.cos(th), atol=ROUNDOFF)
    # D3 is the tangent at the triads (theta_k = 2 pi k / n), counter-clockwise.
    thd = 2 * np.pi * np.arange(n) / n
    np.testing.assert_allclose(rod.D[:, 2, 0], -np.sin(thd), atol=ROUNDOFF)
    np.testing.assert_allclose(rod.D[:, 2, 1], np.cos(thd), atol=ROUNDOFF)
    # The triads are periodic: going once round, D1 turns `twist` times about D3. The total rotation
    # angle phi between neighbours obeys cos(phi) = (tr P - 1)/2 and |K| ds = sin(phi) exactly (eq. 68
    # is the axial part of P = D(k) D(k+1)^T); for a flat ring phi is the composition of the
    # 2 pi/n turn about e_z and the 2 pi twist/n spin about D3.
    K = jaxrod.curvatures(rod)
    a, b = 2 * np.pi / n, 2 * np.pi * twist / n
    # Composition of two rotations about perpendicular axes (e_z and t): cos(phi/2) = cos(a/2)cos(b/2).
    phi = 2 * np.arccos(np.cos(a / 2) * np.cos(b / 2))
    np.testing.assert_allclose(jnp.linalg.norm(K, axis=1) * rod.ds, np.sin(phi), atol=ROUNDOFF)


def test_untwisted_ring_curvature_is_exact():
    # For twist 0 neighbouring triads differ by a rotation of 2 pi/n about e_z, and e_z = -D2, so eq. (68)
    # gives K = (0, -sin(2 pi/n)/ds, 0) exactly.
    n, R = 17, 1.3
    rod = jaxrod.ring(n, R, 0)
    K = jaxrod.curvatures(rod)
    expect = np.zeros((n, 3))
    expect[:, 1] = -np.sin(2 * np.pi / n) / float(rod.ds)
    np.testing.assert_allclose(K, expect, atol=ROUNDOFF)


def test_ring_perturbation_follows_tangent():
    n, R, mode, amp = 64, 2.0, 2, 0.05
    rod = jaxrod.ring(n, R, 3, perturbation=(mode, amp))
    th = 2 * np.pi * (np.arange(n) + 0.5) / n
    np.testing.assert_allclose(rod.X[:, 2], amp * np.cos(mode * th), atol=ROUNDOFF)
    assert orthonormality_defect(rod.D) < ROUNDOFF
    # D3 is the unit tangent of the perturbed continuous curve at theta_k.
    thd = 2 * np.pi * np.arange(n) / n
    tan = np.stack([-R * np.sin(thd), R * np.cos(thd), -amp * mode * np.sin(mode * thd)], -1)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    np.testing.assert_allclose(rod.D[:, 2], tan, atol=ROUNDOFF)


def test_straight_rod_twist_and_zero_energy():
    n, L = 20, 3.0
    rod = jaxrod.straight(n, L)
    assert rod.X.shape == (n + 1, 3) and rod.D.shape == (n, 3, 3) and not rod.closed
    moduli = jaxrod.Moduli(a=(1.0, 2.0, 3.0), b=(4.0, 5.0, 6.0))
    # Unstressed: every strain is zero up to the round-off of j*ds differences (~1e-16), squared.
    assert float(jaxrod.energy(rod, moduli)) < 1e-28
    tw = 1.5
    rod = jaxrod.straight(n, L, twist=tw)
    # Neighbouring triads differ by a spin of 2 pi tw / n about e_z = D3: K = (0, 0, sin(.)/ds).
    K = jaxrod.curvatures(rod)
    np.testing.assert_allclose(K[:, 2], np.sin(2 * np.pi * tw / n) / (L / n), rtol=ROUNDOFF)
    np.testing.assert_allclose(K[:, :2], 0.0, atol=ROUNDOFF)
    assert K.shape == (n - 1, 3)


def test_helix_curvatures_converge_at_second_order():
    # The discrete curvature (68) of Frenet triads sampled on a helix approaches (0, kappa, tau).
    r, p, L = 1.0, 2.0, 12.0
    kap, tau = helix_curvatures(r, p)
    ns = [16, 32, 64, 128]
    errs = []
    for n in ns:
        rod = jaxrod.helix(n, r, p, L)
        assert orthonormality_defect(rod.D) < ROUNDOFF
        K = jaxrod.curvatures(rod)
        errs.append(float(jnp.max(jnp.abs(K - jnp.array([0.0, kap, tau])))))
    order = -linregress(np.log(ns), np.log(errs)).slope
    assert 1.8 <= order <= 2.2, (errs, order)


def test_rod_validation_messages():
    rod = jaxrod.ring(8, 1.0, 1)
    with pytest.raises(ValueError, match="needs 8 centerline points"):
        jaxrod.Rod(rod.X[:7], rod.D, rod.ds)
    with pytest.raises(ValueError, match=r"needs 9 centerline points"):
        jaxrod.Rod(rod.X, rod.D, rod.ds, closed=False)
    with pytest.raises(ValueError, match=r"D must have shape"):
        jaxrod.Rod(rod.X, rod.D[:, :2], rod.ds)
    with pytest.raises(ValueError, match="ds must be a positive"):
        jaxrod.Rod(rod.X, rod.D, -1.0)
    D = rod.D.at[5, 0].mul(1.0 + 1e-6)
    with pytest.raises(ValueError, match="triad at node 5 is not orthonormal"):
        jaxrod.Rod(rod.X, D, rod.ds)
    D = rod.D.at[3, 2].mul(-1.0)
    with pytest.raises(ValueError, match="triad at node 3 is left-handed"):
        jaxrod.Rod(rod.X, D, rod.ds)
    # A defect below the documented 1e-8 tolerance is accepted.
    jaxrod.Rod(rod.X, rod.D.at[5, 0].mul(1.0 + 1e-10), rod.ds)


def test_constructor_validation():
    with pytest.raises(ValueError, match="twist must be an integer"):
        jaxrod.ring(10, 1.0, 1.5)
    with pytest.raises(ValueError, match="n must be an integer ≥ 3"):
        jaxrod.ring(2, 1.0, 0)
    with pytest.raises(ValueError, match="radius must be positive"):
        jaxrod.ring(10, 0.0, 0)
    with pytest.raises(ValueError, match="perturbation mode"):
        jaxrod.ring(10, 1.0, 0, perturbation=(0.5, 0.1))
    with pytest.raises(ValueError, match="length must be positive"):
        jaxrod.straight(10, -1.0)


def test_moduli_validation_and_broadcast():
    m = jaxrod.Moduli(a=(0.3, 0.3, 0.2), b=54.0)
    np.testing.assert_array_equal(m.b, [54.0, 54.0, 54.0])
    np.testing.assert_array_equal(m.kappa, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"every component of a must be positive.*\(0, inf\)"):
        jaxrod.Moduli(a=(0.3, 0.0, 0.2), b=1.0)
    with pytest.raises(ValueError, match="every component of b must be positive"):
        jaxrod.Moduli(a=1.0, b=(1.0, -2.0, 1.0))
    with pytest.raises(ValueError, match="a must have 3 components"):
        jaxrod.Moduli(a=(1.0, 2.0), b=1.0)


def test_dtype_is_respected():
    rod = jaxrod.ring(12, 1.0, 2, dtype=jnp.float32)
    m = jaxrod.Moduli(a=jnp.ones(3, jnp.float32), b=jnp.full(3, 10.0, jnp.float32))
    assert rod.X.dtype == rod.D.dtype == rod.ds.dtype == jnp.float32
    assert jaxrod.energy(rod, m).dtype == jnp.float32
    f, n = jaxrod.rod_loads(rod, m)
    assert f.dtype == n.dtype == jnp.float32
