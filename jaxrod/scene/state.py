"""The dynamical state of a scene, the rod update every stepper ends with, and the two conversions
between the user's form of the rods (one `Rod`, or a tuple) and the tuple every step works on."""

from __future__ import annotations

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float

from ..rod.rod import Rod
from ..rod.rotation import rotate_triads


def as_rods(rod) -> tuple[Rod, ...]:
    """The tuple of rods of the user's form: `(rod,)` for one `Rod`, the tuple itself for a tuple (or
    list). The way in at the public boundary (`Scene`, `State`, `jaxrod.rates`, `Scene.gradient`)."""
    return tuple(rod) if isinstance(rod, (tuple, list)) else (rod,)


def form(several: bool, values):
    """`values` (a tuple or list, one entry per rod) in the user's form: the tuple for a scene (or state)
    of a tuple of rods (`several`), its single entry for one `Rod`. The way out at the public boundary
    (`Scene.rod`, `State.rod`, the `Trajectory` of a run)."""
    return tuple(values) if several else values[0]


def tuple_of(several: bool, value) -> tuple:
    """`form` undone: `value` (in the user's form: a tuple when `several`, else one entry) as a tuple."""
    return tuple(value) if several else (value,)


_KEEP = object()


class State(eqx.Module):
    """The dynamical state: the rods, for `NavierStokes` the velocity `u` `(3, n, n, n)` (`None` for the
    quasi-static models, whose state is the rods alone), and the time `t` (a scalar array; it drives
    time-dependent terms such as `jaxrod.Motor`; t = 0 by default, stored as a scalar array of the rod's
    dtype).

    **Arguments:** `rod` a `jaxrod.Rod`, or a tuple of rods for a scene of several; `u` `(3, n, n, n)` or
    `None`; `t` the time (a number or scalar array; default 0). Every stepper returns the state at
    t + Δt, so `t` is always an array. `key`: the random key of a thermal run (`jax.random.key(seed)`,
    `None` for a deterministic one): a step that draws noise splits it and returns the state with the
    new key, so the key is part of the state (it is saved with the frames, and a resumed run continues
    the same random stream: `docs/temperature.md`). `caches`: what the scene's terms keep from step to
    step of a run (`jaxrod.AbstractTerm.refresh`, one entry per term: `jaxrod.Contact`'s neighbour list),
    `None` outside a run; the run engine fills it (`jaxrod.Scene.refresh`). It is not saved: a resumed run
    builds it afresh.

    **Fields:** `rods` the rods as a tuple (of one for a single `Rod`), what every step works on;
    `several` (static) whether `rod` was given as a tuple; `state.rod` gives it back in that form, and
    a step returns its state in the form it was given (`evolved`). The drivers step the state in the
    form of `scene.rod`, so a stepper of your own sees `state.rod` as the user gave the scene's rod."""

    rods: tuple[Rod, ...]
    u: Float[Array, "3 n n n"] | None
    t: Float[Array, ""]
    key: Array | None = None
    caches: tuple | None = None
    several: bool = eqx.field(static=True, default=False)

    def __init__(self, rod, u=None, t=0.0, key=None, caches=None):
        self.rods = as_rods(rod)
        self.several = isinstance(rod, (tuple, list))
        self.u = u
        self.key = key
        self.caches = caches
        # a host number becomes a NumPy scalar of the rods' dtype (an array leaf like any other; a
        # device array here cost ~25 µs a State on the host, a NumPy one ~1 µs)
        self.t = np.asarray(t, self.rods[0].X.dtype) if isinstance(t, (int, float)) else t

    @property
    def rod(self) -> Rod | tuple[Rod, ...]:
        """The rod in the form it was given: a `jaxrod.Rod`, or the tuple of rods."""
        return form(self.several, self.rods)

    def evolved(self, rods: tuple[Rod, ...], u, t, key=_KEEP) -> State:
        """The state that follows this one, in its form: `rods` (a tuple aligned with `self.rods`), `u`
        and `t` (what a step returns), the random `key` (default: this state's) and this state's `caches`
        (the run engine refreshes them after the step)."""
        return State(form(self.several, rods), u, t, self.key if key is _KEEP else key, self.caches)

    def cached(self, caches) -> State:
        """This state with the terms' `caches` (`jaxrod.Scene.refresh`)."""
        return State(self.rod, self.u, self.t, self.key, caches)


def advance(rod, U, W, dt):
    """The rod moved for a time Δt at centerline velocities U `(Mx, 3)` and triad angular velocities
    W `(M, 3)`: Xⁿ + Δt U and exp(Δt W×)Dⁱ (Rodrigues, `jaxrod.rotate_triads`: orthonormal to
    round-off). For a tuple of rods (what the steps pass), U and W are tuples (or lists) aligned with it,
    and so is the result."""
    if isinstance(rod, tuple):
        return tuple(advance(r, u, w, dt) for r, u, w in zip(rod, U, W))
    return eqx.tree_at(lambda r: (r.X, r.D), rod, (rod.X + dt * U, rotate_triads(rod.D, dt * W)))
