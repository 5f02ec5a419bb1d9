"""Energy terms added to the elastic energy of eq. (70): tethers and clamps, motors, body forces (and
contact, `jaxrod.loads.contact`; point forces and couples, `jaxrod.loads.point`).

Every load of a scene is an energy. The total potential energy of a `Scene` is

    E_total(rods, t) = Σ_rods E_elastic(rod; moduli)  (eq. 70)  +  Σ_terms E_term(rods, t),

and the forces and couples on every rod come from it by automatic differentiation along the same path
as the elastic ones (`jaxrod.loads.total`): ∂E/∂X at the centerline points and Σᵢ Dⁱ × ∂E/∂Dⁱ at the
triads (eq. 37). No force is written by hand.

A term is an `eqx.Module` whose physical parameters are array leaves (so `jax.grad` and `jax.vmap` act
on them) and whose indices (which rod, which points) are static. It provides

- `parameters` (class attribute): its physical parameters, a tuple of `jaxrod.Parameter` (field,
  positivity, shape, fit scale, whether its energy is proportional to it), which the names
  `"terms[k].<field>"`, `fit`, `ensemble`, the construction checks and the file attributes read;
- `energy(rods, t)` (abstract): a scalar, from the tuple of the scene's rods (each a `jaxrod.Rod`) and
  the time t;
- `check(rods, where)`: raise `ValueError` on the host when it does not fit the rods (index ranges);
- `prepare(rods)`: the term with what needs the concrete initial rods fixed (`jaxrod.Contact`'s
  exclusion and capacity), called by the `Scene`; default the term itself;
- `refresh(rods, cache)` and `with_cache(cache)`: what it keeps from step to step of a run (default
  nothing; `jaxrod.Contact`'s neighbour list), and the term that uses it;
- `springs(rods)`: the largest point spring constants it adds, `(k, k_r)` (force per length and torque
  per angle), which the explicit stability estimate `jaxrod.stable_dt` adds to the rod's own;
- `energy_scales()`: the fields its energy is proportional to (default: the declared `scaling` ones);
- `attributes()`: its parameters as flat file attributes (default: `kind` and the declared ones).

| term | energy |
|---|---|
| `Tether(points, targets, stiffness)` | ½ k Σ_p |X_p − Y_p|² |
| `Tether(triads=..., target_triads=..., rotational_stiffness=k_r)` | ¼ k_r Σ_q Σᵢ |Dⁱ_q − Tⁱ_q|² |
| `Motor(triad, rate, stiffness)` | ¼ k_r Σᵢ |Dⁱ − Tⁱ(t)|², T(t) = exp(φ(t) â×) T(0), φ = ω t |
| `BodyForce(force)` | −Σ_p F·X_p w_p, w_p = Δs (½Δs at the ends of an open rod) |
| `Clamp(triad, stiffness, rotational_stiffness)` | ½ k |X(s_q) − Y|² + ¼ k_r Σᵢ |Dⁱ_q − Tⁱ|² |

Point forces and couples, constant or driven in time, are in `jaxrod.loads.point` (`PointForce`,
`PointCouple`).

**The rotational penalty.** For the rotation R = D Tᵀ taking the target triad to the triad, by an angle
φ, Σᵢ |Dⁱ − Tⁱ|² = 2(3 − tr R) = 4(1 − cos φ), so ¼ k_r Σᵢ |Dⁱ − Tⁱ|² = k_r (1 − cos φ) = ½ k_r φ² + O(φ⁴):
a torsional spring of constant k_r about the axis of R, smooth everywhere (its only stationary points are
φ = 0, the minimum, and φ = π).
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks, _declare
from .._declare import Parameter
from ..rod.rod import Rod
from ..rod.rotation import rotate_triads


class AbstractTerm(eqx.Module):
    """An energy term of a scene (module docstring). Subclasses define `energy` (abstract: a class
    without it cannot be built), declare their physical parameters in `parameters` (a tuple of
    `jaxrod.Parameter`, added to those of their bases) and may define `check`, `prepare`, `refresh` and
    `with_cache`, `springs`, `energy_scales` and `attributes`. The construction check
    (`__check_init__`) refuses a concrete parameter of another shape than declared, a non-finite one,
    or a non-positive one where declared positive, naming the class and the field."""

    parameters: ClassVar[tuple[Parameter, ...]] = ()
    passive: ClassVar[bool] = True
    """Whether the term only stores energy: its energy does not depend on `t`, so it does no work on the
    rods of its own. A scene whose terms are all passive has a total energy (elastic, terms' and the
    fluid's kinetic) that the dynamics can only dissipate, which the runs check frame by frame
    (`jaxrod.StabilityError`). A term driven in time (a motor, a load that depends on `t`) sets it
    `False`."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _declare.inherit(cls)

    def __check_init__(self):
        _declare.check_values(self)

    @abc.abstractmethod
    def energy(self, rods: tuple[Rod, ...], t) -> Float[Array, ""]:
        """The term's energy for the scene's rods (a tuple of `jaxrod.Rod`) at time `t`."""

    def check(self, rods: tuple[Rod, ...], where: str) -> None:
        """Raise `ValueError` unless the term applies to `rods` (called on the host with concrete rods)."""

    def prepare(self, rods: tuple[Rod, ...]) -> AbstractTerm:
        """The term with what needs the concrete rods fixed (called by the `Scene` with its initial
        rods, before `check`): here the term itself."""
        return self

    def refresh(self, rods: tuple[Rod, ...], cache=None):
        """What the term keeps from step to step of a run (`None`, the default: nothing), at `rods` after a
        step, from `cache`, the value after the step before (`None` at the start of a run: build it). The
        run engine calls it after every step (`jaxrod.integrate.engine.advance`) and hands the result to
        the next step's energies through `with_cache`; it must return one pytree structure whatever
        `cache` (`jaxrod.Contact`: its neighbour list, rebuilt when a point has moved too far). Not
        saved with the frames: a resumed run builds it afresh."""
        return None

    def with_cache(self, cache) -> AbstractTerm:
        """The term whose `energy` uses `cache` (from `refresh`); here the term itself. A term without a
        cache (the default) and every direct evaluation (`jaxrod.forces`, statics) use the term as built."""
        return self

    def springs(self, rods: tuple[Rod, ...]) -> tuple[float, float]:
        """`(k, k_r)`: the largest translational (force per length) and rotational (torque per angle)
        spring constants the term adds at a point (concrete values; 0 if none)."""
        return 0.0, 0.0

    def energy_scales(self) -> tuple[str, ...] | None:
        """The fields the term's energy is proportional to together (scaling them all by λ scales it by
        λ; `jaxrod.fit`'s identifiability rule): the declared parameters with `scaling=True`, or `None`
        when none is declared (the energy is then taken not to scale)."""
        return tuple(p.field for p in _declare.present(self) if p.scaling) or None

    def attributes(self) -> dict:
        """The term's parameters as flat file attributes, compared on resume: `kind` (the class name) and
        each declared parameter (a float, or a float64 array)."""
        out = {"kind": type(self).__name__}
        out.update((p.field, _declare.attribute(getattr(self, p.field))) for p in _declare.present(self))
        return out


def _rod_index(where: str, rod) -> int:
    return _checks.integer(where, "rod (index into the scene's rods)", rod, 0)


def _indices(where: str, name: str, value, distinct: bool = True) -> tuple[int, ...]:
    """A tuple of non-negative integer indices from an int or a sequence of ints; `distinct`: refuse one
    given twice (it would count twice: a spring of twice the stiffness, a force twice over)."""
    try:
        seq = list(np.atleast_1d(np.asarray(value)).ravel()) if not isinstance(value, int) else [value]
    except Exception:
        raise TypeError(f"{where}: {name} must be integer indices; got {_checks.show(value)}.") from None
    out = []
    for v in seq:
        if isinstance(v, (bool, np.bool_)) or not np.issubdtype(np.asarray(v).dtype, np.integer):
            raise TypeError(f"{where}: {name} must be integer indices; got {_checks.show(value)}.")
        if int(v) < 0:
            raise ValueError(f"{where}: {name} must be non-negative indices; got {_checks.show(value)}.")
        out.append(int(v))
    if distinct and len(set(out)) < len(out):
        twice = next(i for i in out if out.count(i) > 1)
        raise ValueError(
            f"{where}: {name} must be distinct indices; got {_checks.show(value)} (index {twice} more than "
            "once, which would count it twice)."
        )
    return tuple(out)


def _check_range(where: str, name: str, idx, size: int, rod: int, what: str):
    bad = [i for i in idx if i >= size]
    if bad:
        raise ValueError(
            f"{where}: {name} must be in [0, {size - 1}] (rod {rod} has {size} {what}); got {bad[0]}."
        )


def _check_rod(where: str, rod: int, rods):
    if rod >= len(rods):
        raise ValueError(
            f"{where}: terms must name rods in [0, {len(rods) - 1}] (the scene has {len(rods)} rods); got "
            f"{rod}."
        )


def _triad_array(where: str, name: str, value, count: int | None = None):
    """`(Q, 3, 3)` orthonormal right-handed triads (rows), checked like `jaxrod.Rod`'s."""
    T = _checks.float_array(where, name, value)
    if T.ndim == 2:
        T = T[None]
    if T.ndim != 3 or T.shape[-2:] != (3, 3) or (count is not None and T.shape[0] != count):
        want = f"({count}, 3, 3)" if count is not None else "(Q, 3, 3)"
        raise ValueError(f"{where}: {name} must have shape {want} (rows D¹, D², D³); got {tuple(T.shape)}.")
    if not _checks.is_traced(T):
        _checks.finite_values(where, name, T)
        Tn = np.asarray(T, np.float64)
        err = np.abs(np.einsum("qij,qkj->qik", Tn, Tn) - np.eye(3)).max()
        if err > max(1e-8, 100 * float(np.finfo(T.dtype).eps)):
            raise ValueError(
                f"{where}: {name} must be orthonormal right-handed triads; max |TTᵀ − I| = {err:.3g}."
            )
        det = np.linalg.det(Tn)
        if np.any(det < 0):
            q = int(np.flatnonzero(det < 0)[0])
            at = f"triad {q} of {name}" if T.shape[0] > 1 else name
            raise ValueError(
                f"{where}: {name} must be orthonormal right-handed triads (D¹ × D² = D³); {at} is "
                f"left-handed (det = {det[q]:.3g}): got {_checks.show(value)}. Flip the sign of one row."
            )
    return T


def rotational_penalty(D, T) -> Float[Array, ""]:
    """¼ Σ_q Σᵢ |Dⁱ_q − Tⁱ_q|² = Σ_q (1 − cos φ_q) for triads `D` and targets `T`, both `(Q, 3, 3)`
    (module docstring)."""
    return 0.25 * jnp.sum((D - T) ** 2)


class Tether(AbstractTerm):
    """Penalty springs tying chosen centerline points to target positions and chosen triads to target
    triads: IBAMR's target points, with rotation.

        E = ½ k Σ_p |X_p − Y_p|² + ¼ k_r Σ_q Σᵢ |Dⁱ_q − Tⁱ_q|²      (≈ ½ k_r φ_q² for small angles φ_q)

    **Arguments:**

    - `points`: centerline point indices of rod `rod` (an int or a sequence; static), and `targets`
      their target positions `(P, 3)` (default: the points' positions in `rod_at`, see below).
    - `stiffness`: k, force per length (> 0; an array leaf).
    - `triads`: triad indices (static), `target_triads` `(Q, 3, 3)` their targets (rows D¹, D², D³;
      default: as for `targets`), and `rotational_stiffness` k_r, torque per angle (> 0; an array leaf).
    - `rod`: which rod of the scene (static; default 0).
    - `rod_at`: a `jaxrod.Rod` whose points and triads give the default targets (the initial rod: a
      clamp where it starts).

    Either points or triads (or both) must be given. **Raises:** `ValueError` naming the parameter for
    empty, negative or out-of-range indices, targets of the wrong shape, non-orthonormal target triads
    or a non-positive stiffness.
    """

    targets: Float[Array, "P 3"] | None
    stiffness: Float[Array, ""]
    target_triads: Float[Array, "Q 3 3"] | None
    rotational_stiffness: Float[Array, ""]
    points: tuple[int, ...] = eqx.field(static=True)
    triads: tuple[int, ...] = eqx.field(static=True)
    rod: int = eqx.field(static=True)

    parameters = (
        Parameter("stiffness", positive=True, scaling=True),
        Parameter("rotational_stiffness", positive=True, scaling=True),
        Parameter("targets", shape=None),
    )

    def __init__(
        self,
        points=(),
        targets=None,
        stiffness=1.0,
        *,
        triads=(),
        target_triads=None,
        rotational_stiffness=1.0,
        rod: int = 0,
        rod_at: Rod | None = None,
    ):
        w = "Tether"
        self.rod = _rod_index(w, rod)
        self.points = _indices(w, "points", points)
        self.triads = _indices(w, "triads", triads)
        if not self.points and not self.triads:
            raise ValueError(
                "Tether: give points (with targets) or triads (with target_triads); got neither."
            )
        if rod_at is not None:
            _checks.instance(w, "rod_at", rod_at, Rod, "jaxrod.Rod")
        dtype = None if rod_at is None else rod_at.X.dtype
        if self.points:
            if targets is None:
                if rod_at is None:
                    raise ValueError("Tether: targets (P, 3) are needed for points (or give rod_at=the rod).")
                _check_range(w, "points", self.points, rod_at.X.shape[-2], self.rod, "centerline points")
                targets = rod_at.X[jnp.asarray(self.points)]
            Y = _checks.float_array(w, "targets", targets, dtype)
            Y = Y[None] if Y.ndim == 1 else Y
            if Y.shape != (len(self.points), 3):
                raise ValueError(
                    f"Tether: targets must have shape ({len(self.points)}, 3); got {tuple(Y.shape)}."
                )
            _checks.finite_values(w, "targets", Y)
            self.targets = Y
            dtype = Y.dtype
        else:
            self.targets = None
        if self.triads:
            if target_triads is None:
                if rod_at is None:
                    raise ValueError(
                        "Tether: target_triads (Q, 3, 3) are needed for triads (or give rod_at)."
                    )
                _check_range(w, "triads", self.triads, rod_at.D.shape[-3], self.rod, "triads")
                target_triads = rod_at.D[jnp.asarray(self.triads)]
            self.target_triads = _triad_array(w, "target_triads", target_triads, len(self.triads))
            dtype = dtype or self.target_triads.dtype
        else:
            self.target_triads = None
        self.stiffness = _checks.float_array(w, "stiffness", stiffness, dtype)
        self.rotational_stiffness = _checks.float_array(
            w, "rotational_stiffness", rotational_stiffness, dtype
        )

    def energy(self, rods, t):
        rod = rods[self.rod]
        E = jnp.zeros((), rod.X.dtype)
        if self.points:
            X = rod.X[jnp.asarray(self.points)]
            E = E + 0.5 * self.stiffness * jnp.sum((X - self.targets) ** 2)
        if self.triads:
            D = rod.D[jnp.asarray(self.triads)]
            E = E + self.rotational_stiffness * rotational_penalty(D, self.target_triads)
        return E

    def check(self, rods, where):
        _check_rod(where, self.rod, rods)
        r = rods[self.rod]
        _check_range(where, "Tether points", self.points, r.X.shape[-2], self.rod, "centerline points")
        _check_range(where, "Tether triads", self.triads, r.D.shape[-3], self.rod, "triads")

    def springs(self, rods):
        k = float(np.max(np.asarray(self.stiffness))) if self.points else 0.0
        kr = float(np.max(np.asarray(self.rotational_stiffness))) if self.triads else 0.0
        return k, kr

    def energy_scales(self):
        """The stiffness of the points and that of the triads, those of them the energy holds."""
        return (("stiffness",) if self.points else ()) + (("rotational_stiffness",) if self.triads else ())

    def attributes(self):
        # The declared parameters (the stiffnesses and the (P, 3) targets, so that resume compares the
        # targets too) and the indices.
        return {
            **super().attributes(),
            "rod": self.rod,
            "points": list(self.points),
            "triads": list(self.triads),
        }


class Clamp(AbstractTerm):
    """A clamp: one triad of a rod and its position held together, by a translational and a rotational
    spring, at a rod's end (`triad=0` or `triad=-1`) or at any node.

        E = ½ k |X(s_q) − Y|² + ¼ k_r Σᵢ |Dⁱ_q − Tⁱ|²      (≈ ½ k |X − Y|² + ½ k_r φ² for a small angle φ)

    X(s_q) = ½(X[q] + X[q+1]) (open rod; ½(X[q−1] + X[q]) closed) is the position of triad q, the
    midpoint of the edge it sees (`jaxrod.Rod.triad_points`), so the clamp holds the material point s_q
    in place and its cross-section (the triad) in orientation: the clamped boundary condition of a rod
    at s_q (position and frame prescribed), imposed by penalty. The rotational part is `Tether`'s
    (module docstring); `Clamp(q, k, k_r, rod_at=rod)` is `Tether` of the triad together with its point.

    **Arguments:**

    - `triad`: q, the clamped triad (static; negative counts from the end, so `-1` is the last).
    - `stiffness`: k, force per length (> 0; an array leaf); `rotational_stiffness`: k_r, torque per
      angle (> 0; an array leaf). Large against the loads (the clamp gives by load/k).
    - `target` `(3,)`, `target_triad` `(3, 3)`: where to hold them (default: the triad's position and
      triad in `rod_at`, the rod where it starts).
    - `rod`: which rod of the scene (static; default 0); `rod_at`: a `jaxrod.Rod` for the defaults and
      the negative index.

    **Raises:** `ValueError` naming the parameter for an index out of range, a target of another shape,
    a target triad that is not orthonormal and right-handed, or a non-positive stiffness.
    """

    target: Float[Array, " 3"]
    target_triad: Float[Array, "3 3"]
    stiffness: Float[Array, ""]
    rotational_stiffness: Float[Array, ""]
    triad: int = eqx.field(static=True)
    rod: int = eqx.field(static=True)

    parameters = (
        Parameter("stiffness", positive=True, scaling=True),
        Parameter("rotational_stiffness", positive=True, scaling=True),
        Parameter("target", shape=(3,)),
    )

    def __init__(
        self,
        triad: int = 0,
        stiffness=1.0,
        rotational_stiffness=1.0,
        *,
        target=None,
        target_triad=None,
        rod: int = 0,
        rod_at: Rod | None = None,
    ):
        w = "Clamp"
        self.rod = _rod_index(w, rod)
        q = _checks.integer(w, "triad", triad)
        if rod_at is not None:
            _checks.instance(w, "rod_at", rod_at, Rod, "jaxrod.Rod")
            M = rod_at.D.shape[-3]
            if not -M <= q < M:
                raise ValueError(f"Clamp: triad must be in [{-M}, {M - 1}] (rod_at has {M} triads); got {q}.")
            q = q % M
        elif q < 0:
            raise ValueError(f"Clamp: a negative triad ({q}) counts from the end: give rod_at=the rod.")
        self.triad = q
        if target is None or target_triad is None:
            if rod_at is None:
                raise ValueError(
                    "Clamp: target (3,) and target_triad (3, 3) are needed (or give rod_at=the rod, to hold "
                    "the triad where it starts)."
                )
        dtype = None if rod_at is None else rod_at.X.dtype
        Y = rod_at.triad_points()[q] if target is None else target
        self.target = _checks.float_array(w, "target", Y, dtype)
        dtype = self.target.dtype
        T = rod_at.D[q] if target_triad is None else target_triad
        self.target_triad = _triad_array(w, "target_triad", T, 1)[0].astype(dtype)
        self.stiffness = _checks.float_array(w, "stiffness", stiffness, dtype)
        self.rotational_stiffness = _checks.float_array(
            w, "rotational_stiffness", rotational_stiffness, dtype
        )

    def energy(self, rods, t):
        rod = rods[self.rod]
        X = rod.triad_points()[self.triad]
        D = rod.D[self.triad]
        return 0.5 * self.stiffness * jnp.sum((X - self.target) ** 2) + self.rotational_stiffness * (
            rotational_penalty(D[None], self.target_triad[None])
        )

    def check(self, rods, where):
        _check_rod(where, self.rod, rods)
        _check_range(where, "Clamp triad", (self.triad,), rods[self.rod].D.shape[-3], self.rod, "triads")

    def springs(self, rods):
        # the point spring k acts on the midpoint of two points: its Hessian in them has the largest
        # eigenvalue k/2 (both moving together), a point spring of k/2
        return 0.5 * float(np.max(np.asarray(self.stiffness))), float(
            np.max(np.asarray(self.rotational_stiffness))
        )

    def attributes(self):
        return {
            **super().attributes(),
            "rod": self.rod,
            "triad": self.triad,
            "target_triad": np.asarray(self.target_triad, np.float64),
        }


class Motor(AbstractTerm):
    """A target triad that turns at a prescribed rate about a fixed axis, held to a triad of a rod by a
    rotational spring: it drives the rod (a flagellum or cilium at its base).

        T(t) = exp(φ(t) â×) T₀,   φ(t) = ω t,   E = ¼ k_r Σᵢ |Dⁱ − Tⁱ(t)|²   (≈ ½ k_r |angle(D, T)|²)

    **Arguments:**

    - `triad`: the driven triad's index (static).
    - `rate`: ω, the rotation rate (rad per time; an array leaf, any sign: positive is right-handed
      about `axis`).
    - `stiffness`: k_r, torque per angle (> 0; an array leaf).
    - `axis`: the rotation axis (3,) (normalized here; default: D³ of `initial`, the rod's tangent).
    - `initial`: T₀ `(3, 3)`, the target at t = 0 (default: the triad of `rod_at`).
    - `rod`: which rod (static, default 0); `rod_at`: a `jaxrod.Rod` giving the defaults.

    The motor applies the couple that turns the triad at ω against the rod and the fluid. Together with a
    `Tether` of the base point it is a clamped, rotating base. A steady state has the triad lagging the
    target by the angle φ_lag with k_r sin φ_lag = the resisting torque, so k_r sets how stiff the drive is.
    """

    rate: Float[Array, ""]
    stiffness: Float[Array, ""]
    axis: Float[Array, " 3"]
    initial: Float[Array, "3 3"]
    triad: int = eqx.field(static=True)
    rod: int = eqx.field(static=True)

    passive: ClassVar[bool] = False  # its target turns with t: it does work on the rod
    parameters = (Parameter("rate"), Parameter("stiffness", positive=True, scaling=True))

    def __init__(
        self, triad: int = 0, rate=1.0, stiffness=1.0, *, axis=None, initial=None, rod: int = 0, rod_at=None
    ):
        w = "Motor"
        self.rod = _rod_index(w, rod)
        self.triad = _checks.integer(w, "triad", triad, 0)
        if rod_at is not None:
            _checks.instance(w, "rod_at", rod_at, Rod, "jaxrod.Rod")
            _check_range(w, "triad", (self.triad,), rod_at.D.shape[-3], self.rod, "triads")
        if initial is None:
            if rod_at is None:
                raise ValueError(
                    "Motor: initial (3, 3), the target triad at t = 0, is needed (or give rod_at)."
                )
            initial = rod_at.D[self.triad]
        self.initial = _triad_array(w, "initial", initial, 1)[0]
        dtype = self.initial.dtype
        a = self.initial[2] if axis is None else _checks.float_array(w, "axis", axis, dtype)
        if a.shape != (3,):
            raise ValueError(f"Motor: axis must have shape (3,); got {tuple(a.shape)}.")
        if not _checks.is_traced(a):
            _checks.finite_values(w, "axis", a)
            if not np.linalg.norm(np.asarray(a)) > 0:
                raise ValueError("Motor: axis must be a non-zero vector; got [0, 0, 0].")
        self.axis = a / jnp.linalg.norm(a)
        self.rate = _checks.float_array(w, "rate", rate, dtype)
        self.stiffness = _checks.float_array(w, "stiffness", stiffness, dtype)

    def target(self, t) -> Float[Array, "3 3"]:
        """T(t) = exp(ω t â×) T₀, the target triad at time t (rows)."""
        return rotate_triads(self.initial[None], (self.rate * t * self.axis)[None])[0]

    def energy(self, rods, t):
        D = rods[self.rod].D[self.triad]
        return self.stiffness * rotational_penalty(D[None], self.target(t)[None])

    def check(self, rods, where):
        _check_rod(where, self.rod, rods)
        _check_range(where, "Motor triad", (self.triad,), rods[self.rod].D.shape[-3], self.rod, "triads")

    def springs(self, rods):
        return 0.0, float(np.max(np.asarray(self.stiffness)))

    def attributes(self):
        return {
            **super().attributes(),
            "rod": self.rod,
            "triad": self.triad,
            "axis": [float(v) for v in np.asarray(self.axis).ravel()[:3]],
        }


def point_weights(rod: Rod) -> Float[Array, " Mx"]:
    """The arclength w_p of each centerline point: Δs for a closed rod; for an open rod Δs inside and
    ½Δs at the two end points, so that Σ w_p = MΔs, the rod's length (the trapezoidal rule)."""
    Mx = rod.X.shape[-2]
    w = jnp.full((Mx,), 1.0, rod.X.dtype) * rod.ds
    if not rod.closed:
        w = w.at[0].multiply(0.5).at[-1].multiply(0.5)
    return w


class BodyForce(AbstractTerm):
    """A uniform force per unit length F on rods (gravity less buoyancy, per length): the potential
    E = −Σ_p F·X_p w_p (`point_weights`: Δs per point, ½Δs at the ends of an open rod), so the total
    force on a rod is F times its length.

    **Arguments:** `force` `(3,)` (an array leaf); `rods`: which rods (static; default all).

    In the periodic box of `Stokes` and `NavierStokes` the mean of the spread force density is not
    transmitted (its k = 0 mode has no solution, `jaxrod.stokes_solve`): the fluid then carries a uniform
    back-flow that balances the net force, as the fluid around a sedimenting array does. With `Dry` the rod
    drifts at U = F/ζ.
    """

    force: Float[Array, " 3"]
    rods: tuple[int, ...] | None = eqx.field(static=True)

    parameters = (Parameter("force", shape=(3,), scaling=True),)

    def __init__(self, force, *, rods=None):
        f = _checks.float_array("BodyForce", "force", force)
        if f.shape != (3,):
            raise ValueError(f"BodyForce: force must have shape (3,); got {tuple(f.shape)}.")
        self.force = f
        self.rods = None if rods is None else _indices("BodyForce", "rods", rods)
        if self.rods == ():
            raise ValueError(
                "BodyForce: rods must name at least one rod (or be None, for all rods); got () (the force "
                "would act on nothing)."
            )

    def _chosen(self, rods):
        return range(len(rods)) if self.rods is None else self.rods

    def energy(self, rods, t):
        E = jnp.zeros((), rods[0].X.dtype)
        for i in self._chosen(rods):
            r = rods[i]
            E = E - jnp.sum((r.X @ self.force.astype(r.X.dtype)) * point_weights(r))
        return E

    def check(self, rods, where):
        for i in self._chosen(rods):
            _check_rod(where, i, rods)
