"""Closed-form results: the homework of the notes (circular equilibria, Parts 1 and 2) and Michell's
threshold for a twisted ring. The derivations are written out in `notebooks/01_ring_equilibria.ipynb`.

**Setting.** A ring of unstressed length L = 2πR, a₁ = a₂ = a, twist modulus a₃, b₁ = b₂ = b₃ = b
(eq. 63), `twist` = Tw integer turns of D¹ about D³ per loop, optional intrinsic twist κ₃. With θ = s/R,
r = (cos θ, sin θ, 0), t = (−sin θ, cos θ, 0) and e_z the ring's axis, the equilibrium is

- centerline X⁰(s) = R_eq r (eq. 62), force F = F e_z constant (eqs. 45, 64);
- D³ = cos β t − sin β e_z with sin β = F/b (from eq. 65, F = b(X⁰′ − D³)), so R_eq = R cos β;
- D¹ = cos ψ r + sin ψ (D³ × r), ψ = Tw θ: the triad turns with the symmetric frame (angular velocity
  e_z/R) plus Tw/R about D³, so K = e_z/R + (Tw/R) D³, K₃ = (Tw − sin β)/R,
  K₁ = −sin ψ cos β/R, K₂ = −cos ψ cos β/R;
- N = R_eq F t + N⁰ e_z (eq. 55 integrated), and matching with N = a K_⊥ + a₃(K₃ − κ₃) D³ (eq. 66)
  along t gives the closed form

      F = a₃ (Tw − κ₃R) / (R² + (a₃ − a)/b),   sin β = F/b,   N⁰ = (a/R) cos²β − a₃(K₃ − κ₃) sin β.

As b → ∞: β → 0, R_eq → R, F → a₃(Tw − κ₃R)/R² = a₃(K₃ − κ₃)/R: Part 1 (the constrained ring).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

__all__ = ["TwistedRing", "twisted_ring", "michell_twist", "helix_curvatures"]


class TwistedRing(eqx.Module):
    """The circular equilibrium of a twisted ring (homework Parts 1 and 2). Built by `twisted_ring`.

    Scalars: `R_eq` (equilibrium radius), `F` (magnitude of the constant lab-frame force, along the
    axis), `F_axial` (its signed e_z component), `tilt` (β: D³ = cos β t − sin β e_z), `K3` (twist
    density), `K_perp` (|K₁, K₂| = cos β/R), `N0` (axial part of the moment), and the inputs.
    Methods give the s-dependent fields in the lab and triad frames.
    """

    radius: Float[Array, ""]
    a: Float[Array, ""]
    a3: Float[Array, ""]
    b: Float[Array, ""]
    twist: int = eqx.field(static=True)
    kappa3: Float[Array, ""]
    F_axial: Float[Array, ""]
    tilt: Float[Array, ""]
    R_eq: Float[Array, ""]
    K3: Float[Array, ""]
    K_perp: Float[Array, ""]
    N0: Float[Array, ""]

    @property
    def F(self):
        return jnp.abs(self.F_axial)

    # ---- lab-frame geometry -------------------------------------------------------------------
    def _basis(self, s):
        th = jnp.asarray(s) / self.radius
        z = jnp.zeros_like(th)
        r = jnp.stack([jnp.cos(th), jnp.sin(th), z], -1)
        t = jnp.stack([-jnp.sin(th), jnp.cos(th), z], -1)
        ez = jnp.stack([z, z, jnp.ones_like(th)], -1)
        return th, r, t, ez

    def centerline(self, s):
        """X⁰(s) = R_eq (cos s/R, sin s/R, 0) (eq. 62): `(..., 3)`."""
        _, r, _, _ = self._basis(s)
        return self.R_eq * r

    def triad(self, s):
        """The triad at s: `(..., 3, 3)`, row i = Dⁱ⁺¹(s) in the lab frame."""
        th, r, t, ez = self._basis(s)
        d3 = jnp.cos(self.tilt) * t - jnp.sin(self.tilt) * ez
        psi = self.twist * th
        d1 = jnp.cos(psi)[..., None] * r + jnp.sin(psi)[..., None] * jnp.cross(d3, r)
        d2 = jnp.cross(d3, d1)
        return jnp.stack([d1, d2, d3], -2)

    def K_lab(self, s):
        """Darboux vector K(s) = e_z/R + (Tw/R) D³(s) in the lab frame (eq. 19)."""
        _, _, _, ez = self._basis(s)
        return ez / self.radius + (self.twist / self.radius) * self.triad(s)[..., 2, :]

    def K_triad(self, s):
        """(K₁, K₂, K₃)(s) = (−sin ψ cos β/R, −cos ψ cos β/R, (Tw − sin β)/R)."""
        return jnp.einsum("...ij,...j->...i", self.triad(s), self.K_lab(s))

    def F_lab(self, s):
        """The internal force, constant: (0, 0, F_axial) (eq. 64)."""
        _, _, _, ez = self._basis(s)
        return self.F_axial * ez

    def F_triad(self, s):
        """Fᵢ = F·Dⁱ = F_axial·(−sin ψ cos β, −cos ψ cos β, −sin β)."""
        return jnp.einsum("...ij,...j->...i", self.triad(s), self.F_lab(s))

    def N_lab(self, s):
        """The internal moment N(s) = R_eq F t + N⁰ e_z (eq. 55 integrated)."""
        _, _, t, ez = self._basis(s)
        return self.R_eq * self.F_axial * t + self.N0 * ez

    def N_triad(self, s):
        """Nᵢ = aᵢ(Kᵢ − κᵢ) (eq. 21 with intrinsic twist)."""
        K = self.K_triad(s)
        a = jnp.stack([self.a, self.a, self.a3])
        kap = jnp.stack([0.0 * self.kappa3, 0.0 * self.kappa3, self.kappa3])
        return a * (K - kap)

    def rod(self, n: int, *, dtype=None):
        """The continuum equilibrium sampled on the discrete layout of `jaxrod.ring` (n triads): points
        at s = (k + ½)Δs, triads at s = kΔs, Δs = 2πR/n. A close initial guess for `jaxrod.relax`."""
        from ..rod.rod import Rod

        dtype = dtype or jnp.result_type(float)
        ds = 2 * np.pi * float(self.radius) / n
        k = jnp.arange(n, dtype=dtype)
        X = self.centerline((k + 0.5) * ds)
        D = self.triad(k * ds)
        return Rod(X.astype(dtype), D.astype(dtype), jnp.asarray(ds, dtype), closed=True)


def twisted_ring(radius, a, a3, b, twist: int, *, kappa3=0.0) -> TwistedRing:
    """Circular equilibrium of a twisted ring: homework Part 2 (b₁ = b₂ = b₃ = b), Part 1 for b = inf.

    **Arguments:** `radius` R (unstressed, L = 2πR); `a` = a₁ = a₂; `a3`; `b` (may be `inf`); `twist`
    integer turns per loop; `kappa3` intrinsic twist (the excess twist is Tw − κ₃R turns).

    **Returns:** a `TwistedRing` with `R_eq`, `F`, `tilt`, `K3`, ... (see the module docstring).

    **Raises:** `ValueError` for non-positive moduli or radius, a non-integer twist, or a twist so large
    that |sin β| = |F/b| ≥ 1 (no circular equilibrium of this kind).
    """
    if isinstance(twist, bool) or int(twist) != twist:
        raise ValueError(f"twisted_ring: twist must be an integer number of turns; got {twist!r}.")
    for name, v in (("radius", radius), ("a", a), ("a3", a3), ("b", b)):
        if not float(v) > 0:
            raise ValueError(f"twisted_ring: {name} must be positive; got {v!r}.")
    twist = int(twist)
    R, a, a3, b, kappa3 = (jnp.asarray(v, dtype=jnp.result_type(float)) for v in (radius, a, a3, b, kappa3))
    excess = twist - kappa3 * R
    F = a3 * excess / (R * R + (a3 - a) / b)
    sb = F / b
    if abs(float(sb)) >= 1:
        raise ValueError(
            f"twisted_ring: no circular equilibrium, |sin(tilt)| = |F/b| = {abs(float(sb)):.3g} ≥ 1; "
            "reduce the twist or increase b."
        )
    beta = jnp.arcsin(sb)
    cb = jnp.cos(beta)
    K3 = (twist - sb) / R
    N0 = (a / R) * cb**2 - a3 * (K3 - kappa3) * sb
    return TwistedRing(
        radius=R, a=a, a3=a3, b=b, twist=twist, kappa3=kappa3, F_axial=F, tilt=beta,
        R_eq=R * cb, K3=K3, K_perp=cb / R, N0=N0,
    )  # fmt: skip


def michell_twist(a, a3, mode: int = 2):
    """Michell's threshold: the excess twist (turns per loop) at which Fourier mode `mode` (≥ 2) of the
    circular ring loses stability, √(mode² − 1)·a/a₃ (for a₁ = a₂ = a, inextensible rod)."""
    if isinstance(mode, bool) or int(mode) != mode or mode < 2:
        raise ValueError(f"michell_twist: mode must be an integer ≥ 2; got {mode!r}.")
    return math.sqrt(mode * mode - 1) * a / a3


def helix_curvatures(radius, pitch):
    """Curvature κ and torsion τ of the helix (r cos φ, r sin φ, cφ), c = pitch/(2π):
    κ = r/(r² + c²), τ = c/(r² + c²). A rod with intrinsic curvatures (0, κ, τ) rests on this helix."""
    c = pitch / (2 * math.pi)
    w2 = radius * radius + c * c
    return radius / w2, c / w2
