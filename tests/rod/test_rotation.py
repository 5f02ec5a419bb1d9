"""The finite rotations of the triads (eq. 37 made finite, `jaxrod.rotate_triads`, `jaxrod.expmap`)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.rod import rotation


def _reference(D, theta):
    """exp(θ×)v for every director, by Rodrigues' formula in NumPy long double (an independent
    evaluation: the matrix form, sin and cos of |θ| in extended precision)."""
    D, th = np.asarray(D, np.longdouble), np.asarray(theta, np.longdouble)
    t = np.sqrt(np.sum(th * th, -1))
    k = th / np.where(t > 0, t, 1)[:, None]
    K = np.zeros((len(th), 3, 3), np.longdouble)
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K = K - np.transpose(K, (0, 2, 1))
    s, c = np.sin(t)[:, None, None], (1 - np.cos(t))[:, None, None]
    R = np.eye(3, dtype=np.longdouble) + s * K + c * (K @ K)
    return np.einsum("kij,kaj->kai", R, D)


@pytest.mark.parametrize("scale", [1e-9, 1e-5, 0.05, 0.7, 3.0])
def test_rotate_triads_matches_rodrigues_in_extended_precision(scale):
    """Small angles (all |θ|² < 1e-2: the Taylor series of the coefficients, no sine or cosine) and large
    ones (the closed forms) give the rotation of an extended-precision Rodrigues formula to round-off:
    ≤ 4e-16·max(1, |θ|) on directors of length 1 (a few ulps of the O(1) sums; the rounding of the
    coefficients is multiplied by |θ × v| ≤ |θ|), and triads as orthonormal as the input to
    1e-15·max(1, |θ|)²."""
    rod = jaxrod.ring(64, 2.5, 5, perturbation=(2, 0.1))
    theta = scale * jax.random.normal(jax.random.PRNGKey(1), (64, 3)) / np.sqrt(3)
    out = jaxrod.rotate_triads(rod.D, theta)
    ref = _reference(rod.D, theta)
    tol = 4e-16 * max(1.0, float(jnp.max(jnp.linalg.norm(theta, axis=-1))))
    assert np.max(np.abs(np.asarray(out, np.longdouble) - ref)) <= tol
    dev = lambda D: jnp.max(jnp.abs(jnp.einsum("kia,kja->kij", D, D) - jnp.eye(3)))
    # the ring's own triads are orthonormal to ~5e-16; the rotation adds round-off of its terms, of size
    # |θ| and |θ|²·(1 − cos|θ|)/|θ|²
    assert dev(out) <= dev(rod.D) + 1e-15 * max(1.0, tol / 4e-16) ** 2
    # the same under jit (the branch is a lax.cond there, a Python choice outside; XLA's fusion may
    # round differently from the op-by-op evaluation: an ulp or two)
    assert jnp.max(jnp.abs(jax.jit(jaxrod.rotate_triads)(rod.D, theta) - out)) <= tol


def test_series_and_closed_coefficients_agree_where_they_switch():
    """At |θ|² = 1e-2, where the series gives way to the closed forms, both give sin|θ|/|θ| and
    (1 − cos|θ|)/|θ|² to round-off (the series' first omitted terms are < 3e-18), so the rotation is
    continuous to round-off across the switch; and `expmap` is the same rotation as `rotate_triads`."""
    edge = np.float64(rotation._SERIES)  # the closed forms from here on, the series below
    below = rotation._rodrigues_coefficients(jnp.asarray([np.nextafter(edge, 0.0)]))
    above = rotation._rodrigues_coefficients(jnp.asarray([edge]))
    for lo, hi in zip(below, above):
        assert abs(float(lo[0]) - float(hi[0])) <= 2e-16
    theta = jnp.asarray([[0.03, -0.04, 0.05], [0.5, 0.1, -0.2]])
    D = jnp.broadcast_to(jnp.eye(3), (2, 3, 3))
    assert (
        jnp.max(jnp.abs(jaxrod.rotate_triads(D, theta) - jnp.einsum("kij,kaj->kai", jaxrod.expmap(theta), D)))
        <= 4e-16
    )
