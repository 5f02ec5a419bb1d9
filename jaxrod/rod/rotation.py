"""Rotations of triads: the exponential map of eq. (37) made finite.

A triad is stored row-wise, `D[i] = Dⁱ⁺¹`, so rotating it by `R` is `D @ R.T`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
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


_SERIES = 1e-2
"""|θ|² below which the Taylor series of `_rodrigues_coefficients` (to t2⁴) is exact to round-off: the
first omitted terms are t2⁵/11! < 3e-18 and t2⁵/12! < 3e-19 at t2 = 1e-2."""


def _rodrigues_coefficients(t2, xp=jnp):
    """`(sin|θ|/|θ|, (1 − cos|θ|)/|θ|²)` from `t2 = |θ|²`, smooth to all orders at 0.

    When every |θ|² is below `_SERIES` (any stable step: the rotation of a triad per step is small) the
    coefficients are their Taylor series to t2⁴, exact to round-off, and no sine or cosine is evaluated
    (XLA's CPU backend evaluates them one element at a time: they were a fifth of the Dry step at 2 000
    nodes, `scripts/bench/bench_peers.py`); otherwise the closed forms, with the series below |θ| = 1e-4 to
    avoid the 0/0 (the double `where` keeps gradients finite)."""

    def series(t2):
        a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)))
        b = 0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))))
        return a, b

    def closed(t2):
        small = t2 < 1e-8
        t2s = xp.where(small, xp.ones((), t2.dtype), t2)
        t = xp.sqrt(t2s)
        a = xp.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, xp.sin(t) / t)
        # (1 − cos t)/t² = ½ (sin(t/2)/(t/2))², without the cancellation of 1 − cos t
        h = xp.sin(0.5 * t) / (0.5 * t)
        b = xp.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, 0.5 * h * h)
        return a, b

    if xp is np:  # concrete NumPy values (`rotate_triads` outside jit): the branch in Python
        return series(t2) if t2.size == 0 or t2.max() < _SERIES else closed(t2)
    if jnp.size(t2) == 0:
        return series(t2)
    if not isinstance(t2, jax.core.Tracer):  # concrete (outside jit): the branch in Python
        return series(t2) if bool(jnp.max(t2) < _SERIES) else closed(t2)
    return jax.lax.cond(jnp.max(t2) < _SERIES, series, closed, t2)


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
    a, b = _rodrigues_coefficients(t2)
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
    # exp(θ×)v = v + a θ×v + b θ×(θ×v) on each director, written on (M,) component arrays: the same
    # rotation as `expmap(theta) @ D[k, i]` (to round-off), without forming the matrices. Most of the
    # time saved is the sine and cosine the series avoids (`_rodrigues_coefficients`: 129 → 25 µs for
    # 2 000 triads on the 2-CPU VM); this form alone saved about 10% of the einsum's time.
    # Concrete arrays (outside jit: building a rod) are rotated in NumPy, in their dtype: the same
    # arithmetic without the twenty small programs XLA would compile for it op by op (issue 28: compile
    # time).
    xp = jnp if _checks.is_traced(D, theta) or not (eqx.is_array(D) and eqx.is_array(theta)) else np
    if xp is np:
        dtype = jnp.result_type(D, theta)
        D, theta = np.asarray(D, dtype), np.asarray(theta, dtype)
    th = [theta[:, c] for c in range(3)]
    a, b = _rodrigues_coefficients(th[0] * th[0] + th[1] * th[1] + th[2] * th[2], xp)
    cross = lambda u, v: [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    out = []
    for i in range(3):
        v = [D[:, i, c] for c in range(3)]
        w = cross(th, v)
        ww = cross(th, w)
        out.append(xp.stack([v[c] + a * w[c] + b * ww[c] for c in range(3)], -1))
    return jnp.asarray(np.stack(out, -2), dtype) if xp is np else jnp.stack(out, -2)
