"""The bank of test problems shared by `tests/` and `scripts/`: random rods and moduli with no
symmetry that could hide a swapped index, and the straight rod that relaxes to a helix.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import jaxrod


def random_rotation(key, dtype=jnp.float64):
    """A random proper rotation matrix Q (QR of a Gaussian matrix, signs fixed, det Q = +1)."""
    A = jax.random.normal(key, (3, 3), dtype)
    Q, R = jnp.linalg.qr(A)
    Q = Q * jnp.sign(jnp.diag(R))[None, :]
    return Q * jnp.sign(jnp.linalg.det(Q))  # det(−Q) = −det(Q) in 3-D


def random_rod(key, M: int, closed: bool, dtype=jnp.float64, noise: float = 0.1) -> jaxrod.Rod:
    """A random, non-equilibrium rod configuration with exactly orthonormal triads.

    * closed: a ring (`jaxrod.ring`) of radius in (0.8, 1.2), random integer twist in {−2, …, 2};
    * open: a helix (`jaxrod.helix`) with random radius and pitch and Δs ≈ 0.2.

    Then every centerline point is displaced by `noise`·Δs·(a standard normal vector), every triad
    is rotated by `jaxrod.rotate_triads` through a random angle vector of size ~`noise` radians (a
    finite rotation, so the triads stay orthonormal to round-off). Finally the whole configuration
    gets a random global rotation and translation, so that no coordinate axis is special.

    The random numbers come from a NumPy generator seeded by `key` (a JAX PRNG key): drawing arrays
    of a new shape with `jax.random` costs a compilation each, which would dominate the test time.
    """
    seed = int(jax.random.randint(key, (), 0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    if closed:
        twist = int(rng.integers(-2, 3))
        base = jaxrod.ring(M, rng.uniform(0.8, 1.2), twist, dtype=dtype)
    else:
        radius, pitch, stretch = rng.uniform(0.3, 1.0), rng.uniform(0.5, 2.0), rng.uniform(0.9, 1.1)
        base = jaxrod.helix(M, radius, pitch, 0.2 * M * stretch, dtype=dtype)
    dX = noise * rng.standard_normal(base.X.shape)
    theta = noise * rng.standard_normal((M, 3))
    Q = random_rotation(jax.random.fold_in(key, 1), dtype)
    c = rng.standard_normal(3)
    dX, theta = jnp.asarray(dX, dtype), jnp.asarray(theta, dtype)
    X, D = _perturb(base.X, base.D, base.ds, dX, theta, Q, c)
    return jaxrod.Rod(X, D, base.ds, closed=closed)


@jax.jit
def _perturb(X, D, ds, dX, theta, Q, c):
    """The jitter and rigid motion of `random_rod` (jitted: one compilation per shape)."""
    X = X + ds * dX
    D = jaxrod.rotate_triads(D, theta)
    return X @ Q.T + c, D @ Q.T


def random_moduli(key, kappa: bool = False, dtype=jnp.float64) -> jaxrod.Moduli:
    """Random moduli with distinct a₁, a₂, a₃ and distinct b₁, b₂, b₃ (no symmetry hides a swapped
    index); intrinsic curvature/twist κ random in (−1, 1)³ when `kappa`, else 0."""
    ka, kb, kk, ua, ub = jax.random.split(key, 5)
    # Each modulus in its own interval (so they are distinct by a margin), in a random order.
    a = jax.random.permutation(ka, jnp.array([0.5, 1.0, 1.5], dtype))
    a = a + jax.random.uniform(ua, (3,), dtype, 0.0, 0.4)
    b = jax.random.permutation(kb, jnp.array([10.0, 20.0, 30.0], dtype))
    b = b + jax.random.uniform(ub, (3,), dtype, 0.0, 8.0)
    kap = jax.random.uniform(kk, (3,), dtype, -1.0, 1.0) if kappa else jnp.zeros(3, dtype)
    return jaxrod.Moduli(a, b, kap)


def helix_problem(radius: float = 1.0, pitch: float = 1.5, turns: float = 1.5):
    """A straight open rod's relaxation target: `(L, moduli, chord)` for a rod of length L with
    intrinsic curvatures (0, κ, τ) of the helix (radius, pitch) (`analytic.helix_curvatures`), whose
    zero-energy shape is `turns` turns of that helix with end-to-end distance `chord`."""
    c = pitch / (2 * np.pi)
    w = np.hypot(radius, c)
    kap, tau = jaxrod.analytic.helix_curvatures(radius, pitch)
    L = 2 * np.pi * w * turns
    moduli = jaxrod.Moduli(a=(1.0, 1.0, 1.0), b=100.0, kappa=(0.0, kap, tau))
    phi = L / w
    chord = float(np.hypot(2 * radius * np.sin(phi / 2), c * phi))
    return L, moduli, chord
