"""Steady Stokes flow on the periodic grid with the notes' central-difference operators, by FFT."""

from __future__ import annotations

from jaxtyping import Array, Float

from .. import _checks
from .grid import Grid, grid_field, project_hat
from .sharding import slabs


def stokes_solve(grid: Grid, f: Float[Array, "3 n n n"], mu, *, devices=None) -> Float[Array, "3 n n n"]:
    """Solve μ Δ_h u − ∇_h p + f = 0, ∇_h·u = 0 on the periodic grid (eqs. 99–100 without inertia).

    In Fourier space, with ∇_h ↔ i d and Δ_h ↔ λ = −(4/h²) Σ sin²(k h/2) (`Grid.symbols`), the pressure
    removes the component of f̂ along d, û = −(f̂ − d (d·f̂)/|d|²)/(μ λ): one `rfftn`, a pointwise
    multiply and one `irfftn` per component.

    - **k = 0.** The mean force ⟨f⟩ (a net force on the periodic box) is balanced by a uniform pressure
      gradient ∇p = ⟨f⟩, as in Hasimoto's periodic Stokes problem; it is not representable as a
      periodic p, so û(0) = 0: u has zero mean.
    - **Modes where d = 0, k ≠ 0** (every k_j ∈ {0, π/h}: the sawtooth modes, where the central
      difference vanishes). There ∇_h p and ∇_h·u are both identically zero, so the discrete equations
      do not determine p̂ and impose no constraint on û; the solver sets p̂ = 0 and returns the
      viscous response û = −f̂/(μ λ), which satisfies both discrete equations exactly (`Grid.symbols`
      sets d_j to exactly 0 at k_j = π/h, so these modes are recognized). A mode with only some
      k_j = π/h is projected as usual (d has other non-zero components).

    **Arguments:** `grid`, `f` the force density `(3, n, n, n)`, `mu` the viscosity (an array or float;
    differentiable), `devices` (`None`, a sequence of `jax.Device` or a `jax.sharding.Mesh`, whose size
    divides n): f, u and the transforms in slabs across them (`jaxrod.fluid.sharding`). **Returns:** `u`
    `(3, n, n, n)`, divergence-free to round-off (x-slabs with `devices`).
    """
    grid_field("stokes_solve", "f", f, grid)
    _checks.positive_scalar("stokes_solve", "mu", mu)
    n = grid.n
    lay = slabs("stokes_solve", devices, n)
    _, _, inv_lap = grid.projection_factors()  # constants: n, L static
    fh = lay.rfftn(f)
    uh = lay.spectral(project_hat(grid, fh, inv_lap / mu))  # times −1/(μλ), 0 at k = 0
    return lay.real(lay.irfftn(uh, n).astype(f.dtype))
