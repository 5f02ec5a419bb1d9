"""The total potential energy of a scene and its gradient: the elastic energy of eq. (70) of every rod
plus the energy terms (`jaxrod.loads.terms`, `jaxrod.loads.contact`), all differentiated by AD.

    E_total(rods, t) = Σ_r E(rod_r; moduli_r) + Σ_terms E_term(rods, t)

The gradient is taken in the (δX, δΩ) coordinates of `jaxrod.energy_gradient`: ∂E/∂X at the centerline
points and the torque Σᵢ Dⁱ × ∂E/∂Dⁱ conjugate to δDⁱ = δΩ × Dⁱ (eq. 37). The elastic part of each rod is
`jaxrod.energy_gradient` itself, so a scene of one rod without terms runs exactly the code it ran before
terms existed; the terms' part is `jax.grad` of their summed energy with respect to every rod's X and D.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..rod.rod import Rod
from .energy import energy
from .loads import energy_gradient


def _time(rods, t):
    return jnp.zeros((), rods[0].X.dtype) if t is None else t


def _alike(rods, moduli) -> bool:
    """Whether there are several rods and all of them (and their moduli) have one structure, shapes and
    dtypes, so that one vmapped instance of a per-rod function serves them all (`_per_rod`)."""
    key = lambda t: (jax.tree.structure(t), tuple((x.shape, x.dtype) for x in jax.tree.leaves(t)))
    return len(rods) > 1 and len({key(r) for r in rods}) == 1 and len({key(m) for m in moduli}) == 1


def _per_rod(f, rods, moduli) -> list:
    """`[f(rod, moduli) for each rod]`; for rods alike (`_alike`: the two rings of a Hopf link) one
    `jax.vmap`ped instance of `f` on the stacked rods, so that a compiled step holds a single copy of the
    elastic gradient whatever the number of rods (issue 28: compile time)."""
    if not _alike(rods, moduli):
        return [f(r, m) for r, m in zip(rods, moduli)]
    stack = lambda ts: jax.tree.map(lambda *xs: jnp.stack(xs), *ts)
    out = jax.vmap(f)(stack(rods), stack(moduli))
    return [jax.tree.map(lambda x: x[i], out) for i in range(len(rods))]


def terms_energy(rods: tuple[Rod, ...], terms, t=None) -> Float[Array, ""]:
    """Σ of the terms' energies at the rods and time t (0 without terms)."""
    t = _time(rods, t)
    E = jnp.zeros((), rods[0].X.dtype)
    for term in terms:
        E = E + term.energy(rods, t)
    return E


def total_energy(rods: tuple[Rod, ...], moduli, terms=(), t=None) -> Float[Array, ""]:
    """E_total of the module docstring: `rods` and `moduli` tuples aligned, `terms` a tuple of terms."""
    Es = _per_rod(energy, rods, moduli)
    E = Es[0]  # one rod without terms: exactly `jaxrod.energy`
    for e in Es[1:]:
        E = E + e
    return E + terms_energy(rods, terms, t) if terms else E


def total_gradient(rods: tuple[Rod, ...], moduli, terms=(), t=None):
    """`(gX, tau)`: lists, one entry per rod, of ∂E_total/∂X (shaped like the rod's X) and
    Σᵢ Dⁱ × ∂E_total/∂Dⁱ `(M, 3)` (module docstring)."""
    grads = _per_rod(energy_gradient, rods, moduli)
    if not terms:
        return [g[0] for g in grads], [g[1] for g in grads]

    def E(Xs, Ds):
        at = tuple(eqx.tree_at(lambda r: (r.X, r.D), r, (X, D)) for r, X, D in zip(rods, Xs, Ds))
        return terms_energy(at, terms, t)

    gX, gD = jax.grad(E, argnums=(0, 1))(tuple(r.X for r in rods), tuple(r.D for r in rods))
    out_X = [g[0] + x for g, x in zip(grads, gX)]
    out_T = [g[1] + jnp.sum(jnp.cross(r.D, d), axis=-2) for g, r, d in zip(grads, rods, gD)]
    return out_X, out_T
