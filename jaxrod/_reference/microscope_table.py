"""The set-up of the identifiability table (`scripts/validation/identifiability_table.py`, whose docstring
states the protocol): the twisted ring of `fit_ring.case` in `Dry`, `Stokes` and `NavierStokes`, its
observed trajectories, the synthetic microscope data (3-D, or 2-D along an oblique axis) and the fit's
settings.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np

import jaxrod
from jaxrod._reference.fit_ring import EVERY_T, T_OBS, case
from jaxrod.rod.rotation import expmap

TRUE = {"a12": 0.3, "a3": 0.2}
LK = 5  # the ring's linking number (twist 5, planar centerline: Wr = 0)
R = 2.5  # the ring's radius
NOISE = 0.01 * R  # 1% of R on every recorded coordinate
POINTS = 30  # tracked points per frame
DRAG = 0.1  # Dry: ζ = ζ_r, the buckling then grows at about the Stokes rate
TILT = (0.7, 0.0, 0.0)  # rotation vector (rad) of the oblique view: 40° about the scene's x axis
K_DEPTH = 6  # depth coefficients of the 2-D lift: harmonics 1 (the tilt), 2 and 3 (the perturbation)
K_TWIST = 0  # periodic twist coefficients (the true twist is uniform)
CLEAN_FIRST = False  # diagnostic: the first frame (the initial rod's, twist unknown) without noise
MODES = None  # harmonics of the first frame's smooth fit (None: InitialState's default, 30 // 4 = 7)
STEPS = 15  # LM iterations at most (from the truth)
STEPS_FAR = 40  # LM iterations at most (the convergence case, from 30% off)
# The observations' step (another step, or stepper, than the fits').
OBSERVE = {"stokes": (0.002, None), "ns": (0.002, None), "dry": (0.01, "rkc")}
# The fits' step.
FIT = {"stokes": (0.5, "rkc"), "ns": (0.01, None), "dry": (0.5, "rkc")}


def _stepper(name):
    return jaxrod.RKC() if name == "rkc" else None


def scene(model: str, a=TRUE["a12"], a3=TRUE["a3"]) -> jaxrod.Scene:
    """The ring with moduli (a, a, a₃) in `model` ("dry", "stokes", "ns")."""
    if model == "dry":
        sc = case(a, a3)
        return jaxrod.Scene(sc.rods[0], sc.moduli, jaxrod.Dry(DRAG, DRAG))
    return case(a, a3, model=model)


@functools.cache
def trajectory(model: str) -> jaxrod.Trajectory:
    """The true trajectory, frames every 0.5 from t = 0 to 6."""
    dt, st = OBSERVE[model]
    return jaxrod.solve(scene(model), T_OBS, dt, save_every=round(EVERY_T / dt), stepper=_stepper(st))


def projection() -> np.ndarray:
    """The (2, 3) matrix of the oblique view: the scene turned by `TILT`, then x, y."""
    Rm = np.asarray(expmap(jnp.asarray(TILT, jnp.float64)), np.float64)
    return Rm[:2]


def observations(model: str, data: str, twist: str, seed: int) -> jaxrod.Observations:
    """The noisy tracked centerlines of one seed: frames 1 … 12 (twist known: the scene's rod is the
    initial state) or 0 … 12 (twist unknown: frame 0 builds the initial rod)."""
    frames = slice(1, None) if twist == "known" else None
    project = None if data == "3d" else projection()
    obs = jaxrod.observe(
        trajectory(model), points=POINTS, project=project, noise=NOISE, seed=seed, frames=frames
    )
    if CLEAN_FIRST and twist == "unknown":
        clean = jaxrod.observe(trajectory(model), points=POINTS, project=project, frames=slice(0, 1))
        X = np.concatenate([np.asarray(clean.X), np.asarray(obs.X)[1:]])
        obs = jaxrod.Observations(obs.t, X, project=obs.project)
    return obs


def initial_state(data: str, lk="fit") -> jaxrod.InitialState:
    depth = K_DEPTH if data == "2d" else 0
    return jaxrod.InitialState(depth=depth, twist=K_TWIST, lk=lk, lk_start=float(LK), modes=MODES)


def fit_settings(model: str) -> dict:
    dt, st = FIT[model]
    return {"dt": dt, "stepper": _stepper(st)}


def settings() -> dict:
    return {
        "true": TRUE,
        "lk": LK,
        "radius": R,
        "noise": NOISE,
        "points": POINTS,
        "frames": "t = 0.5 ... 6 every 0.5 compared (12); frame 0 the initial rod (twist unknown)",
        "dry_drag": DRAG,
        "tilt_rotation_vector": TILT,
        "depth_coefficients": K_DEPTH,
        "twist_coefficients": K_TWIST,
        "solver": "optimistix.GaussNewton(rtol=1e-6, atol=1e-8) (or LevenbergMarquardt: --optimizer lm)",
        "steps": STEPS,
        "steps_far": STEPS_FAR,
        "observed_with": {k: {"dt": v[0], "stepper": v[1] or "midpoint"} for k, v in OBSERVE.items()},
        "fitted_with": {k: {"dt": v[0], "stepper": v[1] or "midpoint"} for k, v in FIT.items()},
    }
