"""Periodic Stokeslet and rotlet of the regularized delta: the effective radii a_t/c and a_r/c of the
README's table, their independence of the box size L/h, and the table `jaxrod.scene.ROTATIONAL_RADIUS`
that the rotational drag of couple-free scenes uses.

The radii are deterministic numbers (one Stokes solve, a bisection to round-off), so the README's
table is checked to the digits it quotes: each endpoint of a range is the measured extreme rounded,
|measured − quoted| ≤ ½ unit of the last quoted digit."""

import functools
from decimal import Decimal

import numpy as np
import pytest

import jaxrod
from jaxrod.coupling.hydrodynamic import rotational_radius, translational_radius
from jaxrod.scene import ROTATIONAL_RADIUS

BOXES = (32, 64)  # L/h; the README's ranges cover both
OFFSETS = (0.0, 0.25, 0.5)  # sub-grid position: grid-aligned, quarter and half cell

# README, "Effective radii of the Peskin 4-point delta in the periodic Stokes solver": c/h -> the
# (lowest, highest) a_t/c and a_r/c over BOXES x OFFSETS, as printed.
README_TABLE = {
    1: (("1.245", "1.257"), ("1.843", "1.852")),
    2: (("1.2976", "1.2993"), ("1.7039", "1.7045")),
    3: (("1.3066", "1.3075"), ("1.6766", "1.6768")),
}


@functools.cache
def radii(cells: int, n: int, kind: str = "peskin4"):
    """(a_t/c, a_r/c) at each of OFFSETS for a delta of width c = cells·h in a box of n cells (h = 1)."""
    grid, delta = jaxrod.Grid(n, float(n)), jaxrod.Delta(float(cells), kind)
    at, ar = [], []
    for off in OFFSETS:
        X = np.array([n / 2 + off, n / 2 + 0.7 * off, n / 2 + 0.3 * off])
        at.append(translational_radius(grid, delta, X) / cells)
        ar.append(rotational_radius(grid, delta, X) / cells)
    return np.array(at), np.array(ar)


def assert_quoted(measured: float, quoted: str):
    half = 0.5 * 10.0 ** Decimal(quoted).as_tuple().exponent
    assert abs(measured - float(quoted)) <= half, (measured, quoted)


@pytest.mark.parametrize("cells", [1, 2, 3])
def test_effective_radii_match_the_readme_table(cells):
    """The README's ranges of a_t/c and a_r/c for c = h, 2h, 3h (measured: a_t 1.24506–1.25665,
    1.29762–1.29928, 1.30657–1.30753; a_r 1.84293–1.85166, 1.70386–1.70455, 1.67656–1.67675). The low
    end of the 2h a_t range comes from L/h = 64 (1.29762; 1.29775 at 32), so both boxes are needed."""
    at = np.concatenate([radii(cells, n)[0] for n in BOXES])
    ar = np.concatenate([radii(cells, n)[1] for n in BOXES])
    (at_lo, at_hi), (ar_lo, ar_hi) = README_TABLE[cells]
    assert_quoted(at.min(), at_lo)
    assert_quoted(at.max(), at_hi)
    assert_quoted(ar.min(), ar_lo)
    assert_quoted(ar.max(), ar_hi)
    # README: "the two box sizes agree to 0.05%" at each position, i.e. the Hasimoto and rotlet
    # corrections account for the periodic images (measured worst: 0.044%, a_t at c = 3h).
    for k in (0, 1):
        np.testing.assert_allclose(radii(cells, 32)[k], radii(cells, 64)[k], rtol=5e-4)


@pytest.mark.parametrize("kind", ["peskin4", "cosine"])
def test_rotational_radius_table_is_the_measured_one(kind):
    """`ROTATIONAL_RADIUS[kind]` (3 decimals, used for ζ_r = 8πμa_r³ of `couples=False` scenes) lies
    within its rounding, ½e-3, of the measured sub-grid range of a_r/c at L/h = 32 (box independence is
    asserted above). Measured: peskin4 1.84294–1.85166, 1.70387–1.70455, 1.67659–1.67675; cosine
    1.84294–1.85125, 1.70387–1.70417, 1.67647–1.67651: the same table serves both, since for c = h and 2h
    at the grid-aligned position both kernels are sampled at multiples of ½, where they agree (1/2,
    (2 + √2)/8, 1/4, (2 − √2)/8)."""
    table = ROTATIONAL_RADIUS[kind]
    assert len(table) == 3
    for cells, value in zip((1, 2, 3), table):
        ar = radii(cells, 32, kind)[1]
        assert ar.min() - 5e-4 <= value <= ar.max() + 5e-4, (kind, cells, value, ar)
        # scene.py's comment: the sub-grid spread of a_r is < 0.6% (measured 0.48% at c = h).
        assert ar.max() / ar.min() - 1 < 6e-3, (kind, cells, ar)
