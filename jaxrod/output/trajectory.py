"""`Trajectory`: the saved frames of a simulation."""

from __future__ import annotations

import operator

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..rod.rod import Rod
from ..scene.state import form, tuple_of

# The fields that hold one entry per rod of a scene of several (tuples).
PER_ROD_FIELDS = ("X", "D")


def _index(where: str, name: str, i, size: int) -> int:
    """`i` as an index into `size` items (negative from the end), or `TypeError`/`IndexError`."""
    try:
        k = operator.index(i)
    except TypeError:
        raise TypeError(f"{where}: {name} must be an integer; got {i!r}.") from None
    if isinstance(i, bool) or not -size <= k < size:
        raise IndexError(f"{where}: {name} must be in [{-size}, {size - 1}]; got {k}.")
    return k


class Trajectory(eqx.Module):
    """Saved frames of `jaxrod.simulate` (or `jaxrod.load`).

    **Fields:** `t` `(T,)`; `X` `(T, Mx, 3)` centerline points; `D` `(T, M, 3, 3)` triads; `energy` `(T,)`
    the potential energy: the elastic energy of eq. (70) plus the scene's energy terms (contact, tethers,
    motors, body forces) at each frame's time; `kinetic_energy` `(T,)` the fluid's ½ρΣ|u|²h³ (zeros for
    `Stokes` and `Dry`); `step` `(T,)` the step index of each frame; `u` the final fluid velocity
    `(3, n, n, n)` (`NavierStokes`; `None` otherwise); `ds` and `closed` of the rod.

    **Several rods.** For a scene of a tuple of rods, `X`, `D`, `ds` and `closed` are tuples with one
    entry per rod (each as above), `rod(i)` is a tuple of rods, and `part(j)` is the single-rod
    trajectory of rod j (with the shared `t`, `energy`, `kinetic_energy`), which the diagnostics
    (`jaxrod.diagnostics`) take.
    """

    t: Float[Array, " T"]
    X: Float[Array, "T Mx 3"] | tuple
    D: Float[Array, "T M 3 3"] | tuple
    energy: Float[Array, " T"]
    kinetic_energy: Float[Array, " T"]
    step: Array
    ds: Float[Array, ""] | tuple
    u: Float[Array, "3 n n n"] | None = None
    closed: bool | tuple = eqx.field(static=True, default=True)

    def __check_init__(self):
        """Every field with the frames of `t`: `energy`, `kinetic_energy`, `step` of the shape of `t`, `X`
        and `D` (each rod's) with it as their leading axes; for several rods `D`, `ds` and `closed`
        tuples of as many rods as `X`. Shapes only, so it holds under `jit` and `vmap` too."""
        T = tuple(np.shape(self.t))
        if len(T) not in (1, 2):
            raise ValueError(
                f"Trajectory: t must have shape (T,) (or (B, T) for an ensemble); got shape {T}."
            )
        several = isinstance(self.X, tuple)
        if several:
            for name in ("D", "ds", "closed"):
                v = getattr(self, name)
                if not isinstance(v, tuple) or len(v) != len(self.X):
                    got = f"a tuple of {len(v)}" if isinstance(v, tuple) else f"{type(v).__name__}"
                    raise ValueError(
                        f"Trajectory: X is a tuple of {len(self.X)} rods, so {name} must be a tuple of "
                        f"{len(self.X)} too; got {got}."
                    )
        for name in ("energy", "kinetic_energy", "step"):
            shape = tuple(np.shape(getattr(self, name)))
            if shape != T:
                raise ValueError(f"Trajectory: {name} must have the shape of t, {T}; got {shape}.")
        for name in PER_ROD_FIELDS:
            for j, v in enumerate(tuple_of(several, getattr(self, name))):
                shape = tuple(np.shape(v))
                if shape[: len(T)] != T:
                    which = f"{name}[{j}]" if several else name
                    raise ValueError(
                        f"Trajectory: {which} must have the frames of t, {T}, as its leading axes; got shape "
                        f"{shape}."
                    )

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def rod(self, i: int = -1) -> Rod:
        """The `jaxrod.Rod` of frame `i` (default: the last); a tuple of rods for several rods."""
        T = len(self)
        if np.ndim(self.t) != 1:
            raise ValueError(
                f"Trajectory.rod: an ensemble trajectory (t of shape {np.shape(self.t)}); take a member "
                "first, tr.member(i)."
            )
        i = _index("Trajectory.rod", "frame index i", i, T)
        rods = tuple(
            Rod(jnp.asarray(X[i]), jnp.asarray(D[i]), ds, closed=c) for X, D, ds, c in self._per_rod()
        )
        return form(self.several, rods)

    @property
    def several(self) -> bool:
        """Whether this is the trajectory of several rods (`X`, `D`, `ds`, `closed` are tuples)."""
        return isinstance(self.X, tuple)

    def _per_rod(self) -> tuple:
        """`(X, D, ds, closed)` of each rod, a tuple with one entry per rod (of one for a single rod)."""
        fields = (tuple_of(self.several, v) for v in (self.X, self.D, self.ds, self.closed))
        return tuple(zip(*fields))

    @property
    def n_rods(self) -> int:
        """The number of rods."""
        return len(self._per_rod())

    def part(self, j: int) -> Trajectory:
        """The trajectory of rod `j` alone (the same times, energies and fluid velocity): a single-rod
        `Trajectory`. For a single-rod trajectory, `part(0)` equals it."""
        j = _index("Trajectory.part", "rod index j", j, self.n_rods)
        X, D, ds, closed = self._per_rod()[j]
        return Trajectory(
            t=self.t,
            X=X,
            D=D,
            energy=self.energy,
            kinetic_energy=self.kinetic_energy,
            step=self.step,
            ds=ds,
            u=self.u,
            closed=closed,
        )

    def member(self, i: int) -> Trajectory:
        """Member `i` of an ensemble trajectory (`jaxrod.ensemble`: every array has a leading batch axis)."""
        if np.ndim(self.t) != 2:
            raise ValueError(
                f"Trajectory.member: this is one run's trajectory (t of shape {np.shape(self.t)}), not an "
                "ensemble's (t of shape (B, T)); its frames are tr.rod(i)."
            )
        B = int(np.shape(self.t)[0])
        i = _index("Trajectory.member", "member index i", i, B)
        return jax.tree.map(lambda x: x[i], self)

    @property
    def total_energy(self) -> Float[Array, " T"]:
        """Elastic plus fluid kinetic energy."""
        return self.energy + self.kinetic_energy


def of_rods(frames: dict, ds: tuple, closed: tuple, several: bool, u=None) -> Trajectory:
    """A `Trajectory` from frames whose `X` and `D` are tuples, one entry per rod (as a run steps them,
    or a file holds them), with `t`, `step`, `energy`, `kinetic_energy`, and each rod's `ds` and
    `closed`: the one conversion to the trajectory's form, tuples for a scene of a tuple of rods
    (`several`), the single entries for one rod."""
    one = lambda values: form(several, values)
    return Trajectory(
        t=frames["t"],
        X=one(frames["X"]),
        D=one(frames["D"]),
        energy=frames["energy"],
        kinetic_energy=frames["kinetic_energy"],
        step=frames["step"],
        ds=one(ds),
        u=u,
        closed=one(closed),
    )


def concatenate(parts: list[dict], ds: tuple, closed: tuple, several: bool, u=None) -> Trajectory:
    """A `Trajectory` (`of_rods`) from host chunks: dicts of NumPy arrays with the field names, `X` and
    `D` tuples of one array per rod."""

    def cat(k):
        if not parts:
            return tuple(np.zeros((0,)) for _ in closed) if k in ("X", "D") else np.zeros((0,))
        return jax.tree.map(lambda *xs: np.concatenate(xs), *[p[k] for p in parts])

    keys = ("t", "X", "D", "energy", "kinetic_energy", "step")
    return of_rods({k: cat(k) for k in keys}, ds, closed, several, u)
