"""Test helpers: a bank of random rods and moduli, and the hand-written discrete loads.

`hand_internal_loads` and `hand_rod_loads` are the *independent* check of `jaxrod.loads` (which gets
the loads by automatic differentiation of `jaxrod.energy`). They are written out from eqs. (84)–(89)
of the notes (`shared/seed/kirchhoff-rod-notes.md`, "Discretization of the unconstrained Kirchhoff
rod") and use nothing from `jaxrod.energy`, `jaxrod.loads` or the layout helpers of `jaxrod.Rod`
(edges, links): only the raw arrays `rod.X`, `rod.D`, `rod.ds` and the flag `rod.closed`.

Layout (see `jaxrod.rod`):

* closed rod: M triads D[k] at s_k, M points X[k] = X⁰(s_k + Δs/2); triad k sees the edge
  X[k] − X[k−1] and link k+½ joins triads k and k+1 (indices mod M);
* open rod: M triads, M + 1 points X[j] = X⁰(s_j − Δs/2); triad k sees the edge X[k+1] − X[k] and
  the M − 1 links k+½ (k = 0..M−2) join triads k and k+1.

`D[k, i]` is the director Dⁱ⁺¹(s_k) (rows).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import jaxrod

# --------------------------------------------------------------------------------------------------
# Problem bank
# --------------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------------
# Hand-written loads, eqs. (84)–(89)
# --------------------------------------------------------------------------------------------------


# Storage: inside these functions every vector field is *component-first*, shape (3, nodes), and a
# triad field is (3, 3, nodes) with D[i] = director i+1. Dot and cross products are then written out
# component by component as elementwise products of (nodes,) rows, which XLA fuses into a few loops:
# this is what makes `hand_rod_loads` a fair (fast) baseline for `scripts/bench_rod_loads.py`.
# (`jnp.sum(u * v, -1)` on (nodes, 3) arrays lowers to one small reduction kernel per dot product
# and `jnp.cross` to concatenations: the same formulas ran 1.5–4× slower on CPU.)


def _dot(u, v):
    """u·v for component-first vectors `(3, ...)`."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u, v):
    """u × v for component-first vectors `(3, ...)`."""
    return jnp.stack([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])


def _edges(rod):
    """X⁰(s + Δs/2) − X⁰(s − Δs/2) at each triad (Δs × the difference quotient of eqs. 70, 86),
    component-first `(3, M)`."""
    X = rod.X.T  # (3, points)
    if rod.closed:
        return X - jnp.roll(X, 1, axis=-1)  # triad k sits between X[k−1] and X[k]
    return X[:, 1:] - X[:, :-1]  # triad k sits between X[k] and X[k+1]


def _links(rod):
    """The triads `(D(s), D(s + Δs))` at the two ends of every link s + Δs/2, `(3, 3, links)`."""
    D = jnp.moveaxis(rod.D, 0, -1)  # (director, component, node)
    if rod.closed:
        return D, jnp.roll(D, -1, axis=-1)
    return D[..., :-1], D[..., 1:]


def _internal_loads(rod, moduli):
    """F (eq. 86), N (eqs. 87–89) and the edges, all component-first."""
    D = jnp.moveaxis(rod.D, 0, -1)  # D[i]: director i+1 at the triads, (3, M)
    ds = rod.ds
    a, b, kap = moduli.a, moduli.b, moduli.kappa
    e = _edges(rod)

    F = 0.0
    for i in range(3):  # loop over the three directors, not over nodes
        strain = _dot(D[i], e) / ds - (1.0 if i == 2 else 0.0)
        F = F + b[i] * strain * D[i]

    D0, D1 = _links(rod)  # D(s), D(s + Δs)
    N = 0.0
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        K_i = (_dot(D1[j], D0[k]) - _dot(D0[j], D1[k])) / (2.0 * ds)
        Dt_i = 0.5 * (_cross(D1[j], D0[k]) + _cross(D0[j], D1[k]))
        N = N + a[i] * (K_i - kap[i]) * Dt_i
    return F, N, e


def hand_internal_loads(rod, moduli):
    """Internal force F(s) at the triads and moment N(s + Δs/2) on the links, by hand.

    * eq. (86): F(s) = Σᵢ bᵢ (Dⁱ(s)·(X⁰(s+Δs/2) − X⁰(s−Δs/2))/Δs − δ₃ᵢ) Dⁱ(s);
    * eq. (88): Kᵢ(s+Δs/2) = (Dʲ(s+Δs)·Dᵏ(s) − Dʲ(s)·Dᵏ(s+Δs)) / (2Δs), (i, j, k) cyclic;
    * eq. (89): D̃ⁱ(s+Δs/2) = (Dʲ(s+Δs) × Dᵏ(s) + Dʲ(s) × Dᵏ(s+Δs)) / 2;
    * eq. (87) with intrinsic curvature κ: N = Σᵢ Nᵢ D̃ⁱ, Nᵢ = aᵢ (Kᵢ − κᵢ) (eq. 74 when κ = 0).

    **Returns:** `F` (M, 3) and `N` (links, 3): M links for a closed rod, M − 1 for an open rod.
    """
    F, N, _ = _internal_loads(rod, moduli)
    return F.T, N.T


def hand_rod_loads(rod, moduli):
    """Applied force f at the centerline points and couple n at the triads, eqs. (84)–(85):

        f(s + Δs/2) = −(F(s + Δs) − F(s)) / Δs,
        n(s) = −(N(s + Δs/2) − N(s − Δs/2)) / Δs − (X⁰(s + Δs/2) − X⁰(s − Δs/2))/Δs × F(s).

    * closed rod: X[k] lies between triads k and k+1, so f[k] = −(F[k+1] − F[k])/Δs, and
      n[k] = −(N[k+½] − N[k−½])/Δs − (e_k/Δs) × F[k], e_k = X[k] − X[k−1] (all indices mod M);
    * open rod: F is padded with zeros beyond the ends (F = 0 outside the rod, discrete eq. 46), so
      f has M + 1 rows, f[j] = −(F[j] − F[j−1])/Δs with F[−1] = F[M] = 0; N is padded with zeros at
      the two end half-links s = −Δs/2, (M − ½)Δs (N = 0 at free ends, eq. 56), so n has M rows.

    Vectorized and jittable (no loop over nodes); it is also the baseline of
    `scripts/bench_rod_loads.py`. **Returns:** `f` shaped like `rod.X` and `n` (M, 3).
    """
    F, N, e = _internal_loads(rod, moduli)  # component-first: (3, M), (3, links), (3, M)
    ds = rod.ds
    if rod.closed:
        f = -(jnp.roll(F, -1, axis=-1) - F) / ds
        dN = N - jnp.roll(N, 1, axis=-1)  # N[k+½] − N[k−½]; link k is k+½
    else:
        z = jnp.zeros((3, 1), F.dtype)
        Fp = jnp.concatenate([z, F, z], axis=-1)  # Fp[:, j+1] = F[j], j = −1..M
        f = -(Fp[:, 1:] - Fp[:, :-1]) / ds
        Np = jnp.concatenate([z, N, z], axis=-1)  # Np[:, k+1] = N[k+½], k = −1..M−1
        dN = Np[:, 1:] - Np[:, :-1]
    n = -dN / ds - _cross(e, F) / ds
    return f.T, n.T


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
