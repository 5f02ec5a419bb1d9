"""The stability limit of the explicit step (`jaxrod.stable_dt`, `jaxrod.timestep`) and the Δt check of
`simulate`.

Stability is measured as in `scripts/validation/stability_limits.py`: the growth of a 10⁻⁷Δs perturbation of
an untwisted ring (all physical modes decay) over 400 steps."""

import warnings

import numpy as np
import pytest

import jaxrod
from jaxrod.scene import centered


def ring_scene(fluid, nodes, b=54.0):
    rod = jaxrod.ring(nodes, 2.5, 0, perturbation=(2, 0.01))
    if not isinstance(fluid, jaxrod.scene.Dry):
        rod = centered(rod, fluid.grid.length)
    return jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], b), fluid)


growth = jaxrod.timestep.perturbation_growth


@pytest.mark.parametrize("b", [5.4, 540.0])
def test_dry_limit_is_the_derived_bound(b):
    """Dry: the bound 2/max(4b/(ζΔs²) + b/ζ_r, 4a/(ζ_rΔs²)) is derived from the node-alternating mode
    of the discrete energy, so the true limit lies at it: 0.97× is stable (the perturbation decays),
    1.08× grows by orders of magnitude (the bisection of scripts/validation/stability_limits.py puts the
    limit at 0.994-1.014× the bound for b = 5.4 to 5400 and a up to 30; the margins cover that spread and the
    1% resolution of the bisection)."""
    scene = ring_scene(jaxrod.Dry(1.0, 1.0), 64, b)
    est = jaxrod.stable_dt(scene)
    ds = float(scene.rod.ds)
    assert est == pytest.approx(2 / (4 * b / ds**2 + b), rel=1e-12)  # the b term dominates here
    assert growth(scene, 0.97 * est) < 1.0
    assert not growth(scene, 1.08 * est) < 1e3


@pytest.mark.parametrize("kind", ["stokes", "ns"])
def test_grid_limit_within_the_fitted_band(kind):
    """n = 16, c = h, 48 nodes. Stokes: Δt* = 2μc²/(C_b b); NS: Δt* = C c²√(ρ/b), constants
    fitted to the bisection of scripts/validation/stability_limits.py, whose measured/estimate ratios over b,
    a, h, c and μ lie in the band of `jaxrod.timestep` (README). 0.9× the estimate is stable; 1.4× is not
    (both outside that band)."""
    g = jaxrod.Grid(16, 10.0)
    fluid = jaxrod.Stokes(g, 0.01) if kind == "stokes" else jaxrod.NavierStokes(g, 1.0, 0.01)
    scene = ring_scene(fluid, 48)
    est = jaxrod.stable_dt(scene)
    assert growth(scene, 0.9 * est) < 1e3
    assert not growth(scene, 1.4 * est) < 1e3


def test_simulate_checks_dt():
    """Above the estimate `simulate` warns (default) or refuses with the suggested Δt; below, silent."""
    scene = ring_scene(jaxrod.Dry(1.0, 1.0), 16)
    est = jaxrod.stable_dt(scene)
    dt = 2 * est
    with pytest.warns(jaxrod.StabilityWarning, match="stability limit"):
        jaxrod.simulate(scene, 2 * dt, dt, progress=False)
    with pytest.raises(ValueError, match=r"Suggested: dt <= "):
        jaxrod.simulate(scene, 2 * dt, dt, progress=False, check_dt="raise")
    with pytest.raises(ValueError, match="check_dt must be one of"):
        jaxrod.simulate(scene, 2 * dt, dt, progress=False, check_dt="maybe")
    with pytest.raises(ValueError, match="check_dt must be one of"):  # checked for every method
        jaxrod.simulate(scene, 2 * dt, dt, progress=False, method="adaptive", check_dt="maybe")

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jaxrod.simulate(scene, 2 * dt, dt, progress=False, check_dt="off")
        tr = jaxrod.simulate(scene, 0.4 * est * 4, 0.4 * est, progress=False)
    assert np.all(np.isfinite(tr.X))
