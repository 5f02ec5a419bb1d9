"""Moving, turning and copying rods (`Rod.translated`, `Rod.rotated`, `Rod.replace`) and the stress-free
helix (`helix(..., natural=True)`): rigid motions leave the strains and the energy (eq. 70) unchanged and
the triads right-handed and orthonormal; the natural helix is an exact equilibrium of the discrete energy
and its intrinsic curvatures converge to the continuum helix's (0, κ, τ) at second order."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.analysis.analytic import helix_curvatures
from jaxrod.rod.rotation import expmap

RING = jaxrod.ring(16, 1.0, 2, perturbation=((2, 0.1), (3, 0.05)))
OPEN = jaxrod.helix(12, 0.8, 2.0, 5.0)
MOD = jaxrod.Moduli([1.0, 1.5, 0.8], [20.0, 30.0, 40.0], [0.1, -0.2, 0.3])
THETA = np.array([0.4, -1.1, 0.7])


def _right_handed_orthonormal(D):
    D = np.asarray(D)
    gram = np.einsum("kij,klj->kil", D, D) - np.eye(3)
    return np.abs(gram).max(), np.linalg.det(D).min()


@pytest.mark.parametrize("rod", [RING, OPEN], ids=["closed", "open"])
def test_rigid_motions_keep_strains_and_energy(rod):
    """translated: X + v exactly, D untouched. rotated: a rotation vector and its matrix give the same
    rod; the centroid (or `about`) stays put; |X' − c| = |X − c| and the triads stay orthonormal and
    right-handed; the curvatures and shear strains, hence the energy, are unchanged. Tolerances: a
    rotation costs a few ulps per product, so 1e-13 on O(1) numbers; turning back by −θ returns the rod
    to 1e-14."""
    v = np.array([0.3, -2.0, 5.0])
    moved = rod.translated(v)
    np.testing.assert_array_equal(np.asarray(moved.X), np.asarray(rod.X) + v)
    assert moved.D is rod.D and moved.closed == rod.closed
    R = np.asarray(expmap(jnp.asarray(THETA)))
    turned = rod.rotated(THETA)
    by_matrix = rod.rotated(R)
    np.testing.assert_allclose(np.asarray(turned.X), np.asarray(by_matrix.X), atol=1e-14)
    c = np.asarray(rod.X).mean(0)
    np.testing.assert_allclose(np.asarray(turned.X).mean(0), c, atol=1e-14)
    np.testing.assert_allclose(
        np.linalg.norm(np.asarray(turned.X) - c, axis=1),
        np.linalg.norm(np.asarray(rod.X) - c, axis=1),
        atol=1e-13,
    )
    err, det = _right_handed_orthonormal(turned.D)
    assert err <= 1e-14 and det > 0
    # each director is turned: D'ⁱ = R Dⁱ
    np.testing.assert_allclose(
        np.asarray(turned.D), np.einsum("ab,kib->kia", R, np.asarray(rod.D)), atol=1e-14
    )
    K0, G0 = jaxrod.strains(rod)
    K1, G1 = jaxrod.strains(turned)
    np.testing.assert_allclose(np.asarray(K1), np.asarray(K0), atol=1e-13)
    np.testing.assert_allclose(np.asarray(G1), np.asarray(G0), atol=1e-13)
    E0 = float(jaxrod.energy(rod, MOD))
    assert E0 > 0.1 and abs(float(jaxrod.energy(turned.translated(v), MOD)) - E0) <= 1e-13 * E0
    back = turned.rotated(-THETA)
    np.testing.assert_allclose(np.asarray(back.X), np.asarray(rod.X), atol=1e-14)
    np.testing.assert_allclose(np.asarray(back.D), np.asarray(rod.D), atol=1e-14)
    p = np.array([1.0, 2.0, 3.0])
    about = rod.rotated(THETA, about=p)
    np.testing.assert_allclose(np.asarray(about.X) - p, (np.asarray(rod.X) - p) @ R.T, atol=1e-13)


def test_replace_changes_only_what_is_given():
    new = RING.replace(ds=1.01 * RING.ds)
    assert float(new.ds) == 1.01 * float(RING.ds)
    assert new.X is RING.X and new.D is RING.D and new.closed
    assert OPEN.replace().closed is False


@pytest.mark.parametrize("n", [16, 32, 64])
def test_natural_helix_is_an_exact_equilibrium(n):
    """With the returned κ in the moduli the helix has zero energy and zero forces and couples, to
    round-off (relative to b/Δs, the scale of one strained edge's force), for unequal moduli."""
    rod, kappa = jaxrod.helix(n, 1.0, 3.0, 10.4, natural=True)
    moduli = jaxrod.Moduli([1.0, 2.0, 3.0], [100.0, 200.0, 300.0], kappa)
    assert kappa.shape == (3,) and rod.X.shape == (n + 1, 3) and not rod.closed
    chords = np.linalg.norm(np.diff(np.asarray(rod.X), axis=0), axis=1)
    np.testing.assert_allclose(chords, float(rod.ds), rtol=1e-14)
    assert float(rod.length) == pytest.approx(10.4, rel=1e-14)
    r = np.hypot(np.asarray(rod.X)[:, 0], np.asarray(rod.X)[:, 1])
    np.testing.assert_allclose(r, 1.0, rtol=1e-14)  # on the helix of radius 1
    gX, tau = jaxrod.energy_gradient(rod, moduli)
    scale = 300.0 / float(rod.ds)
    assert float(jnp.abs(gX).max()) <= 1e-12 * scale and float(jnp.abs(tau).max()) <= 1e-12 * scale
    assert float(jaxrod.energy(rod, moduli)) <= 1e-24 * scale
    # the Frenet helix with the same κ is strained (its chords are not Δs, its triads not along them)
    frenet = jaxrod.helix(n, 1.0, 3.0, 10.4)
    assert float(jnp.abs(jaxrod.energy_gradient(frenet, moduli)[0]).max()) > 1e-6 * scale


def test_natural_kappa_converges_to_the_continuum_helix():
    """κ → (0, κ, τ) = `helix_curvatures(r, pitch)` with error ∝ Δs²: the ratio per halving of n is 4 to
    within 5 % (measured 4.04, 4.01)."""
    curvature, torsion = helix_curvatures(1.0, 3.0)
    want = np.array([0.0, curvature, torsion])
    err = [
        np.linalg.norm(np.asarray(jaxrod.helix(n, 1.0, 3.0, 10.4, natural=True)[1]) - want)
        for n in (16, 32, 64)
    ]
    assert 3.8 <= err[0] / err[1] <= 4.2 and 3.8 <= err[1] / err[2] <= 4.2, err
