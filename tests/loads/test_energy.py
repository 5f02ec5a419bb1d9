"""The energy of eq. (70) as a function of the moduli: array leaves that jax.grad and jax.vmap act on."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod._reference.problems import random_moduli, random_rod

# Identities between sums of the same O(1) terms: float64 round-off.
RTOL = 1e-12


def test_energy_derivatives_with_respect_to_moduli():
    # E is linear in a and b: dE/da_i = ½ Σ (K_i − κ_i)² Δs and dE/db_i = ½ Σ (Γ_i − δ3i)² Δs, and
    # dE/dκ_i = −a_i Σ (K_i − κ_i) Δs, exactly (eq. 70 with intrinsic curvature).
    k1, k2 = jax.random.split(jax.random.PRNGKey(3))
    for closed in (True, False):
        rod = random_rod(k1, 24, closed=closed)
        mod = random_moduli(k2, kappa=True)
        g = jax.grad(jaxrod.energy, argnums=1)(rod, mod)
        K, G = jaxrod.strains(rod)
        ds = rod.ds
        e3 = jnp.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(g.a, 0.5 * jnp.sum((K - mod.kappa) ** 2, 0) * ds, rtol=RTOL)
        np.testing.assert_allclose(g.b, 0.5 * jnp.sum((G - e3) ** 2, 0) * ds, rtol=RTOL)
        np.testing.assert_allclose(g.kappa, -mod.a * jnp.sum(K - mod.kappa, 0) * ds, rtol=RTOL)
        # E = a·dE/da + b·dE/db (homogeneous of degree 1 in the moduli).
        E = jaxrod.energy(rod, mod)
        np.testing.assert_allclose(E, jnp.dot(mod.a, g.a) + jnp.dot(mod.b, g.b), rtol=RTOL)


def test_energy_vmaps_over_moduli_and_rejects_batched_rods():
    rod = random_rod(jax.random.PRNGKey(0), 16, closed=True)
    a = jnp.array([[1.0, 2.0, 3.0], [0.5, 0.5, 0.2], [2.0, 1.0, 1.0]])
    batch = jaxrod.Moduli(a=a, b=jnp.full((3, 3), 10.0), kappa=jnp.zeros((3, 3)))
    Ev = jax.vmap(jaxrod.energy, in_axes=(None, 0))(rod, batch)
    for i in range(3):
        Ei = jaxrod.energy(rod, jaxrod.Moduli(a=a[i], b=10.0))
        assert abs(float(Ev[i] - Ei)) <= RTOL * abs(float(Ei))  # same arithmetic, batched
    stacked = jax.tree.map(lambda x: jnp.stack([x, x]), rod)
    with pytest.raises(ValueError, match=r"single rod.*jax.vmap"):
        jaxrod.energy(stacked, jaxrod.Moduli(a=1.0, b=1.0))
