"""The periodic fluid grid and the notes' central-difference operators (eqs. 95, 99–101).

Grid points are x = (i, j, k)·h, i, j, k = 0 … n−1, on the periodic cube [0, L)³, h = L/n. Vector fields
are shaped `(3, n, n, n)`, scalar fields `(n, n, n)`.

The operators are the notes' central differences, written as shifts in real space (exact, and cheaper
than transforms):

- ∇_h p = ((p(x + h e_j) − p(x − h e_j)) / 2h)_j, Fourier symbol i sin(k_j h)/h;
- ∇_h · u and ∇_h × u with the same central differences;
- Δ_h, the standard 7-point Laplacian, symbol −(4/h²) Σ_j sin²(k_j h/2).

Summation by parts holds exactly: Σ_x (∇_h × u)·v h³ = Σ_x u·(∇_h × v) h³ (eq. 97), and
Σ_x (∇_h p)·u h³ = −Σ_x p ∇_h·u h³. `Grid.symbols()` gives the Fourier symbols on the `rfftn` layout for
the FFT solvers; `spectral=True` replaces them by exact wavenumbers (an option, not the default).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks


class Grid(eqx.Module):
    """Periodic cube [0, L)³ with `n` points per side (n even, ≥ 4), h = L/n.

    **Arguments:** `n` (static), `length` L > 0 (static: it fixes h, and the IB delta needs c/h to be
    an integer, a shape-setting choice), `spectral` (static; exact-wavenumber symbols in `symbols()`
    instead of the central-difference ones). `dtype` sets the floating type of coordinates and symbols
    (default: JAX's default float).

    **Raises:** `ValueError` for odd or too small n, or non-positive length.
    """

    n: int = eqx.field(static=True)
    length: float = eqx.field(static=True)
    spectral: bool = eqx.field(static=True, default=False)
    dtype: object = eqx.field(static=True, default=None)

    def __init__(self, n: int, length: float, spectral: bool = False, dtype=None):
        n = _checks.integer("Grid", "n", n, 4)
        if n % 2:
            raise ValueError(f"Grid: n must be an even integer ≥ 4; got {n}.")
        self.n = n
        self.length = _checks.real("Grid", "length", length, positive=True)
        self.dtype = _checks.float_dtype("Grid", dtype)
        self.spectral = _checks.boolean("Grid", "spectral", spectral)

    @property
    def h(self):
        """Mesh width L/n."""
        return self.length / self.n

    def coordinates(self):
        """`(3, n, n, n)` coordinates of the grid points."""
        x = jnp.arange(self.n, dtype=self.dtype) * self.h
        return jnp.stack(jnp.meshgrid(x, x, x, indexing="ij"))

    def wavenumbers(self):
        """Angular wavenumbers 2πm/L on the `rfftn` layout: NumPy arrays shaped (n,1,1), (1,n,1),
        (1,1,n/2+1) (constants: n and L are static, so jit embeds them)."""
        m = np.fft.fftfreq(self.n, d=1.0 / self.n)
        mz = np.arange(self.n // 2 + 1, dtype=np.float64)
        k = 2 * np.pi / self.length
        return (k * m[:, None, None], k * m[None, :, None], k * mz[None, None, :])

    def symbols(self):
        """`(d, lap)`: the gradient symbol ∇_h ↔ i d (d_j = sin(k_j h)/h, a tuple of three broadcastable
        arrays) and the Laplacian symbol Δ_h ↔ lap = −(4/h²) Σ sin²(k_j h/2). With `spectral=True`:
        d_j = k_j (zero at the Nyquist index, where a real field's derivative has no real symbol) and
        lap = −|k|². NumPy constants of the grid's dtype, computed in float64.

        At the Nyquist index k_j = π/h the central-difference d_j is set to exactly 0, its value
        (sin π = 0): `np.sin` returns ±1.2e-16 there. With that round-off, |d|² at the sawtooth modes
        (every k_j ∈ {0, π/h}, k ≠ 0) would be ~1e-31/h² instead of 0, 1/|d|² ~1e30, and the projection
        would remove the component of the field along a round-off direction. The pressure cannot act on
        those modes (∇_h p = 0 there), so removing it would break the discrete momentum equation."""
        ks = self.wavenumbers()
        h = self.length / self.n
        nyq = [np.abs(np.abs(k) * self.length / (2 * np.pi) - self.n / 2) < 0.5 for k in ks]
        if self.spectral:
            d = ks
            lap = -(ks[0] ** 2 + ks[1] ** 2 + ks[2] ** 2)
        else:
            d = tuple(np.sin(k * h) / h for k in ks)
            lap = -(4 / h**2) * sum(np.sin(0.5 * k * h) ** 2 for k in ks)
        d = tuple(np.where(q, 0.0, x) for x, q in zip(d, nyq))
        dt = np.dtype(self.dtype)
        return tuple(x.astype(dt) for x in d), lap.astype(dt)

    def projection_factors(self):
        """`(d, 1/|d|², −1/lap)` with 0 where |d| = 0 or lap = 0 (k = 0): the constants of the Fourier
        projection and the Stokes solve. NumPy arrays of the grid's dtype."""
        d, lap = self.symbols()
        dd = sum(x.astype(np.float64) ** 2 for x in d)
        inv_dd = np.where(dd > 0, 1.0 / np.where(dd > 0, dd, 1.0), 0.0)
        lap64 = lap.astype(np.float64)
        inv_lap = np.where(lap64 < 0, -1.0 / np.where(lap64 < 0, lap64, -1.0), 0.0)
        dt = np.dtype(self.dtype)
        return d, inv_dd.astype(dt), inv_lap.astype(dt)


def grid_field(where: str, name: str, u, grid, *, vector: bool = True):
    """`TypeError`/`ValueError` unless `grid` is a `jaxrod.Grid` and `u` an array of shape `(3, n, n, n)`
    (`vector`) or `(n, n, n)` on it (shapes are static: the check costs nothing inside `jit`)."""
    _checks.instance(where, "grid", grid, Grid, "jaxrod.Grid")
    n = grid.n
    want = (3, n, n, n) if vector else (n, n, n)
    shape = getattr(u, "shape", None)
    if shape is None:
        raise TypeError(f"{where}: {name} must be an array of shape {want}; got {type(u).__name__}.")
    if tuple(shape) != want:
        raise ValueError(f"{where}: {name} must have shape {want} on this grid; got {tuple(shape)}.")
    return u


def project_hat(grid: Grid, gh, scale=None):
    """The Fourier projection onto discretely divergence-free fields, ĝ − d (d·ĝ)/|d|² (0 where
    |d| = 0), for `rfftn` coefficients `gh` `(3, n, n, n/2+1)`, times an optional real `scale`
    (broadcastable to `(n, n, n/2+1)`). d, 1/|d|² and the scale are real, so they are applied to the real
    and imaginary parts separately: on CPU that fuses into one loop with a third of the arithmetic of
    the complex products. The component of d that multiplies each output component is selected from an
    iota (`d_comp`), so that the loop is plain elementwise code over `(3, n, n, n/2+1)` rather than a
    concatenation of the three components (in A/B runs at n = 64 it was as fast or slightly faster)."""
    d, inv_dd, _ = grid.projection_factors()
    comp = jax.lax.broadcasted_iota(jnp.int32, gh.shape, 0)
    d_comp = jnp.where(comp == 0, d[0], jnp.where(comp == 1, d[1], d[2]))
    parts = []
    for x in (gh.real, gh.imag):
        ratio = (d[0] * x[0] + d[1] * x[1] + d[2] * x[2]) * inv_dd
        out = x - d_comp * ratio
        parts.append(out if scale is None else out * scale)
    return jax.lax.complex(*parts)


def _dc(f, axis, h):
    """Central difference (f(x + h) − f(x − h)) / 2h along a periodic axis."""
    return (jnp.roll(f, -1, axis) - jnp.roll(f, 1, axis)) / (2 * h)


def gradient(grid: Grid, p: Float[Array, "n n n"]) -> Float[Array, "3 n n n"]:
    """∇_h p, central differences: `(3, n, n, n)`."""
    grid_field("gradient", "p", p, grid, vector=False)
    return jnp.stack([_dc(p, a, grid.h) for a in range(-3, 0)])


def divergence(grid: Grid, u: Float[Array, "3 n n n"]) -> Float[Array, "n n n"]:
    """∇_h · u, central differences: `(n, n, n)`."""
    grid_field("divergence", "u", u, grid)
    return sum(_dc(u[i], -3 + i, grid.h) for i in range(3))


def curl(grid: Grid, u: Float[Array, "3 n n n"]) -> Float[Array, "3 n n n"]:
    """∇_h × u, central differences (the operator of eqs. 95 and 98): `(3, n, n, n)`."""
    grid_field("curl", "u", u, grid)
    h = grid.h
    d = lambda f, a: _dc(f, -3 + a, h)
    return jnp.stack([d(u[2], 1) - d(u[1], 2), d(u[0], 2) - d(u[2], 0), d(u[1], 0) - d(u[0], 1)])


def laplacian(grid: Grid, u):
    """Δ_h, the 7-point Laplacian, on scalar `(n, n, n)` or vector `(3, n, n, n)` fields."""
    grid_field("laplacian", "u", u, grid, vector=getattr(u, "ndim", 0) == 4)
    h2 = grid.h**2
    return sum(jnp.roll(u, 1, a) + jnp.roll(u, -1, a) - 2 * u for a in range(-3, 0)) / h2
