"""The fluid models of a `Scene`, each the owner of its part of the time step.

| model | state | one stage | explicit step (`step`) |
|---|---|---|---|
| `Stokes(grid, mu, delta)` | the rod | spread → `jaxrod.stokes_solve` → interpolate | midpoint (2 solves) |
| `NavierStokes(grid, rho, mu, delta)` | the rod and u | spread → `jaxrod.navier_stokes_step` | Lai–Peskin |
| `Dry(drag, rotational_drag)` | the rod | local drag, no grid | midpoint |
| `FreeSpace(mu, epsilon, wall=None)` | the rod | regularized Stokeslet and rotlet sums | midpoint |

Each quasi-static model takes a temperature `kT` (**Temperature** below).

A model is an `eqx.Module` whose physical parameters are array leaves. Besides them it provides what
the steppers and drivers ask of it, so that adding a model means adding one class:

- `parameters` (class attribute): its physical parameters, a tuple of `jaxrod.Parameter` (field,
  positivity, shape, fit scale, whether it scales the mobility), which the parameter names, `fit`,
  `ensemble`, the construction checks and the file attributes read (`jaxrod._declare`);
- `quasi_static` (class attribute): the state is the rod alone and `rates(scene, rod, t)` gives its
  velocities, (U, Ω) = −M ∂E (`rod` in the form of `scene.rod`: one `Rod`, or a tuple); the steppers
  that need only rates (`jaxrod.RKC`, `jaxrod.Adaptive`) accept exactly these models. Inside, the steps
  work on the tuple of rods (`AbstractQuasiStatic._velocities`, which calls a model's own `rates` with
  the form of `scene.rod`);
- `initial_velocity(u, dtype)`: the fluid part of the initial state (`None` for the quasi-static models);
- `step(scene, state, dt)`: the model's explicit second-order step (`jaxrod.Midpoint`);
- `stable_dt(scene)`: the estimated stability limit of that step (derived in `jaxrod.timestep`);
- `kind`, `attributes()`: the name and the parameters written to files (and compared on resume; by
  default the declared parameters);
- `checkpoint_every`: the default checkpoint segment of `jaxrod.solve`'s gradient;
- `check_rod(rod)`: what the model requires of the rod (inside the periodic box for the grid models,
  above the wall for `FreeSpace`);
- `flow(scene, rods, points, t, u)`: the fluid velocity at any points (`jaxrod.flow`), where the model
  has a velocity field.

**Schemes** (all formally second order in Δt):

- `Stokes`, `Dry`: the explicit midpoint rule on the rod, with the triads on the rotation group (the
  second-order Runge–Kutta–Munthe-Kaas method, Munthe-Kaas, BIT 38:92, 1998; Iserles et al., Acta Numerica
  9, 2000): rates (U⁰, Ω⁰) at (Xⁿ, Dⁿ); X* = Xⁿ + ½Δt U⁰, D* = exp(½Δt Ω⁰)Dⁿ; rates (U*, Ω*) at (X*, D*);
  Xⁿ⁺¹ = Xⁿ + Δt U*, Dⁿ⁺¹ = exp(Δt Ω*)Dⁿ. Two Stokes solves per step.
- `NavierStokes`: the formally second-order IB scheme of Lai & Peskin (J. Comput. Phys. 160:705, 2000)
  and Peskin (Acta Numerica 11:479, 2002), in this variant: the rod to the midpoint with the velocity of
  uⁿ (X^{n+½} = Xⁿ + ½Δt U(uⁿ, Xⁿ), D^{n+½} likewise); forces and couples at the midpoint configuration;
  the fluid by `jaxrod.navier_stokes_step` (Crank–Nicolson viscosity, midpoint advection) with that
  force; then Xⁿ⁺¹ = Xⁿ + Δt U(½(uⁿ + uⁿ⁺¹), X^{n+½}), Dⁿ⁺¹ = exp(Δt Ω(½(uⁿ + uⁿ⁺¹), X^{n+½}))Dⁿ.

Forces and couples come from the energy by automatic differentiation (`jaxrod.energy_gradient`); the
fluid receives −∂E/∂X at the centerline points and −τ at the triad points, spread with δ_c (eq. 98,
`jaxrod.coupling.exchange`); the centerline moves with the interpolated velocity (eq. 93) and the triads
turn with the interpolated ½∇_h × u (eqs. 94–95) by exact rotations, so they stay orthonormal to
round-off. The schemes are explicit in the elastic forces, so Δt is limited by the stiffest rod mode.

With `Scene(..., couples=False)` the fluid receives the forces only and each triad turns at the local
rotational drag response Ω = −τ/(8πμ a_r³) of its own couple, with a_r the rotational radius of the
delta measured in `jaxrod.coupling.hydrodynamic` (`ROTATIONAL_RADIUS`).

**Temperature** (`docs/temperature.md`). `Dry`, `Stokes` and `FreeSpace` declare `kT` (≥ 0, an array
leaf); `temperature()` returns it (`None` for a model without noise: `NavierStokes` refuses kT > 0).
A quasi-static model at kT > 0 provides `noise_source(scene, rods, key, draws)` (standard normals in its
own layout) and `noise(scene, rods, ξ)` = √(2kT) B ξ with B Bᵀ = M, its mobility, and may fuse the noise
with the drift (`_noisy_velocities`: `Stokes` adds a random stress to the spread force of the same
solve, `thermal_solve`). With a random key in the state the midpoint step becomes the midpoint scheme of
Delong, Balboa Usabiaga, Delgado-Buscalioni, Griffith & Donev (J. Chem. Phys. 140:134110, 2014):

    X* = Xⁿ + ½Δt A(Xⁿ) + √(Δt/2) B(Xⁿ) ξ₁,   Xⁿ⁺¹ = Xⁿ + Δt A(X*) + √(Δt/2) B(X*)(ξ₁ + ξ₂),

A = −M ∂E the deterministic velocity, ξ₁, ξ₂ independent (the Brownian increments of the first half step
and of the whole step), the triads turned by exact rotations of the angular parts. Evaluating the noise
at the midpoint gives the drift kT (∂B)B of a configuration-dependent mobility; weak order 2 for
additive noise (`Dry`), 1 otherwise.
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh
from jaxtyping import Array, Float

from .. import _checks, _declare, _memory
from .._declare import Parameter
from ..coupling.delta import Delta
from ..coupling.exchange import forcing, rod_velocities, velocities_at
from ..coupling.ib import interpolate
from ..fluid.grid import Grid, project_hat
from ..fluid.navier_stokes import kinetic_energy, navier_stokes_step
from ..fluid.sharding import Slabs, mesh_of
from ..fluid.stokes import stokes_solve
from ..rod.rod import Rod
from .state import State, advance, as_rods, form, tuple_of

# a_r / c of the 4-point kernels for c/h = 1, 2, 3, measured by
# `jaxrod.coupling.hydrodynamic.rotational_radius` for the Peskin kernel ("peskin4"; sub-grid spread
# < 0.6 %) and used for the cosine kernel too. Beyond c/h = 3 the 3h value is used.
ROTATIONAL_RADIUS = {"peskin4": (1.848, 1.704, 1.677), "cosine": (1.848, 1.704, 1.677)}

# The stability constants of the explicit steps (derivation in `jaxrod.timestep`), fitted to
# scripts/validation/stability_limits.py (Peskin 4-point kernel, c = h and c = 2h; b from 5.4 to 5400, a from
# 0.3 to 3, Δs/h from 0.26 to 1.05, μ 0.01 and 0.1; see scripts/results/stability_limits.json). Measured
# limit / estimate over those cases: Stokes 1.00-1.13 (the limit falls as c^2.1 from n = 16 to 32 at c = h, so
# far finer grids may sit a few per cent below the estimate), NS 1.01-1.05, Dry (derived, not fitted)
# 0.99-1.01.
STOKES_CB = 0.0196
NS_C = 10.0


def _max(x) -> float:
    return float(np.max(np.asarray(x)))


def _min(x) -> float:
    return float(np.min(np.asarray(x)))


def effective_moduli(scene) -> tuple[float, float]:
    """`(a, b)`: the largest bend/twist and shear/stretch moduli of the scene's rods, raised by the point
    springs of its terms (`AbstractTerm.springs`), for the explicit stability estimates.

    The stiffest stretch mode of a rod of springs b/Δs has the rate 4b/Δs per unit drag (alternating
    displacements); a point spring k at a node adds k, which is the same as raising b to b + kΔs/4.
    Likewise a rotational spring k_r raises a to a + k_rΔs/4. Taking the sum at one node is the worst
    case (the spring sits where the mode is largest)."""
    a = max(_max(m.a) for m in scene.moduli_list)
    b = max(_max(m.b) for m in scene.moduli_list)
    if scene.terms:
        rods = scene.rods
        ds = max(_max(r.ds) for r in rods)
        springs = [term.springs(rods) for term in scene.terms]
        k, kr = sum(s[0] for s in springs), sum(s[1] for s in springs)
        a, b = a + kr * ds / 4, b + k * ds / 4
    return a, b


class AbstractFluid(eqx.Module):
    """The fluid model of a `Scene`: `Stokes`, `NavierStokes`, `Dry`, or a subclass of your own (see the
    module docstring for what a model provides).

    A subclass must define `step` and `stable_dt` (abstract: a class without them cannot be built;
    `AbstractQuasiStatic` defines `step` from `rates`). It declares its physical parameters in
    `parameters`, a tuple of `jaxrod.Parameter`, added to those of its bases; the construction check
    (`__check_init__`) refuses a concrete value of another shape than declared, a non-finite one, or a
    non-positive one where declared positive, naming the class and the field.
    """

    parameters: ClassVar[tuple[Parameter, ...]] = ()
    quasi_static: ClassVar[bool] = False
    checkpoint_every: ClassVar[int] = 4

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _declare.inherit(cls)

    def __check_init__(self):
        _declare.check_values(self)

    @property
    def kind(self) -> str:
        """The model's name in files and messages."""
        return type(self).__name__.lower()

    def initial_velocity(self, u, dtype):
        """The fluid part of the initial state from `Scene(..., u=u)`: `None` here (no fluid state)."""
        if u is not None:
            raise ValueError(
                f"Scene: u is the initial velocity of a NavierStokes scene; got {type(self).__name__}."
            )
        return None

    def check_rod(self, rod: Rod) -> None:
        """Raise `ValueError` if the model cannot hold `rod` (called with concrete values)."""

    def rates(self, scene, rod: Rod, t=None):
        """(U, Ω) of `rod` at time `t`, `(Mx, 3)` and `(M, 3)` (tuples for a tuple of rods): defined by
        the quasi-static models (abstract in `AbstractQuasiStatic`)."""
        raise TypeError(
            f"rates: defined for the quasi-static models (Stokes, Dry); got {type(self).__name__}."
        )

    @abc.abstractmethod
    def step(self, scene, state: State, dt) -> State:
        """One explicit second-order step Δt of `state` (module docstring)."""

    @abc.abstractmethod
    def stable_dt(self, scene) -> float:
        """The estimated stability limit of `step` (concrete parameters; `jaxrod.timestep`)."""

    def flow(self, scene, rods: tuple[Rod, ...], points, t, u=None):
        """The fluid velocity at `points` `(P, 3)` (what `jaxrod.flow` returns): for the rods' loads at
        time `t` in a quasi-static model, or interpolated from the velocity field `u` of the fluid's
        state. A model without a velocity field raises `TypeError` (here, the default)."""
        raise TypeError(
            f"flow: the fluid model {type(self).__name__} has no velocity field (it defines no flow); "
            "jaxrod.flow is defined for Stokes, NavierStokes, FreeSpace and models that define flow()."
        )

    def temperature(self):
        """kT, the thermal energy of the model's noise (an array leaf, ≥ 0), or `None` for a model that has
        no thermal noise (here, the default). The models that have it declare `kT` as a parameter and
        draw the noise in their step (`AbstractQuasiStatic`, `docs/temperature.md`)."""
        return getattr(self, "kT", None) if _declare.find(self, "kT") is not None else None

    def kinetic_energy(self, state: State) -> Float[Array, ""]:
        """The fluid's kinetic energy in `state`: 0 without a fluid state."""
        return jnp.zeros((), state.rods[0].X.dtype)

    def resolution(self) -> float:
        """The smallest length the model resolves: `inf` here (no grid); a grid model returns its spacing
        h (`Stokes`, `NavierStokes`). The runs' stability check refuses a step in which a point moves
        farther than this or its rod's Δs (`jaxrod.integrate.engine.frame_checks`)."""
        return math.inf

    def energy_slack(self, kinetic_before, kinetic_after):
        """How far the total energy of a passive run may rise between two frames beyond round-off, from
        the fluid's kinetic energy at both (`kinetic_energy`): their sum. For the quasi-static models
        that is 0 (their discrete energy falls, `docs/time-stepping.md`); the Lai–Peskin step of
        `NavierStokes` exchanges energy between rod and fluid with an O(Δt³) error per step that the
        viscous loss need not cover while the fluid starts from rest, measured below 0.1 of this sum in
        stable runs and far above it once a run is unstable (`scripts/bench/bench_stability.py`)."""
        return kinetic_before + kinetic_after

    def mobility_scales(self) -> tuple[str, ...]:
        """The fields of the declared parameters with `scaling=True`: the rod's velocities are unchanged
        when the energy and these are multiplied by the same factor (`jaxrod.fit`'s identifiability
        rule). Empty: the model has no such scale."""
        return tuple(p.field for p in _declare.present(self) if p.scaling)

    def attributes(self) -> dict:
        """The model's parameters as flat `fluid.*` file attributes (`jaxrod.io`), compared on resume:
        `fluid.<field>` for each declared parameter (a float, or a float64 array)."""
        return {
            f"fluid.{p.field}": _declare.attribute(getattr(self, p.field)) for p in _declare.present(self)
        }


class AbstractQuasiStatic(AbstractFluid):
    """A model whose state is the rods alone: their velocities follow from the rods by `rates(scene,
    rods, t)` (abstract, as is `stable_dt`), and its explicit step is the midpoint rule on the rods and
    the rotation group (module docstring)."""

    quasi_static: ClassVar[bool] = True

    @abc.abstractmethod
    def rates(self, scene, rod: Rod, t=None):
        """(U, Ω) of `rod` at time `t`, `(Mx, 3)` and `(M, 3)` (tuples for a tuple of rods): (U, Ω) =
        −M ∂E of the scene's total energy (`scene.gradient(rod, t)`). The steps call a model of your own
        with `rod` in the form of `scene.rod`."""

    def _velocities(self, scene, rods: tuple[Rod, ...], t):
        """(U, Ω) of a tuple of rods, tuples aligned with it: what the steps call. Here `rates` of the
        rods in the form of `scene.rod` (the boundary to a model of your own); the built-in models work
        on the tuple itself (`_tuple_rates`)."""
        U, W = self.rates(scene, form(scene.several, rods), t)
        return tuple_of(scene.several, U), tuple_of(scene.several, W)

    def step(self, scene, state: State, dt) -> State:
        """The explicit midpoint step (module docstring); with a random key in the state (a thermal
        run), the midpoint scheme of Delong et al. (module docstring, **Temperature**)."""
        rods, t = state.rods, state.t
        if state.key is None:  # deterministic: the program of a run at zero temperature
            U0, W0 = self._velocities(scene, rods, t)
            U, W = self._velocities(scene, advance(rods, U0, W0, 0.5 * dt), t + 0.5 * dt)
            return state.evolved(advance(rods, U, W, dt), None, t + dt)
        key, sub = jax.random.split(state.key)
        pair = self.noise_source(scene, rods, sub, 2)  # ξ₁, ξ₂: independent standard normals
        xi1 = jax.tree.map(lambda a: a[0], pair)
        xi = jax.tree.map(lambda a: a[0] + a[1], pair)
        # X* = Xⁿ + ½Δt A(Xⁿ) + √(Δt/2) B(Xⁿ) ξ₁: over ½Δt the increment of the Brownian motion √(Δt/2) ξ₁
        U0, W0 = self._noisy_velocities(scene, rods, t, xi1, jnp.sqrt(2.0 / dt))
        half = advance(rods, U0, W0, 0.5 * dt)
        # Xⁿ⁺¹ = Xⁿ + Δt A(X*) + √(Δt/2) B(X*)(ξ₁ + ξ₂): the increment over Δt, at the midpoint
        U, W = self._noisy_velocities(scene, half, t + 0.5 * dt, xi, jnp.sqrt(0.5 / dt))
        return state.evolved(advance(rods, U, W, dt), None, t + dt, key)

    def noise_source(self, scene, rods: tuple[Rod, ...], key, draws: int):
        """`draws` independent draws of the noise's standard normal numbers (a pytree whose leaves have
        the leading axis `draws`; the model's own layout: per point for `Dry`, a Fourier field for
        `Stokes`), from `key`. Drawn in float32 and cast to the rods'
        dtype (a float64 normal costs ~7× a float32 one on the CPU; float32's tails end at 5.3σ, a
        probability of 1e-7 per number: `docs/temperature.md`). Defined by the thermal models."""
        raise TypeError(
            f"{type(self).__name__}: the fluid model has no thermal noise (it defines no noise_source); "
            "kT > 0 is defined for Dry, Stokes and FreeSpace and models that define noise_source and noise."
        )

    def noise(self, scene, rods: tuple[Rod, ...], xi):
        """(U, Ω) of the noise `xi` (`noise_source`) at the rods' configuration: √(2kT) B ξ, with
        B Bᵀ = M the model's mobility, so that (U, Ω) has the covariance 2kT M (fluctuation–dissipation;
        tuples aligned with `rods`). Defined by the thermal models."""
        raise TypeError(f"{type(self).__name__}: the fluid model has no thermal noise (it defines no noise).")

    def _noisy_velocities(self, scene, rods, t, xi, c):
        """(U, Ω) = −M ∂E + c √(2kT) B ξ: the drift and `c` times the noise (`noise`). A model may fuse
        the two (`Stokes`: one solve)."""
        U, W = self._velocities(scene, rods, t)
        Un, Wn = self.noise(scene, rods, xi)
        return (
            tuple(u + c * n for u, n in zip(U, Un)),
            tuple(w + c * n for w, n in zip(W, Wn)),
        )


def _tuple_rates(self, scene, rod, t=None):
    """(U, Ω) of `rod` (one `Rod` or a tuple) at time `t`, in its form: the model's `_velocities` of its
    tuple (`rates` of the built-in models)."""
    U, W = self._velocities(scene, as_rods(rod), t)
    several = isinstance(rod, (tuple, list))
    return form(several, U), form(several, W)


_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))  # Threefry-2x32's rotations (Salmon et al. 2011)


def threefry2x32(key, x0, x1):
    """The Threefry-2x32 block cipher, 20 rounds (Salmon, Moraes, Dror & Shaw, "Parallel random numbers:
    as easy as 1, 2, 3", SC'11), of the uint32 counter pairs `(x0, x1)` under the key words `key` `(2,)`,
    as straight-line elementwise code that XLA fuses with what reads the bits (on the CPU, JAX's lowering
    of its own threefry runs the rounds in a while loop: a fixed ~0.1 ms a call on small arrays, a pass
    over memory per iteration on large ones; `scripts/bench/bench_thermal.py`)."""
    k = (key[0], key[1], key[0] ^ key[1] ^ np.uint32(0x1BD11BDA))
    x0, x1 = x0 + k[0], x1 + k[1]
    for i in range(5):
        for r in _ROTATIONS[i % 2]:
            x0 = x0 + x1
            x1 = ((x1 << np.uint32(r)) | (x1 >> np.uint32(32 - r))) ^ x0
        x0, x1 = x0 + k[(i + 1) % 3], x1 + k[(i + 2) % 3] + np.uint32(i + 1)
    return x0, x1


def normals(key, shape, dtype):
    """Standard normal numbers of `shape` in `dtype`, drawn in float32 (`noise_source`): for a Threefry
    key, those of `jax.random.normal(key, shape, float32)` with `jax_threefry_partitionable` off (one
    hash gives two words; the partitionable layout hashes a counter pair per word), whatever that flag
    says, the hash written out (`threefry2x32`); another key's generator through `jax.random.normal`."""
    if str(jax.random.key_impl(key)) != "threefry2x32":
        return jax.random.normal(key, shape, jnp.float32).astype(dtype)
    size = math.prod(shape)
    half = (size + 1) // 2  # an odd size: a zero counter appended and its word dropped, as JAX does
    count = jnp.concatenate([jax.lax.iota(jnp.uint32, size), jnp.zeros(2 * half - size, jnp.uint32)])
    bits = jnp.concatenate(threefry2x32(jax.random.key_data(key), count[:half], count[half:]))[:size]
    f = jax.lax.bitcast_convert_type((bits >> 9) | np.uint32(0x3F800000), jnp.float32) - np.float32(1)
    lo = np.nextafter(np.float32(-1), np.float32(0))  # [0, 1) onto (-1, 1) as jax.random.uniform does
    u = jnp.maximum(lo, f * (np.float32(1) - lo) + lo)
    return (np.float32(math.sqrt(2)) * jax.lax.erf_inv(u)).reshape(shape).astype(dtype)


def point_normals(key, rods: tuple[Rod, ...], draws: int):
    """`(ξ_X, ξ_Q)`: per rod, `draws` independent standard normal vectors at its centerline points
    `(draws, Mx, 3)` and at its triads `(draws, M, 3)`, from one call of the generator."""
    sizes = [n for r in rods for n in (r.X.shape[-2], r.D.shape[-3])]
    z = normals(key, (draws, sum(sizes), 3), rods[0].X.dtype)
    parts = jnp.split(z, np.cumsum(sizes)[:-1], axis=1)
    return tuple(parts[0::2]), tuple(parts[1::2])


def _kT_init(where, kT, dtype):
    return _checks.float_array(where, "kT", kT, dtype)


def white_parts(grid: Grid, Z):
    """`white_hat` as its real and imaginary parts `(re, im)`, `(..., 3, n, n, n/2+1)` each, in real
    arithmetic (what `thermal_solve` takes: no complex field of the noise, no complex product)."""
    n = grid.n
    re, im = (Z[..., i, :, :, :, :] * math.sqrt(n**3 / 2) for i in (0, 1))
    for p in [0] + ([n // 2] if n % 2 == 0 else []):
        mirror = lambda a: jnp.roll(jnp.flip(a[..., p], (-2, -1)), 1, (-2, -1))  # the entry at (−k_x, −k_y)
        re, im = (
            re.at[..., p].set((re[..., p] + mirror(re)) / math.sqrt(2)),
            im.at[..., p].set((im[..., p] - mirror(im)) / math.sqrt(2)),
        )
    return re, im


def white_hat(grid: Grid, Z):
    """The `rfftn` coefficients `(..., 3, n, n, n/2+1)` of a real white field of unit variance per grid
    value, from standard normals `Z` `(..., 2, 3, n, n, n/2+1)` (real and imaginary parts): complex
    Gaussians with E|ξ̂_k|² = n³ and the Hermitian symmetry ξ̂(−k) = conj ξ̂(k) on the planes k_z = 0 and
    k_z = π/h, where `irfftn` reads both halves (there ξ̂ ← (ξ̂ + conj ξ̂(−k))/√2: real where k = −k).
    The map from Z is linear, so the covariance it gives is exact (`tests/fluid/test_thermal.py`)."""
    return jax.lax.complex(*white_parts(grid, Z))


def noise_root(grid: Grid):
    """√λ_k = 1/√(−1/lap) on the `rfftn` layout, 0 at k = 0: the symbol of (−Δ_h)^{1/2} (NumPy)."""
    _, _, inv_lap = grid.projection_factors()
    inv = inv_lap.astype(np.float64)
    return np.where(inv > 0, 1.0 / np.sqrt(np.where(inv > 0, inv, 1.0)), 0.0).astype(inv_lap.dtype)


def thermal_solve(grid: Grid, f, mu, xi, scale, *, devices=None):
    """u = G (f + g), G the Stokes solution operator of `jaxrod.stokes_solve`, with the random force
    ĝ = scale √μ (−Δ_h)^{1/2} ξ̂: a random stress whose divergence has the covariance scale² μ(−Δ_h)
    (ξ̂ = `white_hat`, given as its parts `xi` = `white_parts`). Then G g has the covariance scale² G:
    with scale = √(2kT)/h^{3/2} the interpolated velocities have 2kT times the IB mobility (spreading is
    interpolation's adjoint over h³). One transform each way, as a deterministic solve (`f` `None`: the
    noise alone). `devices` (the `Mesh` of a sharded model, or `None`): the fields in slabs
    (`jaxrod.fluid.sharding`)."""
    n = grid.n
    lay = Slabs(devices)
    _, _, inv_lap = grid.projection_factors()
    c = (scale * jnp.sqrt(mu)) * noise_root(grid)  # real: added to f̂'s real and imaginary parts
    re, im = (lay.spectral(x) for x in xi)
    if f is None:
        gh = jax.lax.complex(c * re, c * im)
    else:
        fh = lay.rfftn(f)
        gh = jax.lax.complex(fh.real + c * re, fh.imag + c * im)
    uh = lay.spectral(project_hat(grid, gh, inv_lap / mu))
    dtype = f.dtype if f is not None else re.dtype
    return lay.real(lay.irfftn(uh, n).astype(dtype))


def _grid_fluid_init(self, where, grid, mu, delta, devices):
    self.grid = _checks.instance(where, "grid", grid, Grid, "jaxrod.Grid")
    self.mesh = mesh_of(where, devices, grid.n)
    self.mu = _checks.float_array(where, "mu", mu, grid.dtype)
    self.delta = (
        Delta(grid.h) if delta is None else _checks.instance(where, "delta", delta, Delta, "jaxrod.Delta")
    )


def _check_grid_fluid(fluid, where: str, held: int):
    """The grid model's construction checks: c/h a positive integer (`Delta.cells`), a support of the
    delta (4c/h points per direction) no wider than the box, and the fields it holds (`held` velocity-sized
    real fields `(3, n, n, n)` besides the transform of one) within the memory (`jaxrod._memory`), per
    device when the fields are split across `devices` (each holds 1/d of them)."""
    grid, delta = fluid.grid, fluid.delta
    cells = delta.cells(grid)  # ValueError unless c/h is a positive integer
    if 4 * cells > grid.n:  # 4c/h distinct nodes per direction while 4c/h ≤ n; beyond, they repeat
        raise ValueError(
            f"{where}: delta's support (4c = {4 * delta.width:g}, {4 * cells} cells of h = {grid.h:g}) must "
            f"fit in the box (length {grid.length:g}, n = {grid.n} cells), else it wraps around "
            f"the periodic box onto itself; got delta width c = {delta.width:g}. Use a narrower delta or a "
            f"finer grid (n ≥ {4 * cells})."
        )
    n, item = grid.n, jnp.dtype(grid.dtype).itemsize
    field = 3 * n**3 * item
    transform = 3 * n * n * (n // 2 + 1) * 2 * item  # rfftn of a vector field, complex
    d = fluid.slabs.count
    _memory.require(
        where,
        f"the fluid on the grid n = {n} ({held} velocity-sized fields (3, n, n, n) and one transform, "
        f"{jnp.dtype(grid.dtype)}" + (f", split across {d} devices" if d > 1 else "") + ")",
        (held * field + transform) / d,
        "Use a smaller grid n.",
    )


def _check_in_box(fluid, rod):
    L = fluid.grid.length
    X = np.asarray(rod.X)
    if X.min() < 0 or X.max() >= L:
        raise ValueError(
            f"Scene: the rod must lie inside the box [0, {L:g})³; its points span "
            f"[{X.min():.4g}, {X.max():.4g}]."
        )


def _grid_attributes(fluid) -> dict:
    """The grid and the delta (what is not a declared parameter) as file attributes."""
    return {
        "fluid.n": fluid.grid.n,
        "fluid.length": fluid.grid.length,
        "fluid.delta.width": fluid.delta.width,
        "fluid.delta.kind": fluid.delta.kind,
    }


def rotational_drag(fluid) -> Float[Array, ""]:
    """ζ_r = 8πμ a_r³, the local rotational drag of one triad used when couples are not exchanged."""
    r = fluid.delta.cells(fluid.grid)
    table = ROTATIONAL_RADIUS[fluid.delta.kind]
    a_r = table[min(r, len(table)) - 1] * fluid.delta.width
    return 8 * jnp.pi * fluid.mu * a_r**3


class Stokes(AbstractQuasiStatic):
    """Quasi-static Stokes flow, Re = 0 (eqs. 99–100 without inertia): the state is the rod alone and the
    velocity comes from one `jaxrod.stokes_solve` per stage.

    **Arguments:** `grid` (`jaxrod.Grid`), `mu` the viscosity (> 0; an array leaf), `delta` the
    regularized delta (`jaxrod.Delta`; its width c must be an integer multiple of h), `kT`, and
    `devices` (static): `None` (one device), a sequence of `jax.Device` or a `jax.sharding.Mesh`, whose
    size d divides n: the grid's fields and transforms in slabs of n/d planes across them, the rods
    replicated (`jaxrod.fluid.sharding`, `docs/devices.md`); kept as the `Mesh` `mesh`.

    **Raises:** `ValueError` for a vector or non-positive μ, a delta whose width is not a multiple of h
    or whose support 4c reaches across the box (4c/h ≥ n: it would wrap onto itself), and a grid whose
    fields (the force, the velocity and the transform of one, a lower bound of what a solve holds)
    exceed the memory, with the figure (`jaxrod._memory.require`), before anything is allocated;
    `TypeError`/`ValueError` for `devices` that are not devices or whose number does not divide n.
    """

    grid: Grid
    mu: Float[Array, ""]
    delta: Delta
    kT: Float[Array, ""]
    mesh: Mesh | None = eqx.field(static=True, default=None)

    parameters = (
        Parameter("mu", positive=True, scaling=True),
        Parameter("kT", nonnegative=True, log=False),
    )

    def __init__(self, grid: Grid, mu, delta: Delta | None = None, kT=0.0, *, devices=None):
        _grid_fluid_init(self, "Stokes", grid, mu, delta, devices)
        self.kT = _kT_init("Stokes", kT, grid.dtype)

    def __check_init__(self):
        # the force density, the velocity and the transform of the force: held at once in a solve
        _check_grid_fluid(self, "Stokes", 2)

    def rates(self, scene, rod: Rod, t=None):
        """(U, Ω) of `rod` (one `Rod` or a tuple) at time `t`: spread the loads of every rod, one
        `jaxrod.stokes_solve`, interpolate (eqs. 93–98)."""
        return _tuple_rates(self, scene, rod, t)

    def _velocities(self, scene, rods, t):
        gX, tau = scene.gradient(rods, t)
        f, sX, sQ = forcing(self.grid, self.delta, rods, gX, tau, scene.couples)
        u = stokes_solve(self.grid, f, self.mu, devices=self.mesh)
        U, W = rod_velocities(self.grid, self.delta, u, rods, sX, sQ, tau, rotational_drag(self))
        return tuple(U), tuple(W)

    def noise_source(self, scene, rods, key, draws):
        """`{"field": Z, "rot": ξ_Q}`: the Fourier field's normals `(draws, 2, 3, n, n, n/2+1)`
        (`white_hat`) and, without couples, per rod the triads' `(draws, M, 3)` (their local
        rotational drag's noise)."""
        n, dtype = self.grid.n, rods[0].X.dtype
        kf, kr = jax.random.split(key)
        out = {"field": self.slabs.spectral(normals(kf, (draws, 2, 3, n, n, n // 2 + 1), dtype))}
        if not scene.couples:
            out["rot"] = point_normals(kr, rods, draws)[1]
        return out

    def _noise_parts(self, scene, xi, c):
        """(ξ̂, scale) of `thermal_solve` and the triads' local noise factor, for the noise times `c`."""
        two_kT = 2 * self.kT
        scale = c * jnp.sqrt(two_kT) / self.grid.h**1.5
        local = c * jnp.sqrt(two_kT / rotational_drag(self))
        return white_parts(self.grid, xi["field"]), scale, local

    def noise(self, scene, rods, xi):
        """√(2kT) B ξ: the noise field's velocity (`thermal_solve` without a force) interpolated at the
        rods (eqs. 93–95), or without couples the triads' local noise √(2kT/ζ_r) ξ_Q."""
        xh, scale, local = self._noise_parts(scene, xi, 1.0)
        u = thermal_solve(self.grid, None, self.mu, xh, scale, devices=self.mesh)
        zero = [jnp.zeros_like(r.D[..., 0, :]) for r in rods]
        U, W = velocities_at(self.grid, self.delta, u, rods, scene.couples, lambda: zero, 1.0)
        if not scene.couples:
            W = [local * x for x in xi["rot"]]
        return tuple(U), tuple(W)

    def _noisy_velocities(self, scene, rods, t, xi, c):
        """The drift and the noise in one solve: the loads' force and the random stress share the
        transforms (`thermal_solve`)."""
        gX, tau = scene.gradient(rods, t)
        f, sX, sQ = forcing(self.grid, self.delta, rods, gX, tau, scene.couples)
        xh, scale, local = self._noise_parts(scene, xi, c)
        u = thermal_solve(self.grid, f, self.mu, xh, scale, devices=self.mesh)
        U, W = rod_velocities(self.grid, self.delta, u, rods, sX, sQ, tau, rotational_drag(self))
        if not scene.couples:
            W = [w + local * x for w, x in zip(W, xi["rot"])]
        return tuple(U), tuple(W)

    def resolution(self) -> float:
        """The grid spacing h (`AbstractFluid.resolution`)."""
        return float(self.grid.h)

    @property
    def slabs(self) -> Slabs:
        """The layout of the grid's fields on the model's devices (`jaxrod.fluid.sharding.Slabs`)."""
        return Slabs(self.mesh)

    def flow(self, scene, rods, points, t, u=None):
        """The velocity of the rods' loads at `points` `(P, 3)`: spread, one `jaxrod.stokes_solve`,
        interpolated with the model's delta (eq. 93) at the points, which may lie anywhere (the box is
        periodic)."""
        if u is None:
            gX, tau = scene.gradient(rods, t)
            f, _, _ = forcing(self.grid, self.delta, rods, gX, tau, scene.couples)
            u = stokes_solve(self.grid, f, self.mu, devices=self.mesh)
        return interpolate(self.grid, self.delta, u, points)

    def stable_dt(self, scene) -> float:
        """Δt* = 2μc²/(C_b b) (`jaxrod.timestep`)."""
        return 2.0 * _min(self.mu) * self.delta.width**2 / (STOKES_CB * effective_moduli(scene)[1])

    def check_rod(self, rod):
        _check_in_box(self, rod)

    def attributes(self) -> dict:
        return {**_grid_attributes(self), **super().attributes()}


class NavierStokes(AbstractFluid):
    """Incompressible Navier–Stokes flow (eqs. 99–101): the state includes the velocity u.

    **Arguments:** `grid`, `rho` the density (> 0), `mu` the viscosity (> 0), `delta`, `advect`
    (static; `False` drops S_h(u)u: unsteady Stokes), and `devices` (static; as `Stokes`: u, the force
    and the transforms in slabs across them, the state's u in x-slabs).

    **Raises:** as `Stokes`; the memory estimate counts uⁿ, uⁿ⁺¹, the force and one transform.
    """

    grid: Grid
    rho: Float[Array, ""]
    mu: Float[Array, ""]
    delta: Delta
    advect: bool = eqx.field(static=True, default=True)
    mesh: Mesh | None = eqx.field(static=True, default=None)

    # ρ and μ scale the momentum equation ρ(∂u/∂t + u·∇u) − μΔu + ∇p = f as a whole.
    parameters = (Parameter("mu", positive=True, scaling=True), Parameter("rho", positive=True, scaling=True))
    # The state holds the velocity field, so fewer, larger checkpoint segments (`jaxrod.solve`).
    checkpoint_every: ClassVar[int] = 16

    def __init__(
        self, grid: Grid, rho, mu, delta: Delta | None = None, *, advect: bool = True, kT=0.0, devices=None
    ):
        if not _checks.is_traced(kT):
            v = _checks.float_array("NavierStokes", "kT", kT)
            _checks.finite_values("NavierStokes", "kT", v, nonnegative=True)
            if np.any(np.asarray(v) != 0):
                raise ValueError(
                    f"NavierStokes: kT must be 0: fluctuating hydrodynamics with inertia is not implemented; "
                    f"got kT = {_checks.show(kT)}. Thermal rods run in Stokes(grid, mu, kT=...) (the "
                    "overdamped limit), Dry or FreeSpace."
                )
        _grid_fluid_init(self, "NavierStokes", grid, mu, delta, devices)
        self.rho = _checks.float_array("NavierStokes", "rho", rho, grid.dtype)
        self.advect = _checks.boolean("NavierStokes", "advect", advect)

    def __check_init__(self):
        # uⁿ, uⁿ⁺¹, the force density and the transform: held at once in a step
        _check_grid_fluid(self, "NavierStokes", 3)

    @property
    def kind(self) -> str:
        return "navier-stokes" if self.advect else "unsteady-stokes"

    def initial_velocity(self, u, dtype):
        """u at rest (zeros `(3, n, n, n)`) unless given; in x-slabs on the model's devices (created
        there: no device holds the whole field)."""
        n = self.grid.n
        place = self.slabs.sharding()
        if u is None:
            zeros = lambda: jnp.zeros((3, n, n, n), dtype)
            return zeros() if place is None else jax.jit(zeros, out_shardings=place)()
        given = getattr(u, "dtype", None)
        want = jnp.dtype(dtype)
        if given is not None and jnp.issubdtype(given, jnp.floating) and jnp.dtype(given) != want:
            given = jnp.dtype(given)
            raise TypeError(
                f"Scene: u must have the scene's dtype {want} (the rod's); got a {given} array. Convert it, "
                f"u.astype(jnp.{want}), or build the scene in {given}."
            )
        u = _checks.float_array("Scene", "u", u, dtype)
        return u if place is None else jax.device_put(u, place)

    def step(self, scene, state: State, dt) -> State:
        """The Lai–Peskin step of the module docstring: the rod to the midpoint with uⁿ, one
        `jaxrod.navier_stokes_step` with the midpoint loads, the rod with ½(uⁿ + uⁿ⁺¹)."""
        grid, delta, u, rods, t = self.grid, self.delta, state.u, state.rods, state.t
        drag = rotational_drag(self)
        U0, W0 = velocities_at(grid, delta, u, rods, scene.couples, lambda: scene.gradient(rods, t)[1], drag)
        half = advance(rods, U0, W0, 0.5 * dt)
        gX, tau = scene.gradient(half, t + 0.5 * dt)
        f, sX, sQ = forcing(grid, delta, half, gX, tau, scene.couples)
        u1 = navier_stokes_step(grid, u, self.rho, self.mu, dt, f, advect=self.advect, devices=self.mesh)
        U, W = rod_velocities(grid, delta, 0.5 * (u + u1), half, sX, sQ, tau, drag)
        return state.evolved(advance(rods, U, W, dt), u1, t + dt)

    def resolution(self) -> float:
        """The grid spacing h (`AbstractFluid.resolution`)."""
        return float(self.grid.h)

    @property
    def slabs(self) -> Slabs:
        """The layout of the grid's fields on the model's devices (`jaxrod.fluid.sharding.Slabs`)."""
        return Slabs(self.mesh)

    def flow(self, scene, rods, points, t, u=None):
        """The velocity field `u` of the fluid's state (default: the scene's initial `scene.u`)
        interpolated with the model's delta at `points` `(P, 3)` (eq. 93). The rods and t do not enter:
        the velocity of Navier–Stokes flow is state, not a function of the loads."""
        return interpolate(self.grid, self.delta, scene.u if u is None else u, points)

    def stable_dt(self, scene) -> float:
        """Δt* = C_ns c² √(ρ/b) (`jaxrod.timestep`)."""
        return NS_C * self.delta.width**2 * math.sqrt(_min(self.rho) / effective_moduli(scene)[1])

    def kinetic_energy(self, state: State) -> Float[Array, ""]:
        """½ρ Σ|u|² h³."""
        return kinetic_energy(self.grid, state.u, self.rho)

    def check_rod(self, rod):
        _check_in_box(self, rod)

    def attributes(self) -> dict:
        return {**_grid_attributes(self), **super().attributes(), "fluid.advect": self.advect}


class Dry(AbstractQuasiStatic):
    """No fluid: local isotropic drag. A node moves at U = −(∂E/∂X)/(ζ Δs) and a triad turns at
    Ω = −τ/(ζ_r Δs), ζ = `drag` (force per length per velocity) and ζ_r = `rotational_drag` (torque per
    length per angular velocity). Gradient flow of the energy: for fast relaxation and fitting.
    """

    drag: Float[Array, ""]
    rotational_drag: Float[Array, ""]
    kT: Float[Array, ""]

    parameters = (
        Parameter("drag", positive=True, scaling=True),
        Parameter("rotational_drag", positive=True, scaling=True),
        Parameter("kT", nonnegative=True, log=False),
    )

    def __init__(self, drag=1.0, rotational_drag=1.0, kT=0.0):
        self.drag = _checks.float_array("Dry", "drag", drag)
        self.rotational_drag = _checks.float_array("Dry", "rotational_drag", rotational_drag, self.drag.dtype)
        self.kT = _kT_init("Dry", kT, self.drag.dtype)

    def noise_source(self, scene, rods, key, draws):
        """Per rod, standard normals at the points `(draws, Mx, 3)` and the triads `(draws, M, 3)`."""
        return point_normals(key, rods, draws)

    def noise(self, scene, rods, xi):
        """√(2kT/(ζΔs)) ξ_X at the points and √(2kT/(ζ_r Δs)) ξ_Q at the triads: the mobility is
        diagonal and constant, so the noise is additive and there is no drift kT ∂·M."""
        xX, xQ = xi
        U = tuple(jnp.sqrt(2 * self.kT / (self.drag * r.ds)) * x for r, x in zip(rods, xX))
        W = tuple(jnp.sqrt(2 * self.kT / (self.rotational_drag * r.ds)) * x for r, x in zip(rods, xQ))
        return U, W

    def rates(self, scene, rod: Rod, t=None):
        """U = −(∂E/∂X)/(ζΔs), Ω = −τ/(ζ_r Δs), rod by rod (each with its own Δs; `rod` one `Rod` or a
        tuple)."""
        return _tuple_rates(self, scene, rod, t)

    def _velocities(self, scene, rods, t):
        gX, tau = scene.gradient(rods, t)
        U = tuple(-g / (self.drag * r.ds) for g, r in zip(gX, rods))
        W = tuple(-q / (self.rotational_drag * r.ds) for q, r in zip(tau, rods))
        return U, W

    def stable_dt(self, scene) -> float:
        """Δt* = 2/max(4b/(ζΔs²) + b/ζ_r, 4a/(ζ_r Δs²)) (`jaxrod.timestep`)."""
        a, b = effective_moduli(scene)
        ds, zeta, zeta_r = min(_min(r.ds) for r in scene.rods), _min(self.drag), _min(self.rotational_drag)
        return 2.0 / max(4 * b / (zeta * ds**2) + b / zeta_r, 4 * a / (zeta_r * ds**2))
