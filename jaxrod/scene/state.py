"""The dynamical state of a scene, and the rod update every stepper ends with."""

from __future__ import annotations

import equinox as eqx
from jaxtyping import Array, Float

from ..rod.rod import Rod
from ..rod.rotation import rotate_triads


class State(eqx.Module):
    """The dynamical state: the rod and, for `NavierStokes`, the velocity `u` `(3, n, n, n)` (`None` for
    the quasi-static models, whose state is the rod alone)."""

    rod: Rod
    u: Float[Array, "3 n n n"] | None = None


def advance(rod: Rod, U, W, dt) -> Rod:
    """The rod moved for a time Δt at centerline velocities U `(Mx, 3)` and triad angular velocities
    W `(M, 3)`: Xⁿ + Δt U and exp(Δt W×)Dⁱ (Rodrigues, `jaxrod.rotate_triads`: orthonormal to
    round-off)."""
    return eqx.tree_at(lambda r: (r.X, r.D), rod, (rod.X + dt * U, rotate_triads(rod.D, dt * W)))
