"""The construction checks of issue 28 refuse only what is wrong: the accepted side of each (the refused side
is in tests/test_bad_inputs.py, API_CONSTRUCTORS)."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.scene import centered

GRID = jaxrod.Grid(8, 4.0)
ROD = centered(jaxrod.ring(16, 1.0, 1, perturbation=(2, 0.1)), 4.0)
M = jaxrod.Moduli(1.0, 10.0)


def test_highest_resolved_mode_and_twist_are_accepted():
    """Mode (n − 1)//2 and twist just below n/2 are the largest the triads resolve: accepted, and mode 7
    on 16 triads is not the same centerline as any lower mode."""
    rod = jaxrod.ring(16, 1.0, 7, perturbation=(7, 0.1))
    z = np.asarray(rod.X)[:, 2]
    theta = 2 * np.pi * (np.arange(16) + 0.5) / 16
    np.testing.assert_allclose(z, 0.1 * np.cos(7 * theta), atol=1e-15)
    jaxrod.straight(8, 1.0, twist=3.99)


def test_delta_support_just_inside_the_box_is_accepted():
    """A support of 8 cells in a box of 12 (c = 2h), and the default c = h (4 cells) in a box of 8."""
    grid = jaxrod.Grid(12, 6.0)
    jaxrod.Stokes(grid, 1.0, jaxrod.Delta(2 * grid.h))
    jaxrod.NavierStokes(GRID, 1.0, 1.0)  # the default c = h: 4 cells of 8


def test_memory_figure_is_a_lower_bound_of_the_fields():
    """The n = 4096 refusal states 4.95 TB: the force, the velocity (3n³ each) and the rfftn of a vector
    field (3n²(n/2 + 1) complex) in float64, which is what the message says it counts."""
    n = 4096
    want = 2 * 3 * n**3 * 8 + 3 * n * n * (n // 2 + 1) * 16
    with pytest.raises(ValueError, match=r"would need 4\.95 TB") as info:
        jaxrod.Stokes(jaxrod.Grid(n, 1.0), 1.0)
    assert f"{want / 1e12:.3g} TB" in str(info.value)


def test_divergence_free_u_is_accepted_in_both_symbol_sets():
    """The output of `stokes_solve` (divergence-free to round-off in the grid's symbols) is accepted, for
    central-difference and spectral grids alike; adding a gradient field is refused."""
    for spectral in (False, True):
        grid = jaxrod.Grid(8, 4.0, spectral=spectral)
        x = grid.coordinates()
        f = jnp.stack(
            [
                jnp.sin(2 * np.pi * x[1] / 4.0),
                jnp.cos(2 * np.pi * x[2] / 4.0),
                jnp.sin(2 * np.pi * x[0] / 4.0),
            ]
        )
        f = f + 0.3 * jnp.cos(2 * np.pi * (x[0] + x[1]) / 4.0)
        u = jaxrod.stokes_solve(grid, f, 1.0)
        jaxrod.Scene(ROD, M, jaxrod.NavierStokes(grid, 1.0, 1.0), u=u)
        bad = u + jnp.stack([jnp.sin(2 * np.pi * x[0] / 4.0), 0 * x[0], 0 * x[0]])
        with pytest.raises(ValueError, match=r"Scene: u must be discretely divergence-free"):
            jaxrod.Scene(ROD, M, jaxrod.NavierStokes(grid, 1.0, 1.0), u=bad)


def test_contact_with_some_pair_left_is_prepared():
    """A distance below the exclusion's reach prepares; the same distance on two rods too (pairs across
    rods are never excluded, so a large distance there is not refused)."""
    ring = jaxrod.ring(32, 1.0, 0)
    term = jaxrod.Contact(0.1).prepare((ring,))
    assert term.exclude < 16
    two = (ring, ring.translated([0.0, 0.0, 0.5]))
    assert jaxrod.Contact(3.0).prepare(two).exclude >= 16
