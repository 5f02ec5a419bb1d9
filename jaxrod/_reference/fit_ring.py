"""The ring of the fitting studies (`scripts/bench/bench_fit.py`, whose docstring states it, and
`scripts/validation/fit_in_fluid.py`): IBAMR ex4's twisted ring at n = 16 with 48 nodes, perturbed out of
plane in modes 2 and 3, in Stokes (or Navier–Stokes) flow, and its observed trajectory.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import jax.numpy as jnp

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
