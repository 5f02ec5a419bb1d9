"""The elastic energy of the discrete generalized Kirchhoff rod, eq. (70) — the one place where the
elastic law is written.

Strains (eq. 68 and the shear/stretch strains of eq. 70):

- curvatures at the links k+½, **K**ᵢ = (Dʲ(k+1)·Dᵏ(k) − Dʲ(k)·Dᵏ(k+1)) / (2Δs), (i, j, k) cyclic;
- shear/stretch strains at the triads, Γᵢ = Dⁱ(k)·eₖ/Δs, with eₖ the edge of triad k (`Rod.edges`).

Energy, with intrinsic curvature and twist κ (κ = 0 is exactly eq. 70):

    E = ½ Σ_links Σᵢ aᵢ (Kᵢ − κᵢ)² Δs + ½ Σ_triads Σᵢ bᵢ (Γᵢ − δ₃ᵢ)² Δs.

Which terms appear:

- **closed rod** (M triads, M points): M links (k, k+1 mod M) and M triads, periodic sums;
- **open rod** (M triads, M + 1 points): the M − 1 links between neighbouring triads and all M triads,
  each with its own edge X[k+1] − X[k]. There is no curvature term beyond the end triads and no
  shear/stretch term beyond the end points, which is the discrete form of the free-end conditions
  N = 0 at the ends (eq. 56) and F = 0 beyond them (eq. 46).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from .rod import Moduli, Rod


def link_curvatures(D0, D1, ds) -> Float[Array, "... 3"]:
    """Kᵢ of eq. (68) for the links from triads `D0 = D(k)` to `D1 = D(k+1)` (both `(..., 3, 3)`).

    With P = D(k) D(k+1)ᵀ (so P[i, j] = Dⁱ(k)·Dʲ(k+1)), K = axial((P − Pᵀ)/2)/Δs:
    K₁ = (P₃₂ − P₂₃)/(2Δs), K₂ = (P₁₃ − P₃₁)/(2Δs), K₃ = (P₂₁ − P₁₂)/(2Δs).
    """
    P = jnp.einsum("...ia,...ja->...ij", D0, D1)
    ax = jnp.stack(
        [P[..., 2, 1] - P[..., 1, 2], P[..., 0, 2] - P[..., 2, 0], P[..., 1, 0] - P[..., 0, 1]], -1
    )
    return ax / (2.0 * ds)


def curvatures(rod: Rod) -> Float[Array, "links 3"]:
    """Discrete curvatures Kᵢ(s + Δs/2) of eq. (68) on the links (`Rod.link_triads`): `(links, 3)`."""
    D0, D1 = rod.link_triads()
    return link_curvatures(D0, D1, rod.ds[..., None, None])


def shear_strains(rod: Rod) -> Float[Array, "M 3"]:
    """Γᵢ = Dⁱ(s)·(X⁰(s + Δs/2) − X⁰(s − Δs/2))/Δs at the triads (Γ = (0, 0, 1) is unstrained)."""
    return jnp.einsum("...kij,...kj->...ki", rod.D, rod.edges()) / rod.ds[..., None, None]


def strains(rod: Rod):
    """`(K, Γ)`: the curvatures on the links and the shear/stretch strains at the triads."""
    return curvatures(rod), shear_strains(rod)


def strain_energy(K, Gamma, moduli: Moduli, ds) -> Float[Array, ""]:
    """The elastic law: E(K, Γ) = ½ Σ aᵢ (Kᵢ − κᵢ)² Δs + ½ Σ bᵢ (Γᵢ − δ₃ᵢ)² Δs (eq. 70).

    `K`: `(links, 3)`, `Gamma`: `(M, 3)`. Its partial derivatives give the internal moment and force
    components, Nᵢ = ∂E/∂Kᵢ / Δs = aᵢ(Kᵢ − κᵢ) and Fᵢ = ∂E/∂Γᵢ / Δs = bᵢ(Γᵢ − δ₃ᵢ) (eqs. 74–75).
    """
    e3 = jnp.zeros(3, Gamma.dtype).at[2].set(1.0)
    bend = 0.5 * jnp.sum(moduli.a * (K - moduli.kappa) ** 2)
    shear = 0.5 * jnp.sum(moduli.b * (Gamma - e3) ** 2)
    return (bend + shear) * ds


def _require_single(rod: Rod, name: str):
    if rod.X.ndim != 2:
        raise ValueError(
            f"{name}: takes a single rod (X of shape (M, 3)); got X of shape {rod.X.shape}. "
            "For a batch of rods use jax.vmap."
        )


def energy(rod: Rod, moduli: Moduli) -> Float[Array, ""]:
    """Elastic energy of eq. (70) (with intrinsic curvature κ) of a single rod; a scalar.

    See the module docstring for exactly which terms appear for closed and open rods. For a batch of
    rods (leading axes) use `jax.vmap(energy)`; a batched rod here is a `ValueError`.
    """
    _require_single(rod, "energy")
    K, Gamma = strains(rod)
    return strain_energy(K, Gamma, moduli, rod.ds)
