"""Scenes: a rod, its moduli and the fluid it moves in (eqs. 93–101), and the static switches that decide
what the time step compiles.

A `Scene(rod, moduli, fluid)` is a pytree: the rod's configuration, the moduli and the fluid's physical
parameters (μ, ρ, drag coefficients) are array leaves, so `jax.grad` and `jax.vmap` act on them and
changing them does not recompile. What selects code is static:

| choice | where | what the step skips |
|---|---|---|
| `Stokes(grid, mu, delta)` | fluid model | no fluid state; one Stokes solve per stage (2 per step) |
| `NavierStokes(grid, rho, mu, delta)` | fluid model | — (the state includes u; one NS step per step) |
| `NavierStokes(..., advect=False)` | unsteady Stokes | the skew-symmetric advection S_h(u)u, both stages |
| `Dry(drag, rotational_drag)` | fluid model | every grid operation: local resistive drag only |
| `Scene(..., couples=False)` | couple exchange | the couple spreading ½∇_h×(−n δ_c) and the Ω interpolation |

With `couples=False` the fluid receives the forces only and each triad turns at the local rotational
drag response Ω = −τ/(8πμ a_r³) of its own couple τ = Σᵢ Dⁱ × ∂E/∂Dⁱ, with a_r the rotational radius of
the delta measured in `jaxrod.coupling.hydrodynamic` (the far-field vorticity of the flow no longer turns the
triads). The energy law keeps its sign: τ·Ω = −|τ|²/(8πμ a_r³) ≤ 0.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks
from ..rod.rod import Moduli, Rod, _is_concrete
from .fluids import AbstractFluid
from .state import as_rods, form


def _label(several: bool, name: str, i: int) -> str:
    """How a message names rod i's `name` (`"rod"`, `"moduli"`): `name[i]` in a scene of a tuple of
    rods, `name` for one rod."""
    return f"{name}[{i}]" if several else name


class Scene(eqx.Module):
    """One rod or several, their moduli, the fluid they move in and the energy terms that load them: the
    initial state and parameters of a simulation.

    **Arguments:**

    - `rod`: the initial `jaxrod.Rod` (closed or open), or a tuple of rods (each open or closed, of any
      node count) in one fluid. They spread into one field and are interpolated from it; their energies
      add, and they interact through the fluid and the terms (`jaxrod.Contact`).
    - `moduli`: `jaxrod.Moduli`, or a tuple of them, one per rod (one `Moduli` with several rods is
      used for every rod).
    - `fluid`: `Stokes`, `NavierStokes` or `Dry`.
    - `terms`: energy terms added to eq. (70) (`jaxrod.Contact`, `jaxrod.Tether`, `jaxrod.Motor`,
      `jaxrod.BodyForce`, `jaxrod.loads.terms.Clamp`, `jaxrod.loads.point.PointForce` and `PointCouple`,
      or a `jaxrod.AbstractTerm` of your own); their forces and couples come by AD
      with the elastic ones (`jaxrod.loads.total`). Default none: the scene of eq. (70) alone.
    - `couples` (static): exchange couples with the fluid (eqs. 95 and 98). `False` skips them (see the
      module docstring).
    - `u`: the initial velocity `(3, n, n, n)` for `NavierStokes` (default: fluid at rest), of the rod's
      dtype; must be discretely divergence-free in the grid's symbols (e.g. the output of
      `jaxrod.stokes_solve`; checked to √ε of its scale).

    A scene of one rod (not a tuple) and no terms compiles and runs exactly as before terms existed.

    **Fields.** The scene holds its rods and their moduli as tuples whatever the form given: `rods` and
    `moduli_list` (of one for a single rod), which every step, load and fluid model works on; `several`
    (static) records whether `rod` was given as a tuple. `scene.rod` and `scene.moduli` give them back in
    the form given: with a tuple of rods they are tuples, and so are a `jaxrod.Trajectory`'s `X`, `D`,
    `ds` and `closed`.

    **dtype.** A scene has one floating dtype, the rods': the moduli, the terms' and the fluid's
    coefficients are converted to it. A grid of another dtype (`Grid(..., dtype=...)`) raises `TypeError`
    naming both.

    **Raises:** `TypeError` for a rod, moduli, term or fluid of the wrong type, rods of different dtypes, or
    a grid of another dtype than the rod; `ValueError` naming the parameter for an empty tuple of rods, a
    tuple of moduli of another length, a rod outside the box [0, L)³, NaN or Inf in a rod or in `u`, a
    `u` of the wrong shape or not divergence-free, or a term that does not fit the rods (an index out of
    range, a `Contact` whose exclusion leaves no pair); `TypeError` for a `u` of another dtype.
    """

    rods: tuple[Rod, ...]
    moduli_list: tuple[Moduli, ...]
    fluid: AbstractFluid
    u: Float[Array, "3 n n n"] | None
    terms: tuple = ()
    couples: bool = eqx.field(static=True, default=True)
    several: bool = eqx.field(static=True, default=False)

    def __init__(
        self,
        rod: Rod | tuple[Rod, ...],
        moduli: Moduli | tuple[Moduli, ...],
        fluid: AbstractFluid,
        *,
        couples: bool = True,
        u=None,
        terms=(),
    ):
        from ..loads.terms import AbstractTerm

        several = isinstance(rod, (tuple, list))
        rods = as_rods(rod)
        if not rods:
            raise ValueError(
                "Scene: rod must be a jaxrod.Rod or a non-empty tuple of rods; got an empty tuple."
            )
        for i, r in enumerate(rods):
            _checks.instance("Scene", _label(several, "rod", i), r, Rod, "jaxrod.Rod")
        if isinstance(moduli, (tuple, list)):
            mods = tuple(moduli)
            if len(mods) != len(rods):
                raise ValueError(
                    f"Scene: moduli must be one jaxrod.Moduli or a tuple of one per rod ({len(rods)}); got a "
                    f"tuple of {len(mods)}."
                )
        else:
            mods = (moduli,) * len(rods)
        for i, m in enumerate(mods):
            _checks.instance("Scene", _label(several, "moduli", i), m, Moduli, "jaxrod.Moduli")
        _checks.instance(
            "Scene", "fluid", fluid, AbstractFluid, "fluid model (jaxrod.Stokes, NavierStokes or Dry)"
        )
        if isinstance(terms, AbstractTerm):
            terms = (terms,)
        if not isinstance(terms, (tuple, list)):
            raise TypeError(
                f"Scene: terms must be a tuple of energy terms (jaxrod.Contact, Tether, Motor, BodyForce); "
                f"got {type(terms).__name__} {_checks.show(terms)}."
            )
        for i, term in enumerate(terms):
            _checks.instance(
                "Scene", f"terms[{i}]", term, AbstractTerm, "jaxrod.AbstractTerm (an energy term)"
            )
        dtype = rods[0].X.dtype
        for i, r in enumerate(rods[1:], 1):
            if r.X.dtype != dtype:
                raise TypeError(
                    f"Scene: every rod must have one dtype; rod[0] is {dtype}, rod[{i}] is {r.X.dtype}."
                )
        grid = getattr(fluid, "grid", None)
        if grid is not None and jnp.dtype(grid.dtype) != dtype:
            raise TypeError(
                f"Scene: the rod is {dtype} but the fluid's grid is {jnp.dtype(grid.dtype)}; a scene has one "
                f"dtype. Build the grid with Grid(n, length, dtype=jnp.{dtype}) (or the rod in "
                f"{jnp.dtype(grid.dtype)})."
            )
        # One dtype, the rod's: the moduli and the fluid's coefficients follow it (a float32 rod with
        # moduli from Python floats under jax_enable_x64 is a float32 scene).
        cast = lambda x: x.astype(dtype) if eqx.is_array(x) and jnp.issubdtype(x.dtype, jnp.floating) else x
        mods = tuple(jax.tree.map(cast, m) for m in mods)
        terms = tuple(jax.tree.map(cast, term) for term in terms)
        if _is_concrete(rods):
            terms = tuple(term.prepare(rods) for term in terms)  # `AbstractTerm.prepare`, default itself
            for term in terms:
                term.check(rods, "Scene")
        self.rods, self.moduli_list, self.several = rods, mods, several
        self.fluid = jax.tree.map(cast, fluid)
        self.terms = terms
        self.couples = _checks.boolean("Scene", "couples", couples)
        self.u = self.fluid.initial_velocity(u, dtype)

    def __check_init__(self):
        rods = self.rods
        if not _is_concrete(rods):
            return
        for i, rod in enumerate(rods):
            name = _label(self.several, "rod", i)
            _checks.finite_values("Scene", f"{name}.X", rod.X)
            _checks.finite_values("Scene", f"{name}.D", rod.D)
            self.fluid.check_rod(rod)
        if self.u is not None:
            n = self.fluid.grid.n
            if self.u.shape != (3, n, n, n):
                raise ValueError(f"Scene: u must have shape (3, {n}, {n}, {n}); got {self.u.shape}.")
            _checks.finite_values("Scene", "u", self.u)
            _check_divergence_free(self.fluid.grid, self.u)

    @property
    def rod(self) -> Rod | tuple[Rod, ...]:
        """The initial rod in the form given: a `jaxrod.Rod`, or the tuple of rods (`several`)."""
        return form(self.several, self.rods)

    @property
    def moduli(self) -> Moduli | tuple[Moduli, ...]:
        """The moduli in the form of `rod`: one `jaxrod.Moduli`, or a tuple of one per rod."""
        return form(self.several, self.moduli_list)

    def gradient(self, rod, t=None):
        """`(∂E/∂X, Σᵢ Dⁱ × ∂E/∂Dⁱ)` of the total energy (eq. 70 of every rod plus the terms) at the
        configuration `rod` (the tuple of rods, as the steps pass it, or one `Rod`) and time `t`: two
        lists aligned with the rods (`jaxrod.loads.total.total_gradient`)."""
        from ..loads.total import total_gradient

        return total_gradient(as_rods(rod), self.moduli_list, self.terms, t)

    def potential(self, rod, t=None) -> Float[Array, ""]:
        """The total potential energy at `rod` and `t`: the elastic energy of every rod (eq. 70) plus the
        terms' (`jaxrod.loads.total.total_energy`)."""
        from ..loads.total import total_energy

        return total_energy(as_rods(rod), self.moduli_list, self.terms, t)

    def refresh(self, rods, caches=None) -> tuple | None:
        """The terms' caches at `rods` (a tuple) after a step of a run, one per term
        (`jaxrod.AbstractTerm.refresh`; `caches` those after the step before, `None` at the start), or
        `None` when no term keeps one."""
        old = (None,) * len(self.terms) if caches is None else caches
        new = tuple(term.refresh(rods, c) for term, c in zip(self.terms, old))
        return None if all(c is None for c in new) else new

    def cached(self, caches) -> Scene:
        """The scene whose terms evaluate their energies with `caches` (`refresh`;
        `jaxrod.AbstractTerm.with_cache`): itself for `None`."""
        if caches is None:
            return self
        terms = tuple(term.with_cache(c) for term, c in zip(self.terms, caches))
        return eqx.tree_at(lambda s: s.terms, self, terms)

    @property
    def passive(self) -> bool:
        """Whether every energy term is passive (`jaxrod.AbstractTerm.passive`): the scene's total energy
        can then only fall (the stability check of the runs)."""
        return all(term.passive for term in self.terms)

    @property
    def kind(self) -> str:
        """The fluid model's name: `"stokes"`, `"navier-stokes"` (or `"unsteady-stokes"` without advection),
        `"dry"`, or that of a model of your own."""
        return self.fluid.kind


def _check_divergence_free(grid, u) -> None:
    """`ValueError` unless the concrete `u` is discretely divergence-free on `grid`, in the grid's own
    symbols (those of the projection, `Grid.symbols`): max |Σⱼ dⱼ ûⱼ| ≤ √ε max|d| max|û| (ε of the
    dtype; a flow from `jaxrod.stokes_solve` or a step sits at round-off, ~ε)."""
    if _checks.is_traced(u):
        return
    d, _ = grid.symbols()
    uh = np.fft.rfftn(np.asarray(u, np.float64), axes=(1, 2, 3))
    div_hat = 1j * sum(np.asarray(d[j], np.float64) * uh[j] for j in range(3))  # ∇_h·u ↔ i d·û
    dmax = max(float(np.max(np.abs(np.asarray(dj, np.float64)))) for dj in d)
    scale = dmax * float(np.max(np.abs(uh)))
    if scale > 0 and float(np.abs(div_hat).max()) > np.sqrt(float(np.finfo(u.dtype).eps)) * scale:
        div = float(np.max(np.abs(np.fft.irfftn(div_hat, s=u.shape[1:], axes=(0, 1, 2)))))
        raise ValueError(
            "Scene: u must be discretely divergence-free (∇_h·u = 0, e.g. the output of "
            f"jaxrod.stokes_solve); got max |∇_h·u| = {div:.3g} against max |u|/h = "
            f"{float(np.max(np.abs(u))) / grid.h:.3g}."
        )


def centered(rod: Rod, length: float) -> Rod:
    """The rod translated so that its centroid is at the centre of the box [0, L)³."""
    X = rod.X - jnp.mean(rod.X, axis=-2, keepdims=True) + 0.5 * length
    return Rod(X, rod.D, rod.ds, closed=rod.closed)
