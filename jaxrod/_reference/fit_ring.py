"""The rings of the fitting studies: the 16-node Dry ring of `tests/inverse/test_fit.py` and the first-fit
benchmark (`dry_scene`, below), and (`scripts/bench/bench_fit.py`, whose docstring states it, and
`scripts/validation/fit_in_fluid.py`): IBAMR ex4's twisted ring at n = 16 with 48 nodes, perturbed out of
plane in modes 2 and 3, in Stokes (or Navier–Stokes) flow, and its observed trajectory.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

import jaxrod

T_OBS, EVERY_T = 6.0, 0.5  # observed every 0.5 up to t = 6 (it begins to buckle)
DT_REFERENCE = 0.002  # the explicit midpoint step of the observations (3.7x below its stability limit)


def case(a=0.3, a3=0.2, mu=0.01, model="stokes", rho=1.0, n=16):
    """The ring of the module docstring as a `Stokes` (or `NavierStokes`) scene."""
    g = jaxrod.Grid(n, 10.0)
    rod = jaxrod.scene.centered(jaxrod.ring(48, 2.5, 5, perturbation=[(2, 0.1), (3, 0.1)]), 10.0)
    if model == "stokes":
        fluid = jaxrod.Stokes(g, mu, jaxrod.Delta(g.h))
    else:
        fluid = jaxrod.NavierStokes(g, rho, mu, jaxrod.Delta(g.h))
    return jaxrod.Scene(rod, jaxrod.Moduli(jnp.stack(jnp.broadcast_arrays(a, a, a3)), 54.0), fluid)


def observed(scene=None, t1=T_OBS, dt=DT_REFERENCE, every=EVERY_T):
    scene = case() if scene is None else scene
    return jaxrod.solve(scene, t1, dt, save_every=round(every / dt))


# The Dry ring of `tests/inverse/test_fit.py` and `scripts/bench/bench_fit_first.py`.
A, A3, B = 0.3, 0.2, 54.0  # IBAMR ex4's moduli
# Δt = 1e-3 is within the explicit limit of the stiff stretch modes (b/(ζΔs²) ≈ 350); 300 steps reach
# t = 0.3, over which the mode-2 bend relaxes by about a third; a frame every 10 steps.
DT, T1, EVERY = 1e-3, 0.3, 10


def dry_rod():
    """A 16-node twisted ring (radius 1, twist 2: below Michell's threshold √3·a/a3 = 2.6), bent by modes 2
    and 3, with a non-uniform twist 0.3·cos θ and stretched by 3%: bending, twisting and stretching all
    relax, so the data constrain a, a3 and b."""
    r = jaxrod.ring(16, 1.0, 2, perturbation=[(2, 0.15), (3, 0.1)])
    th = 2 * np.pi * np.arange(16) / 16
    D = jaxrod.rotate_triads(r.D, (0.3 * np.cos(th))[:, None] * r.D[:, 2])
    return jaxrod.Rod(r.X * 1.03, D, r.ds)


def dry_scene(a, a3, b):
    """The ring of `dry_rod` with moduli (a, a, a3) and b, in local drag ζ = ζ_r = 1."""
    return jaxrod.Scene(dry_rod(), jaxrod.Moduli([a, a, a3], b), jaxrod.Dry(1.0, 1.0))
