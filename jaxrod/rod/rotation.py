"""Rotations of triads: the exponential map of eq. (37) made finite.

A triad is stored row-wise, `D[i] = Dⁱ⁺¹`, so rotating it by `R` is `D @ R.T`.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from .. import _checks


def hat(w: Float[Array, "... 3"]) -> Float[Array, "... 3 3"]:
    """The cross-product matrix: `hat(w) @ v == cross(w, v)`."""
    z = jnp.zeros_like(w[..., 0])
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    return jnp.stack(
        [
            jnp.stack([z, -wz, wy], -1),
            jnp.stack([wz, z, -wx], -1),
            jnp.stack([-wy, wx, z], -1),
        ],
        -2,
    )


def expmap(theta: Float[Array, "... 3"]) -> Float[Array, "... 3 3"]:
    """Rotation matrix `exp(hat(θ))` by Rodrigues' formula.

    Smooth to all orders at θ = 0 (a Taylor branch below |θ| = 1e-4 avoids the 0/0 of sin|θ|/|θ|),
    so `jax.hessian` through it at θ = 0 is exact: this is what makes the Hessian in (δX, δΩ)
    coordinates of `jaxrod.stability` well defined.
    """
    if getattr(theta, "shape", (0,))[-1:] != (3,):
        raise ValueError(
            f"expmap: theta must have shape (..., 3); got {_checks.show(getattr(theta, 'shape', theta))}."
        )
    t2 = jnp.sum(theta * theta, axis=-1)
    small = t2 < 1e-8
    t2s = jnp.where(small, 1.0, t2)  # the double-where keeps gradients finite
    t = jnp.sqrt(t2s)
    a = jnp.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, jnp.sin(t) / t)
    b = jnp.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - jnp.cos(t)) / t2s)
    K = hat(theta)
    eye = jnp.eye(3, dtype=theta.dtype)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def rotate_triads(D: Float[Array, "M 3 3"], theta: Float[Array, "M 3"]) -> Float[Array, "M 3 3"]:
    """Rotate each triad `D[k]` by the finite rotation `exp(hat(θ_k))` (eq. 37: δDⁱ = δΩ × Dⁱ)."""
    ds, ts = tuple(getattr(D, "shape", ())), tuple(getattr(theta, "shape", ()))
    if len(ds) != 3 or ds[1:] != (3, 3) or ts != ds[:1] + (3,):
        raise ValueError(
            f"rotate_triads: needs D of shape (M, 3, 3) and theta of shape (M, 3); got {ds} and {ts}."
        )
    return jnp.einsum("kij,kaj->kai", expmap(theta), D)
