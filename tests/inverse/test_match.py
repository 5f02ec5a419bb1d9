"""Tracked points against the simulated centerline (issue 32): `match="nearest"`."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxrod.inverse.observations import nearest


def _closest_on_polyline(X, y, closed):
    """An independent closest point of the polyline X to y: each segment's closest point by the clamped
    projection, written out, and the nearest of them."""
    n = len(X)
    best, out = np.inf, None
    for i in range(n if closed else n - 1):
        a, b = X[i], X[(i + 1) % n]
        e = b - a
        u = min(max(float(np.dot(y - a, e) / np.dot(e, e)), 0.0), 1.0)
        p = a + u * e
        d = float(np.dot(p - y, p - y))
        if d < best:
            best, out = d, p
    return out


def test_nearest_is_the_closest_point_of_the_polyline():
    # Random points near a random closed and open polyline, in 3-D and 2-D: the closest points agree with
    # the loop over segments to round-off (both are the same clamped projections; 1e-14 of the size).
    rng = np.random.default_rng(0)
    for closed in (True, False):
        for d in (3, 2):
            s = np.linspace(0, 2 * np.pi, 12, endpoint=False)
            X = np.stack([np.cos(s), np.sin(s), 0.3 * np.sin(2 * s)], 1)[:, :d] + 0.05 * rng.normal(
                size=(12, d)
            )
            Y = X[rng.integers(0, 12, 20)] + 0.2 * rng.normal(size=(20, d))
            got = np.asarray(nearest(jnp.asarray(X[None]), jnp.asarray(Y[None]), closed))[0]
            want = np.stack([_closest_on_polyline(X, y, closed) for y in Y])
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


def test_a_point_moved_along_the_curve_is_no_residual_and_the_residual_is_normal():
    # Points on the polyline's segments, anywhere along them, have zero residual (the tracked place along
    # the curve is no error); a point moved off a segment's interior along its normal has that normal
    # offset as residual, exactly (an identity of the orthogonal projection).
    s = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    X = np.stack([np.cos(s), np.sin(s), 0.2 * np.cos(3 * s)], 1)
    u = np.random.default_rng(1).uniform(0.05, 0.95, 16)
    on = X + u[:, None] * (np.roll(X, -1, 0) - X)
    r = np.asarray(nearest(jnp.asarray(X[None]), jnp.asarray(on[None]), True))[0] - on
    assert np.abs(r).max() <= 1e-15
    e = np.roll(X, -1, 0) - X
    n = np.cross(e, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    off = on + 1e-3 * n
    r = off - np.asarray(nearest(jnp.asarray(X[None]), jnp.asarray(off[None]), True))[0]
    np.testing.assert_allclose(r, 1e-3 * n, rtol=0, atol=1e-15)


def test_nearest_is_differentiable_in_the_curve():
    # Moving the whole polyline rigidly by v moves each closest point by v: the Jacobian of the closest
    # points with respect to a translation of X is the identity for every point (an identity, to
    # round-off), through the clamped projection's derivative.
    s = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    X = jnp.asarray(np.stack([np.cos(s), np.sin(s), 0.1 * np.sin(2 * s)], 1))
    Y = jnp.asarray(np.asarray(X) * 1.05 + 0.01)
    J = jax.jacfwd(lambda v: nearest((X + v)[None], Y[None], True)[0])(jnp.zeros(3))
    np.testing.assert_allclose(np.asarray(J), np.broadcast_to(np.eye(3), (10, 3, 3)), rtol=0, atol=1e-13)
