"""Periodic Stokeslet and rotlet of the regularized delta: the effective radii a_t/c and a_r/c are
properties of the kernel, independent of the box size L/h and of the sub-grid position (to 1%)."""

import numpy as np
import pytest

import jaxrod
from jaxrod.hydrodynamic import rotational_radius, translational_radius


@pytest.mark.parametrize("r", [1, 2, 3])
def test_effective_radii_are_kernel_properties(r):
    h = 1.0
    at, ar = [], []
    for n in (32, 64):  # two box sizes L/h, the Hasimoto correction accounting for the images
        grid = jaxrod.Grid(n, n * h)
        delta = jaxrod.Delta(r * h)
        for off in (0.0, 0.25, 0.5):  # grid-aligned, quarter and half cell
            X = np.array([n / 2 + off, n / 2 + 0.7 * off, n / 2 + 0.3 * off]) * h
            at.append(translational_radius(grid, delta, X) / (r * h))
            ar.append(rotational_radius(grid, delta, X) / (r * h))
    at, ar = np.array(at), np.array(ar)
    # Measured spreads (max/min − 1): a_t 0.93%, 0.13%, 0.07% and a_r 0.48%, 0.04%, 0.01% for
    # c = h, 2h, 3h: the c = h kernel is the least translation-invariant, as expected of 4-point support.
    assert at.max() / at.min() - 1 < 0.01, at
    assert ar.max() / ar.min() - 1 < 0.01, ar
    # Same value in both boxes at each position: the periodic corrections are right (0.05%).
    np.testing.assert_allclose(at[:3], at[3:], rtol=1e-3)
    np.testing.assert_allclose(ar[:3], ar[3:], rtol=1e-3)
