"""Loads of the rod by automatic differentiation of the energy of eq. (70).

No force formula is written here: the applied loads are the gradient of `jaxrod.energy` (principle of
virtual work, eqs. 71–85), and the internal force and moment are the derivatives of the elastic law
`jaxrod.energy.strain_energy` with respect to its strains. The hand-written eqs. (84)–(89) live in the
test-suite only, as the independent check.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..rod.rod import Moduli, Rod
from .energy import (
    _require_single,
    check_rod_moduli,
    link_curvatures,
    local_energy,
    local_inputs,
    rows,
    strain_energy,
    strains,
    vec_rows,
)


def _row_inputs(Xr, dr, closed: bool):
    """`local_inputs` on rows: `(D(k), D(k+1), D, e)` from the centerline rows `Xr` and triad rows `dr`
    (`Rod.link_triads` and `Rod.edges`, component by component)."""
    if closed:
        d1 = [[jnp.roll(x, -1) for x in r] for r in dr]
        return dr, d1, dr, [x - jnp.roll(x, 1) for x in Xr]
    d0 = [[x[:-1] for x in r] for r in dr]
    d1 = [[x[1:] for x in r] for r in dr]
    return d0, d1, dr, [x[1:] - x[:-1] for x in Xr]


def energy_gradient(rod: Rod, moduli: Moduli):
    """`(∂E/∂X, Σᵢ Dⁱ × ∂E/∂Dⁱ)`: the gradient of the energy in (δX, δΩ) coordinates.

    The second entry is the torque conjugate to a rotation of the triads, δDⁱ = δΩ × Dⁱ (eq. 37):
    δE = Σᵢ ∂E/∂Dⁱ · (δΩ × Dⁱ) = δΩ · Σᵢ Dⁱ × ∂E/∂Dⁱ. Shapes: like `rod.X` and `(M, 3)`.

    Reverse-mode AD (`jax.grad`/`jax.vjp`) of `jaxrod.energy.local_energy` composed with its gather (the
    link triads and edges of `Rod.link_triads` and `Rod.edges`); the derivative of the energy itself is
    elementwise on (nodes,) component rows, which XLA fuses into a few loops. Two arrangements of the
    same chain rule, equal to round-off (bit for bit on the rings of `tests/loads`), chosen by the
    static node count: below `ROWS_FROM` triads the gather is differentiated on whole arrays
    (`_gradient_gathered`: fewer, larger operations), from it on everything is on rows (`_gradient_rows`:
    no splitting and stacking of (M, 3, 3) arrays). Measured on the Dry step of the ex4 ring, 2-CPU VM,
    interleaved: at 200 nodes the gathered form took 0.5–0.8× the time of the rows form, at 2 000 nodes
    1.3–1.45× (`scripts/bench/bench_peers.py`).
    """
    check_rod_moduli("energy_gradient", rod, moduli)
    _require_single(rod, "energy_gradient")
    if rod.D.shape[-3] >= ROWS_FROM:
        return _gradient_rows(rod, moduli)
    return _gradient_gathered(rod, moduli)


ROWS_FROM = 1000
"""Triad count from which `energy_gradient` differentiates on component rows throughout."""


def _gradient_rows(rod: Rod, moduli: Moduli):
    """`energy_gradient` written on component rows throughout: X and D are split into their (nodes,)
    component arrays once, the gather is rolls or slices of those, and the gradient is stacked back
    once. Faster for long rods, where splitting and stacking (M, 3, 3) arrays costs as much as the
    arithmetic."""
    d = rows(rod.D)

    def E(Xr, dr):
        return local_energy(*_row_inputs(Xr, dr, rod.closed), moduli, rod.ds)

    gx, gr = jax.grad(E, argnums=(0, 1))(vec_rows(rod.X), d)
    return jnp.stack(gx, -1), _torque(d, gr)


def _gradient_gathered(rod: Rod, moduli: Moduli):
    """`energy_gradient` with the gather on whole arrays: `jax.vjp` of `local_inputs` (the rolls or
    slices of `Rod.link_triads` and `Rod.edges`) carries the row gradient of `local_energy` back to X
    and D. Fewer, larger operations: faster for short rods."""

    def gather(X, D):
        return local_inputs(eqx.tree_at(lambda r: (r.X, r.D), rod, (X, D)))

    (D0, D1, D, e), pull = jax.vjp(gather, rod.X, rod.D)
    d = rows(D)
    stack = lambda g: jnp.stack([jnp.stack(r, -1) for r in g], -2)
    if rod.closed:
        # D(k) of link k+½ is the triad k itself: one input, so its two contributions are summed
        # inside the fused backward pass.
        def E(d, d1, e):
            return local_energy(d, d1, d, e, moduli, rod.ds)

        gd, g1, ge = jax.grad(E, argnums=(0, 1, 2))(d, rows(D1), vec_rows(e))
        g0 = jnp.zeros_like(D0)
    else:
        g0, g1, gd, ge = jax.grad(local_energy, argnums=(0, 1, 2, 3))(
            rows(D0), rows(D1), d, vec_rows(e), moduli, rod.ds
        )
        g0 = stack(g0)
    gX, gD = pull((g0, stack(g1), stack(gd), jnp.stack(ge, -1)))
    return gX, _torque(d, rows(gD))


def _torque(d, gr):
    """Σᵢ Dⁱ × ∂E/∂Dⁱ `(M, 3)` from the triad rows `d` and the gradient's rows `gr` (both
    `[[(M,) for c] for i]`)."""
    gO = [
        sum(d[i][(q + 1) % 3] * gr[i][(q + 2) % 3] - d[i][(q + 2) % 3] * gr[i][(q + 1) % 3] for i in range(3))
        for q in range(3)
    ]
    return jnp.stack(gO, -1)


def rod_loads(rod: Rod, moduli: Moduli):
    """Force and couple densities `(f, n)` that must be applied to the rod to hold it in its
    configuration (eqs. 83–85); the fluid receives −f and −n (eq. 98).

    f = (1/Δs) ∂E/∂X at the centerline points and n = (1/Δs) Σᵢ Dⁱ × ∂E/∂Dⁱ at the triads, so that
    dE/dt = Σ (f·U + n·Ω) Δs for any motion dX/dt = U, dDⁱ/dt = Ω × Dⁱ (eqs. 71–72, 83).

    **Returns:** `f` shaped like `rod.X` ((M, 3) closed, (M+1, 3) open) and `n` (M, 3).
    """
    check_rod_moduli("rod_loads", rod, moduli)
    gX, gO = energy_gradient(rod, moduli)
    inv = 1.0 / rod.ds[..., None, None]
    return gX * inv, gO * inv


def link_frames(rod: Rod) -> Float[Array, "links 3 3"]:
    """The vectors D̃ⁱ(s + Δs/2) of eq. (89) on the links, row i = D̃ⁱ⁺¹, by automatic differentiation.

    Eq. (79) says dKᵢ/dt = (Ω(s+Δs) − Ω(s))/Δs · D̃ⁱ, so D̃ⁱ = Δs ∂Kᵢ/∂θ where θ rotates the triad at
    s + Δs (δD = θ × D). This is computed with `jax.jacfwd` of `jaxrod.energy.link_curvatures`.
    """
    check_rod_moduli("link_frames", rod)
    D0, D1 = rod.link_triads()

    def K_of_theta(theta, d0, d1):
        return link_curvatures(d0, d1 + jnp.cross(theta, d1), 1.0)

    jac = jax.vmap(jax.jacfwd(K_of_theta))
    lead = D0.shape[:-2]
    D0f, D1f = D0.reshape(-1, 3, 3), D1.reshape(-1, 3, 3)
    Dt = jac(jnp.zeros((D0f.shape[0], 3), D0.dtype), D0f, D1f)
    return Dt.reshape(lead + (3, 3))


def internal_loads(rod: Rod, moduli: Moduli):
    """Internal force F(s) at the triads (eq. 86) and moment N(s + Δs/2) on the links (eqs. 87–89).

    Both by automatic differentiation of the elastic law: Fᵢ = (1/Δs) ∂E/∂Γᵢ and Nᵢ = (1/Δs) ∂E/∂Kᵢ,
    assembled as F = Σᵢ Fᵢ Dⁱ (eq. 86) and N = Σᵢ Nᵢ D̃ⁱ (eq. 87) with the D̃ⁱ of eq. (89)
    (`link_frames`). F and N are what the part s′ > s applies onto the part s′ < s.

    **Returns:** `F` (M, 3) and `N` (links, 3) in the lab frame: M links for a closed rod, M − 1 for an
    open rod (link k+½ joins triads k and k+1).
    """
    check_rod_moduli("internal_loads", rod, moduli)
    _require_single(rod, "internal_loads")
    K, Gamma = strains(rod)
    gK, gG = jax.grad(strain_energy, argnums=(0, 1))(K, Gamma, moduli, rod.ds)
    inv = 1.0 / rod.ds[..., None, None]
    Fi, Ni = gG * inv, gK * inv
    F = jnp.einsum("...ki,...kia->...ka", Fi, rod.D)
    N = jnp.einsum("...ki,...kia->...ka", Ni, link_frames(rod))
    return F, N
