"""Named run configurations of the `jaxrod` command line, and the builder from a flat config to a Scene.

A config is a flat dict (TOML keys, `--set key=value`):

- `model`: `"navier-stokes"`, `"unsteady-stokes"`, `"stokes"` or `"dry"`.
- Fluid: `n` (grid points per side), `length` (box side L), `rho`, `mu`, `delta_cells` (c/h), `kernel`
  (`"peskin4"` or `"cosine"`); `Dry`: `drag`, `rotational_drag`.
- Rod: `shape` (`"ring"`, closed, or `"straight"`, open along x, of length `rod_length`), `nodes`
  (triads), `radius`, `twist` (integer turns), `mode` and `amplitude` of the out-of-plane perturbation.
- Moduli: `a` (a₁ = a₂), `a3`, `b` (b₁ = b₂, and b₃ unless `b3` is given), `kappa1`, `kappa2`, `kappa3`.
- Run: `couples`, `t1`, `dt`, `save_every` (steps between frames), `method` (`"midpoint"`,
  `"adaptive"` or `"rkc"`).
"""

from __future__ import annotations

import json

import jax.numpy as jnp

from .delta import Delta
from .grid import Grid
from .rod import Moduli, ring, straight
from .scene import Dry, NavierStokes, Scene, Stokes, centered

# IBAMR's examples/IB/explicit/ex4 (the twisted ring of Lim et al. 2008): L = 10, ρ = 1, μ = 0.01,
# n = 64, 200 nodes, R = 2.5, a = 0.3, a3 = 0.2, b = 54, twist 5, Δt = 0.01.
EX4 = {
    "model": "navier-stokes",
    "n": 64,
    "length": 10.0,
    "rho": 1.0,
    "mu": 0.01,
    "delta_cells": 1,
    "kernel": "peskin4",
    "shape": "ring",
    "nodes": 200,
    "radius": 2.5,
    "twist": 5,
    "mode": 2,
    "amplitude": 0.01,
    "a": 0.3,
    "a3": 0.2,
    "b": 54.0,
    "kappa1": 0.0,
    "kappa2": 0.0,
    "kappa3": 0.0,
    "couples": True,
    "t1": 100.0,
    "dt": 0.01,
    "save_every": 50,
    "method": "midpoint",
}

PRESETS = {
    "michell": dict(EX4),
    # Quasi-static, with Runge–Kutta–Chebyshev steps (`jaxrod.chebyshev`): the explicit midpoint step is
    # limited by b to Δt ≲ 2μc²/(0.0196 b) = 1.8e-3 here (`jaxrod.stable_dt`), and at 0.54× that it
    # blew up at t ≈ 20, when the buckled strands came within 0.3h of each other and the spectral radius
    # grew. RKC at Δt = 0.1 (54× the estimate) ran to t = 60 with a non-increasing energy and Lk = 5
    # at every saved frame, the strands 0.026 apart at the end (README, "Stiff rods").
    "michell-stokes": {
        **EX4,
        "model": "stokes",
        "n": 32,
        "nodes": 96,
        "dt": 0.1,
        "t1": 60.0,
        "save_every": 10,
        "method": "rkc",
    },
    # A perturbed ring below the Michell threshold relaxing back to the circle by local drag.
    "relax": {
        **EX4,
        "model": "dry",
        "drag": 1.0,
        "rotational_drag": 1.0,
        "nodes": 64,
        "twist": 2,
        "amplitude": 0.2,
        # explicit Δt below 2/max(4b/(ζΔs²) + b/ζ_r, 4a/(ζ_rΔs²)) = 5.5e-4 (`jaxrod.stable_dt`)
        "dt": 0.0004,
        "t1": 20.0,
        "save_every": 1000,
    },
    # An open straight rod with intrinsic curvature κ1 and twist κ3 relaxing to its helix by local drag
    # (curvature radius κ1/(κ1² + κ3²) = 0.8; explicit Δt limited by b/(ζ Δs²)).
    "helix": {
        **EX4,
        "model": "dry",
        "drag": 1.0,
        "rotational_drag": 1.0,
        "shape": "straight",
        "nodes": 40,
        "rod_length": 8.0,
        "twist": 0,
        "amplitude": 0.0,
        "a": 1.0,
        "a3": 1.0,
        "b": 20.0,
        "kappa1": 1.0,
        "kappa3": 0.5,
        "dt": 0.0002,
        "t1": 60.0,
        "save_every": 10000,
    },
}


def config(preset: str | None = None, **overrides) -> dict:
    """A full config: the preset's values (default `michell`) updated by `overrides` (unknown keys raise)."""
    name = preset or "michell"
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; presets: {', '.join(PRESETS)}.")
    cfg = dict(PRESETS[name])
    for k, v in overrides.items():
        if k not in EX4 and k not in ("drag", "rotational_drag", "rod_length", "b3", "preset"):
            raise ValueError(f"unknown config key {k!r}; known keys: {', '.join(sorted(EX4))} and more.")
        cfg[k] = v
    cfg.pop("preset", None)
    return cfg


def build(cfg: dict, dtype=None) -> Scene:
    """The `Scene` of a config (the rod centred in the box for grid fluids)."""
    dtype = dtype or jnp.result_type(float)
    model = cfg["model"]
    if cfg.get("shape", "ring") == "ring":
        amp = float(cfg.get("amplitude", 0.0))
        pert = (int(cfg["mode"]), amp) if amp else None
        rod = ring(int(cfg["nodes"]), float(cfg["radius"]), int(cfg["twist"]), perturbation=pert, dtype=dtype)
    elif cfg["shape"] == "straight":
        rod = straight(int(cfg["nodes"]), float(cfg["rod_length"]), dtype=dtype)
    else:
        raise ValueError(f"config: shape must be 'ring' or 'straight'; got {cfg['shape']!r}.")
    b = float(cfg["b"])
    moduli = Moduli(
        jnp.asarray([cfg["a"], cfg["a"], cfg["a3"]], dtype),
        jnp.asarray([b, b, float(cfg.get("b3", b))], dtype),
        jnp.asarray([cfg["kappa1"], cfg["kappa2"], cfg["kappa3"]], dtype),
    )
    if model == "dry":
        fluid = Dry(jnp.asarray(cfg["drag"], dtype), jnp.asarray(cfg["rotational_drag"], dtype))
    else:
        grid = Grid(int(cfg["n"]), float(cfg["length"]), dtype=dtype)
        delta = Delta(int(cfg["delta_cells"]) * grid.h, cfg.get("kernel", "peskin4"))
        rod = centered(rod, grid.length)
        if model == "stokes":
            fluid = Stokes(grid, cfg["mu"], delta)
        elif model in ("navier-stokes", "unsteady-stokes"):
            fluid = NavierStokes(grid, cfg["rho"], cfg["mu"], delta, advect=model == "navier-stokes")
        else:
            raise ValueError(
                f"config: model must be navier-stokes, unsteady-stokes, stokes or dry; got {model!r}."
            )
    return Scene(rod, moduli, fluid, couples=bool(cfg.get("couples", True)))


def run(cfg: dict, out=None, *, progress: bool = True, command: str | None = None):
    """Build the scene of a config and `jaxrod.simulate` it with the config's t1, dt, save_every and
    method; the config (JSON) and the `command` are stored as HDF5 attributes. Returns the Trajectory."""
    from .integrate import simulate

    attrs = {"config": json.dumps(cfg)} | ({"command": command} if command else {})
    return simulate(
        build(cfg),
        cfg["t1"],
        cfg["dt"],
        save_every=int(cfg["save_every"]),
        out=out,
        progress=progress,
        method=cfg.get("method", "midpoint"),
        attrs=attrs,
    )
