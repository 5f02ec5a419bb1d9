"""The dynamical state of a scene, and the rod update every stepper ends with."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..rod.rod import Rod
from ..rod.rotation import rotate_triads


class State(eqx.Module):
    """The dynamical state: the rod (a `jaxrod.Rod`, or a tuple of rods for a scene of several), for
    `NavierStokes` the velocity `u` `(3, n, n, n)` (`None` for the quasi-static models, whose state is
    the rod alone), and the time `t` (a scalar array; it drives time-dependent terms such as
    `jaxrod.Motor`; t = 0 by default, stored as a scalar array of the rod's dtype).

    **Arguments:** `rod`; `u` `(3, n, n, n)` or `None`; `t` the time (a number or scalar array; default
    0). Every stepper returns the state at t + Δt, so `t` is always an array."""

    rod: Rod | tuple[Rod, ...]
    u: Float[Array, "3 n n n"] | None
    t: Float[Array, ""]

    def __init__(self, rod, u=None, t=0.0):
        self.rod = rod
        self.u = u
        self.t = jnp.asarray(t, as_rods(rod)[0].X.dtype) if isinstance(t, (int, float)) else t


def as_rods(rod) -> tuple[Rod, ...]:
    """A tuple of rods from one `Rod` or a tuple."""
    return tuple(rod) if isinstance(rod, (tuple, list)) else (rod,)


def like(rod, values: list):
    """`values` (one per rod) in the structure of `rod`: the single value for a `Rod`, a tuple for a
    tuple of rods."""
    return tuple(values) if isinstance(rod, (tuple, list)) else values[0]


def advance(rod, U, W, dt):
    """The rod moved for a time Δt at centerline velocities U `(Mx, 3)` and triad angular velocities
    W `(M, 3)`: Xⁿ + Δt U and exp(Δt W×)Dⁱ (Rodrigues, `jaxrod.rotate_triads`: orthonormal to
    round-off). For a tuple of rods, U and W are tuples (or lists) aligned with it."""
    if isinstance(rod, tuple):
        return tuple(advance(r, u, w, dt) for r, u, w in zip(rod, U, W))
    return eqx.tree_at(lambda r: (r.X, r.D), rod, (rod.X + dt * U, rotate_triads(rod.D, dt * W)))
