"""The hand-written discrete loads of eqs. (84)–(89), shared by `tests/` and `scripts/`.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.

`hand_internal_loads` and `hand_rod_loads` are the *independent* check of `jaxrod.loads` (which gets
the loads by automatic differentiation of `jaxrod.energy`). They are written out from eqs. (84)–(89)
of Lim, Ferent, Wang & Peskin (SIAM J. Sci. Comput. 31(1), 2008; "Discretization of the
unconstrained Kirchhoff rod", docs/model.md) and use nothing from `jaxrod.energy`, `jaxrod.loads` or the
layout helpers of `jaxrod.Rod` (edges, links): only the raw arrays `rod.X`, `rod.D`, `rod.ds` and the
flag `rod.closed`.

Layout (see `jaxrod.rod`):

* closed rod: M triads D[k] at s_k, M points X[k] = X⁰(s_k + Δs/2); triad k sees the edge
  X[k] − X[k−1] and link k+½ joins triads k and k+1 (indices mod M);
* open rod: M triads, M + 1 points X[j] = X⁰(s_j − Δs/2); triad k sees the edge X[k+1] − X[k] and
  the M − 1 links k+½ (k = 0..M−2) join triads k and k+1.

`D[k, i]` is the director Dⁱ⁺¹(s_k) (rows).
"""

from __future__ import annotations

import jax.numpy as jnp

# --------------------------------------------------------------------------------------------------
# Hand-written loads, eqs. (84)–(89)
# --------------------------------------------------------------------------------------------------


# Storage: inside these functions every vector field is *component-first*, shape (3, nodes), and a
# triad field is (3, 3, nodes) with D[i] = director i+1. Dot and cross products are then written out
# component by component as elementwise products of (nodes,) rows, which XLA fuses into a few loops:
# this is what makes `hand_rod_loads` a fair (fast) baseline for `scripts/bench/bench_rod_loads.py`.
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
    `scripts/bench/bench_rod_loads.py`. **Returns:** `f` shaped like `rod.X` and `n` (M, 3).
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
