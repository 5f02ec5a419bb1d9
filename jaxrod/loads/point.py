"""Point loads as energy terms: a force on one centerline point (`PointForce`) and a couple on one triad
(`PointCouple`), constant or scaled in time by a profile.

Loads are energies here (`jaxrod.loads.terms`): the force on the centerline points is −∂E/∂X and the
couple on the triads is −Σᵢ Dⁱ × ∂E/∂Dⁱ (the variation δDⁱ = δθ × Dⁱ of a triad turned by the small
rotation vector δθ gives δE = δθ · Σᵢ Dⁱ × ∂E/∂Dⁱ, so the work −δE = N·δθ of a couple N, notes eq. 37;
the notes' applied force and couple densities f and n enter the balance laws, eqs. 84–85, as these
point values divided by Δs).

- **Force.** E = −F(t)·X_p: −∂E/∂X_p = F(t) on the point p and nothing elsewhere, exactly.
- **Couple.** A couple fixed in space has no potential on the rotation group (the work N·ω dt of a
  constant N about a varying axis is not a differential of the orientation), so the term is the
  potential whose couple is N at the reference orientation T of the triad (and, with a profile, N(t)):

      E = −½ N(t) · Σᵢ Tⁱ × Dⁱ.

  Then ∂E/∂Dⁱ = −½ N × Tⁱ, and the couple −Σᵢ Dⁱ × ∂E/∂Dⁱ = ½ Σᵢ Dⁱ × (N × Tⁱ) = ½[(Σᵢ Dⁱ·Tⁱ) N −
  Σᵢ Tⁱ (Dⁱ·N)]. For D = R T, R a rotation by the angle φ about â: Σᵢ Dⁱ·Tⁱ = tr R = 1 + 2 cos φ and
  Σᵢ Tⁱ (Dⁱ·N) = Rᵀ N, so the couple is ½[(1 + 2 cos φ) N − Rᵀ N] = N at φ = 0 and N + O(φ) near it;
  E = −sin φ (N·â) (Σᵢ Tⁱ × R Tⁱ = 2 sin φ â). It is the dead couple of linear elasticity: exact at the
  reference triad, and the couple for the small rotations of a clamped or stiff rod. The reference is
  the triad where the rod starts (`rod_at`) unless given.

**Time dependence.** `profile`, a callable of t returning a scalar (or a `(3,)` vector, multiplied
component-wise), scales the declared amplitude: F(t) = profile(t) F. It must be written in `jax.numpy`
(it is traced with the step). The amplitude is the declared parameter (`jaxrod.Parameter`; fitted and
swept by name, `"terms[k].force"`), the profile is static structure (a different function compiles
another program). With a profile the term's energy depends on t, so it does work on the rod: `passive`
is then `False` and the runs' energy-rise check is off for the scene (`jaxrod.AbstractTerm.passive`).
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks
from .._declare import Parameter
from ..rod.rod import Rod
from .terms import AbstractTerm, _check_range, _check_rod, _rod_index, _triad_array


def _placed(where: str, rod, rod_at, name: str, value, what: str) -> tuple[int, int]:
    """`(rod, index)`: the rod's index and an index into its `what` (`"centerline points"` or
    `"triads"`), which may be negative (counting from the end) when `rod_at`, the rod, is given."""
    rod = _rod_index(where, rod)
    if rod_at is not None:
        _checks.instance(where, "rod_at", rod_at, Rod, "jaxrod.Rod")
    i = _checks.integer(where, name, value)
    if rod_at is None:
        if i < 0:
            raise ValueError(f"{where}: a negative {name} ({i}) counts from the end: give rod_at=the rod.")
        return rod, i
    size = rod_at.X.shape[-2] if what == "centerline points" else rod_at.D.shape[-3]
    if not -size <= i < size:
        raise ValueError(
            f"{where}: {name} must be in [{-size}, {size - 1}] (rod_at has {size} {what}); got {i}."
        )
    return rod, i % size


def _profile(where: str, profile):
    """`profile` if it is `None` or a callable whose value at t = 0 is a scalar or a `(3,)` vector."""
    if profile is None:
        return None
    if not callable(profile):
        raise TypeError(
            f"{where}: profile must be a callable of t (e.g. lambda t: jnp.sin(t)) or None; got "
            f"{type(profile).__name__} {_checks.show(profile)}."
        )
    try:
        out = jax.eval_shape(profile, jax.ShapeDtypeStruct((), jnp.result_type(float)))
    except Exception as e:  # a callable of another signature, or not written in jax.numpy
        msg = " ".join(str(e).split())[:120]
        raise TypeError(
            f"{where}: profile must be a callable of one argument t, written in jax.numpy (it is traced "
            f"with the step); calling {_profile_name(profile)} with a traced t raised {type(e).__name__}: "
            f"{msg}"
        ) from None
    shape = tuple(getattr(out, "shape", ()))
    if shape not in ((), (3,)):
        raise ValueError(
            f"{where}: profile must return a scalar or a (3,) vector (it scales the load); got a value of "
            f"shape {shape} from {_profile_name(profile)}."
        )
    return profile


def _profile_name(profile) -> str:
    """A stable name of the profile for the file attributes (compared on resume)."""
    if profile is None:
        return "constant"
    return getattr(profile, "__qualname__", type(profile).__name__)


class _PointLoad(AbstractTerm):
    """What `PointForce` and `PointCouple` share: the profile and passivity."""

    profile: Callable | None = eqx.field(static=True)

    @property
    def passive(self) -> bool:
        """Constant in time (no profile): the term only stores energy."""
        return self.profile is None

    def scale(self, t):
        """profile(t), or 1 without a profile."""
        if self.profile is None:
            return 1.0
        return jnp.asarray(self.profile(jnp.asarray(0.0 if t is None else t)))


class PointForce(_PointLoad):
    """A force F(t) on one centerline point of a rod: E = −F(t)·X_p (module docstring).

    **Arguments:**

    - `point`: p, the centerline point (static; negative counts from the end with `rod_at`, so `-1` is
      the tip of an open rod).
    - `force`: F `(3,)` (an array leaf, the declared parameter).
    - `profile`: `None` (constant) or a callable t ↦ scalar (or `(3,)`), F(t) = profile(t) F.
    - `rod`: which rod (static; default 0); `rod_at`: a `jaxrod.Rod` for a negative `point`.

    **Raises:** `ValueError` naming the parameter for a force of another shape or non-finite, an index
    out of range; `TypeError` for a profile that is not callable.
    """

    force: Float[Array, " 3"]
    point: int = eqx.field(static=True)
    rod: int = eqx.field(static=True)

    parameters = (Parameter("force", shape=(3,), scaling=True),)

    def __init__(self, point: int, force, *, profile=None, rod: int = 0, rod_at: Rod | None = None):
        w = "PointForce"
        self.rod, self.point = _placed(w, rod, rod_at, "point", point, "centerline points")
        self.force = _checks.float_array(w, "force", force, None if rod_at is None else rod_at.X.dtype)
        self.profile = _profile(w, profile)

    def force_at(self, t) -> Float[Array, " 3"]:
        """F(t) = profile(t) F."""
        return self.scale(t) * self.force

    def energy(self, rods, t):
        X = rods[self.rod].X[self.point]
        return -jnp.sum(self.force_at(t).astype(X.dtype) * X)

    def check(self, rods, where):
        _check_rod(where, self.rod, rods)
        _check_range(
            where,
            "PointForce point",
            (self.point,),
            rods[self.rod].X.shape[-2],
            self.rod,
            "centerline points",
        )

    def attributes(self):
        return {
            **super().attributes(),
            "rod": self.rod,
            "point": self.point,
            "profile": _profile_name(self.profile),
        }


class PointCouple(_PointLoad):
    """A couple N(t) on one triad of a rod: E = −½ N(t)·Σᵢ Tⁱ × Dⁱ, which gives the couple N(t) when the
    triad is at its reference T and N + O(φ) when turned from it by φ (module docstring).

    **Arguments:**

    - `triad`: q, the triad (static; negative counts from the end with `rod_at`).
    - `couple`: N `(3,)`, torque (an array leaf, the declared parameter).
    - `reference`: T `(3, 3)`, the reference triad (rows; default: triad q of `rod_at`).
    - `profile`: `None` (constant) or a callable t ↦ scalar (or `(3,)`), N(t) = profile(t) N.
    - `rod`: which rod (static; default 0); `rod_at`: a `jaxrod.Rod` giving the reference.

    **Raises:** `ValueError` naming the parameter for a couple of another shape or non-finite, a
    reference that is not an orthonormal right-handed triad, an index out of range; `TypeError` for a
    profile that is not callable.
    """

    couple: Float[Array, " 3"]
    reference: Float[Array, "3 3"]
    triad: int = eqx.field(static=True)
    rod: int = eqx.field(static=True)

    parameters = (Parameter("couple", shape=(3,), scaling=True),)

    def __init__(
        self, triad: int, couple, *, reference=None, profile=None, rod: int = 0, rod_at: Rod | None = None
    ):
        w = "PointCouple"
        self.rod, self.triad = _placed(w, rod, rod_at, "triad", triad, "triads")
        if reference is None:
            if rod_at is None:
                raise ValueError(
                    "PointCouple: reference (3, 3), the triad's reference orientation, is needed (or give "
                    "rod_at=the rod)."
                )
            reference = rod_at.D[self.triad]
        self.reference = _triad_array(w, "reference", reference, 1)[0]
        self.couple = _checks.float_array(w, "couple", couple, self.reference.dtype)
        self.profile = _profile(w, profile)

    def couple_at(self, t) -> Float[Array, " 3"]:
        """N(t) = profile(t) N."""
        return self.scale(t) * self.couple

    def energy(self, rods, t):
        D = rods[self.rod].D[self.triad]
        T = self.reference.astype(D.dtype)
        return -0.5 * jnp.sum(self.couple_at(t).astype(D.dtype) * jnp.sum(jnp.cross(T, D), axis=0))

    def check(self, rods, where):
        _check_rod(where, self.rod, rods)
        _check_range(
            where, "PointCouple triad", (self.triad,), rods[self.rod].D.shape[-3], self.rod, "triads"
        )

    def attributes(self):
        return {
            **super().attributes(),
            "rod": self.rod,
            "triad": self.triad,
            "reference": np.asarray(self.reference, np.float64),
            "profile": _profile_name(self.profile),
        }
