"""Regularized delta functions δ_c of the immersed-boundary method (notes, "Interaction of the
unconstrained Kirchhoff rod with fluid").

δ_c(x) = c⁻³ φ(x/c) φ(y/c) φ(z/c), with width c roughly the rod's thickness. Two 4-point kernels φ
(support |r| < 2):

- `"peskin4"` (default), Peskin's standard kernel:
  φ(r) = (3 − 2|r| + √(1 + 4|r| − 4r²))/8 for |r| ≤ 1, (5 − 2|r| − √(−7 + 12|r| − 4r²))/8 for 1 ≤ |r| ≤ 2;
- `"cosine"`: φ(r) = ¼(1 + cos(πr/2)).

On a grid of spacing h the discrete identities of the IB delta (Σ_x δ_c h³ = 1 for both kernels; for
`peskin4` also the first moments and the sum of squares Σ φ² = 3/8) hold only when c/h is a positive
integer, so that every grid point sits
at an integer multiple of h/c from the others: `Delta.cells(grid)` checks it.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .. import _checks

KINDS = ("peskin4", "cosine")


class Delta(eqx.Module):
    """A regularized delta of width `width` (c > 0) and kernel `kind` (`"peskin4"` or `"cosine"`).

    Both are static: c sets the number of grid points in the support (4c/h per direction).

    **Raises:** `ValueError` for an unknown kind or a non-positive width; `Delta.cells` raises when c/h is
    not a positive integer.
    """

    width: float = eqx.field(static=True)
    kind: str = eqx.field(static=True, default="peskin4")

    def __init__(self, width: float, kind: str = "peskin4"):
        self.width = _checks.real("Delta", "width", width, positive=True)
        self.kind = _checks.choice("Delta", "kind", kind, KINDS)

    def phi(self, r):
        """The 1D kernel φ(r), support |r| < 2."""
        a = jnp.abs(r)
        if self.kind == "cosine":
            return jnp.where(a < 2, 0.25 * (1 + jnp.cos(0.5 * jnp.pi * r)), 0.0)
        # Both square-root arguments are ≥ 1 on their own intervals; outside them they are replaced
        # by 1 so that neither the value nor the derivative of the unused branch is ever NaN.
        in1, in2 = a < 1, (a >= 1) & (a < 2)
        inner = (3 - 2 * a + jnp.sqrt(jnp.where(in1, 1 + 4 * a - 4 * a * a, 1.0))) / 8
        outer = (5 - 2 * a - jnp.sqrt(jnp.where(in2, -7 + 12 * a - 4 * a * a, 1.0))) / 8
        return jnp.where(in1, inner, jnp.where(in2, outer, 0.0))

    def cells(self, grid) -> int:
        """c/h, which must be a positive integer (checked to 1e-9 relative)."""
        ratio = self.width * grid.n / grid.length
        r = round(ratio)
        if r < 1 or abs(ratio - r) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"Delta: width/h must be a positive integer (the IB delta identities need it); got "
                f"width = {self.width!r}, h = {grid.length / grid.n!r}, width/h = {ratio!r}."
            )
        return int(r)
