"""The elastic energy of the discrete generalized Kirchhoff rod, eq. (70) — the one place where the
elastic law is written.

Strains (eq. 68 and the shear/stretch strains of eq. 70):

- curvatures at the links k+½, **K**ᵢ = (Dʲ(k+1)·Dᵏ(k) − Dʲ(k)·Dᵏ(k+1)) / (2Δs), (i, j, k) cyclic;
- shear/stretch strains at the triads, Γᵢ = Dⁱ(k)·eₖ/Δs, with eₖ the edge of triad k (`Rod.edges`).

Energy, with intrinsic curvature and twist κ (κ = 0 is exactly eq. 70):

    E = ½ Σ_links Σᵢ aᵢ (Kᵢ − κᵢ)² Δs + ½ Σ_triads Σᵢ bᵢ (Γᵢ − δ₃ᵢ)² Δs.

Which terms appear:

- **closed rod** (M triads, M points): M links (k, k+1 mod M) and M triads, periodic sums;
- **open rod** (M triads, M + 1 points): the M − 1 links between neighbouring triads and all M triads,
  each with its own edge X[k+1] − X[k]. There is no curvature term beyond the end triads and no
  shear/stretch term beyond the end points, which is the discrete form of the free-end conditions
  N = 0 at the ends (eq. 56) and F = 0 beyond them (eq. 46).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from .. import _checks
from ..rod.rod import Moduli, Rod

# The strains and the law are written on *component rows*: a triad is a list of three directors,
# each a list of three component arrays (`rows(D)[i][c] = D[..., i, c]`), and a vector is a list of
# three component arrays. This is the same arithmetic as with (..., 3, 3) arrays, but its reverse-mode
# derivative is elementwise on (nodes,) arrays, which XLA fuses into a few loops; with einsums on
# (M, 3, 3) arrays the gradient was 1.5-2.5x slower on CPU (scripts/bench/bench_rod_loads.py).


def rows(D):
    """`(..., 3, 3)` triads → rows `[[D[..., i, c] for c] for i]`."""
    return [[D[..., i, c] for c in range(3)] for i in range(3)]


def vec_rows(v):
    """`(..., 3)` vectors → rows `[v[..., c] for c]`."""
    return [v[..., c] for c in range(3)]


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def curvature_rows(d0, d1, ds):
    """Eq. (68) on rows: Kᵢ = (Dʲ(k+1)·Dᵏ(k) − Dʲ(k)·Dᵏ(k+1)) / (2Δs), (i, j, k) cyclic."""
    out = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        out.append((_dot(d1[j], d0[k]) - _dot(d0[j], d1[k])) / (2.0 * ds))
    return out


def shear_rows(d, e, ds):
    """Γᵢ = Dⁱ·e/Δs on rows (the shear/stretch strains of eq. 70)."""
    return [_dot(d[i], e) / ds for i in range(3)]


def law(K, Gamma, moduli: Moduli, ds):
    """The elastic law on rows: ½ Σᵢ aᵢ Σ(Kᵢ − κᵢ)² Δs + ½ Σᵢ bᵢ Σ(Γᵢ − δ₃ᵢ)² Δs (eq. 70, with κ)."""
    a, b, kap = moduli.a, moduli.b, moduli.kappa
    bend = sum(a[i] * jnp.sum((K[i] - kap[i]) ** 2) for i in range(3))
    shear = sum(b[i] * jnp.sum((Gamma[i] - (1.0 if i == 2 else 0.0)) ** 2) for i in range(3))
    return 0.5 * ds * (bend + shear)


def local_energy(d0, d1, d, e, moduli: Moduli, ds):
    """E as a function of its local inputs (rows): the link triads `d0 = D(k)`, `d1 = D(k+1)`, the
    triads `d` and their edges `e` (`Rod.link_triads`, `Rod.D`, `Rod.edges`)."""
    return law(curvature_rows(d0, d1, ds), shear_rows(d, e, ds), moduli, ds)


def local_inputs(rod: Rod):
    """`(D(k), D(k+1), D, e)`: the arrays the energy of `rod` is a function of, before rows."""
    D0, D1 = rod.link_triads()
    return D0, D1, rod.D, rod.edges()


def link_curvatures(D0, D1, ds) -> Float[Array, "... 3"]:
    """Kᵢ of eq. (68) for the links from triads `D0 = D(k)` to `D1 = D(k+1)` (both `(..., 3, 3)`)."""
    return jnp.stack(curvature_rows(rows(D0), rows(D1), ds), -1)


def curvatures(rod: Rod) -> Float[Array, "links 3"]:
    """Discrete curvatures Kᵢ(s + Δs/2) of eq. (68) on the links (`Rod.link_triads`): `(links, 3)`."""
    check_rod_moduli("curvatures", rod)
    D0, D1 = rod.link_triads()
    return link_curvatures(D0, D1, rod.ds[..., None])


def shear_strains(rod: Rod) -> Float[Array, "M 3"]:
    """Γᵢ = Dⁱ(s)·(X⁰(s + Δs/2) − X⁰(s − Δs/2))/Δs at the triads (Γ = (0, 0, 1) is unstrained)."""
    check_rod_moduli("shear_strains", rod)
    return jnp.stack(shear_rows(rows(rod.D), vec_rows(rod.edges()), rod.ds[..., None]), -1)


def strains(rod: Rod):
    """`(K, Γ)`: the curvatures on the links and the shear/stretch strains at the triads."""
    return curvatures(rod), shear_strains(rod)


def strain_energy(K, Gamma, moduli: Moduli, ds) -> Float[Array, ""]:
    """The elastic law: E(K, Γ) = ½ Σ aᵢ (Kᵢ − κᵢ)² Δs + ½ Σ bᵢ (Γᵢ − δ₃ᵢ)² Δs (eq. 70).

    `K`: `(links, 3)`, `Gamma`: `(M, 3)`. Its partial derivatives give the internal moment and force
    components, Nᵢ = ∂E/∂Kᵢ / Δs = aᵢ(Kᵢ − κᵢ) and Fᵢ = ∂E/∂Γᵢ / Δs = bᵢ(Γᵢ − δ₃ᵢ) (eqs. 74–75).
    """
    return law(vec_rows(K), vec_rows(Gamma), moduli, ds)


def _require_single(rod: Rod, name: str):
    if rod.X.ndim != 2:
        raise ValueError(
            f"{name}: takes a single rod (X of shape (M, 3)); got X of shape {rod.X.shape}. "
            "For a batch of rods use jax.vmap."
        )


def check_rod_moduli(where: str, rod, moduli=None):
    """`TypeError` unless `rod` is a `jaxrod.Rod` (and `moduli` a `jaxrod.Moduli`, when given)."""
    _checks.instance(where, "rod", rod, Rod, "jaxrod.Rod")
    if moduli is not None:
        _checks.instance(where, "moduli", moduli, Moduli, "jaxrod.Moduli")


def energy(rod: Rod, moduli: Moduli) -> Float[Array, ""]:
    """Elastic energy of eq. (70) (with intrinsic curvature κ) of a single rod; a scalar.

    See the module docstring for exactly which terms appear for closed and open rods. For a batch of
    rods (leading axes) use `jax.vmap(energy)`; a batched rod here is a `ValueError`.
    """
    check_rod_moduli("energy", rod, moduli)
    _require_single(rod, "energy")
    D0, D1, D, e = local_inputs(rod)
    return local_energy(rows(D0), rows(D1), rows(D), vec_rows(e), moduli, rod.ds)
