"""The tangent space of rod configurations: perturbations (δX, δΩ) with δDⁱ = δΩ × Dⁱ (eq. 37).

A perturbation is stored as one flat vector `v = concat(δX.ravel(), δΩ.ravel())` of length
3·(Mx + M). The energy Hessian in these coordinates, and the generators of the energy's symmetries
(rigid translations and rotations, and the spin of the triads about D³ when a₁ = a₂ and b₁ = b₂), are
what `jaxrod.relax` and `jaxrod.stability` work with.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..loads.energy import energy
from .rod import Moduli, Rod
from .rotation import rotate_triads


def n_dof(rod: Rod) -> int:
    """3·(Mx + M), the dimension of the tangent space."""
    return 3 * (rod.X.shape[-2] + rod.D.shape[-3])


def split(rod: Rod, v: Float[Array, " N"]):
    """Split a flat perturbation into `(δX, δΩ)` shaped `(Mx, 3)` and `(M, 3)`."""
    nx = 3 * rod.X.shape[-2]
    return v[..., :nx].reshape(v.shape[:-1] + rod.X.shape[-2:]), v[..., nx:].reshape(
        v.shape[:-1] + (rod.D.shape[-3], 3)
    )


def perturb(rod: Rod, v: Float[Array, " N"]) -> Rod:
    """The configuration X + δX, exp(δΩ×)D: a finite step along `v` (exact rotations)."""
    dX, dO = split(rod, v)
    return eqx.tree_at(lambda r: (r.X, r.D), rod, (rod.X + dX, rotate_triads(rod.D, dO)))


def local_energy(rod: Rod, moduli: Moduli):
    """v ↦ E(perturb(rod, v)): the energy in (δX, δΩ) coordinates about `rod`."""
    return lambda v: energy(perturb(rod, v), moduli)


def gradient_and_hessian(rod: Rod, moduli: Moduli):
    """Gradient `(N,)` and dense Hessian `(N, N)` of the energy in (δX, δΩ) coordinates at `rod`.

    The Hessian is `jax.hessian` (forward-over-reverse) of `local_energy` at v = 0; it is exact because
    `jaxrod.expmap` is smooth at 0.
    """
    f = local_energy(rod, moduli)
    v0 = jnp.zeros(n_dof(rod), rod.X.dtype)
    g = jax.grad(f)(v0)
    H = jax.jacfwd(jax.grad(f))(v0)
    return g, 0.5 * (H + H.T)


def symmetry_generators(rod: Rod, *, spin: bool) -> tuple[Float[Array, "G N"], tuple[str, ...]]:
    """Generators of the energy's continuous symmetries at `rod`, as rows `(G, N)`, and their labels.

    - translations e_a: δX = e_a, δΩ = 0 (a = x, y, z);
    - rotations e_a about the centroid c: δX = e_a × (X − c), δΩ = e_a;
    - if `spin`: the uniform spin of every triad about its own D³, δX = 0, δΩ_k = D³_k. The energy is
      invariant under it exactly when a₁ = a₂, b₁ = b₂ and κ₁ = κ₂ = 0.

    At an equilibrium each generator is a null vector of the Hessian (differentiate the invariance
    E(g_t · rod) = E(rod) twice along the orbit; the gradient term vanishes).
    """
    X, D = rod.X, rod.D
    Mx, M = X.shape[-2], D.shape[-3]
    eye = jnp.eye(3, dtype=X.dtype)
    c = jnp.mean(X, axis=-2)
    rows, labels = [], []
    for a, name in enumerate("xyz"):
        rows.append(jnp.concatenate([jnp.tile(eye[a], Mx), jnp.zeros(3 * M, X.dtype)]))
        labels.append(f"translation {name}")
    for a, name in enumerate("xyz"):
        dX = jnp.cross(eye[a], X - c)
        rows.append(jnp.concatenate([dX.ravel(), jnp.tile(eye[a], M)]))
        labels.append(f"rotation {name}")
    if spin:
        rows.append(jnp.concatenate([jnp.zeros(3 * Mx, X.dtype), D[:, 2, :].ravel()]))
        labels.append("spin about D3")
    return jnp.stack(rows), tuple(labels)


def spin_symmetry(moduli: Moduli, rtol: float = 0.0):
    """Traced test (a boolean array, usable under `jit`/`vmap`) of the spin symmetry: a₁ = a₂,
    b₁ = b₂ (to relative `rtol`) and κ₁ = κ₂ = 0."""
    a, b, k = moduli.a, moduli.b, moduli.kappa
    close = lambda x, y: jnp.abs(x - y) <= rtol * jnp.maximum(jnp.abs(x), jnp.abs(y))
    return close(a[..., 0], a[..., 1]) & close(b[..., 0], b[..., 1]) & (k[..., 0] == 0) & (k[..., 1] == 0)


def has_spin_symmetry(moduli: Moduli, rtol: float = 1e-12) -> bool:
    """Whether the energy is invariant under spinning the triads about D³: `spin_symmetry` as a
    Python bool (concrete, unbatched moduli only)."""
    if moduli.a.ndim > 1:
        raise ValueError("has_spin_symmetry: pass unbatched Moduli.")
    return bool(spin_symmetry(moduli, rtol))
