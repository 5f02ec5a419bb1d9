"""The builder from a flat config of the `jaxrod` command line to a Scene (`build`, `terms`, `run`), and
the checks of a config that need the rod (`resolve`).

The named run configurations (`PRESETS`, `DESCRIPTIONS`), the keys of a config (each with a type, a
default, an accepted range and the models and rod shapes it applies to) and the checks of each key on its
own are `jaxrod.frontends.schema`'s, which needs no JAX: `KEYS`, `Key`, `ConfigError`, `check_keys`,
`check_run`, `key_table`, `as_toml`. This module gathers those names too, so that `jaxrod.presets` is the
one public module of the command line's configs.

`config(preset, **overrides)` checks every value against its key (type, range, choices, and that the key
applies to the chosen model and shape) and raises `ConfigError` (a `ValueError`) naming the key, the value
and what is accepted. A preset's keys that do not apply after an override (e.g. `rho` of `michell` with
`model="stokes"`) are dropped; keys the caller gives that do not apply are errors. The result holds every
key that applies (missing ones at their defaults), typed: it is what `run` stores in the HDF5 attribute
`config`, from which `jaxrod resume` rebuilds the scene. `resolve` adds to the checks of the keys
(`check_keys`) those that need the rod: that it fits in the box, that contact does not push at once.
`check_run` checks the run keys against each other (`method` and `model`, t1/dt a whole number of steps);
`run` and the command line call it, `config` and `build` do not (a scene built from a config need not be
run to its t1).
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np

from ..analysis.analytic import helix_curvatures
from ..coupling.delta import Delta
from ..fluid.grid import Grid
from ..rod.rod import Moduli, Rod, helix, ring, straight
from ..scene import Dry, NavierStokes, Scene, Stokes, centered
from .schema import (
    CLOSED_SHAPES,
    DESCRIPTIONS,
    EX4,
    FLUID_MODELS,
    FREE_MODELS,
    GRID_MODELS,
    INERTIAL_MODELS,
    KEYS,
    KINDS,
    METHODS,
    MODELS,
    OPEN_SHAPES,
    PRESETS,
    SEED_MAX,
    SHAPES,
    THERMAL_MODELS,
    ConfigError,
    Key,
    _unknown,  # noqa: F401  (the command line's import)
    as_toml,
    check_keys,
    check_run,
    config_dict,
    key_table,
)

__all__ = [
    "CLOSED_SHAPES",
    "CONTACT_ALL_PAIRS",
    "DESCRIPTIONS",
    "EX4",
    "FLUID_MODELS",
    "FREE_MODELS",
    "GRID_MODELS",
    "INERTIAL_MODELS",
    "KEYS",
    "KINDS",
    "METHODS",
    "MODELS",
    "OPEN_SHAPES",
    "PRESETS",
    "SEED_MAX",
    "SHAPES",
    "THERMAL_MODELS",
    "TRANSLATIONAL_RADIUS",
    "ConfigError",
    "Key",
    "as_toml",
    "build",
    "check_keys",
    "check_run",
    "config",
    "config_dict",
    "contact_distance",
    "key",
    "memory",
    "require_memory",
    "key_table",
    "resolve",
    "run",
    "terms",
]


def resolve(base: dict, overrides: dict) -> dict:
    """The checked, complete config of `base` updated by `overrides`.

    First the checks of each key on its own (`check_keys`): every value against its key (`Key.check`); a
    key of `overrides` that does not apply to the resulting model and shape raises, one of `base` is
    dropped; keys that apply and are missing get their defaults. Then those that need the rod: the rings of
    `hopf` link, contact does not push the initial rod at once, and for grid models the rod fits in the
    box (the run keys are checked against each other by `check_run`, as `run` does). **Raises:**
    `ConfigError` naming the key (its `key`); `TypeError` if `base` or `overrides` is not a dict."""
    config_dict("resolve", "base", base)
    config_dict("resolve", "overrides", overrides)
    cfg = check_keys(base, overrides)
    model, shape = cfg["model"], cfg["shape"]

    def blame(*names):
        return next((n for n in names if n in overrides), names[0])

    # before any rod is made (the checks below make the initial rods of some shapes): at the least 4
    # bytes a number, whatever the dtype; `build` checks again with its own
    require_memory(cfg, 4)

    if shape == "hopf" and cfg["offset"] >= 2:
        raise ConfigError(
            "offset",
            f"offset (the distance between the rings' centres, in radii) must be < 2 for the rings to link "
            f"(got offset = {cfg['offset']:g}): the second ring must pass through the first one's disc",
        )
    if cfg.get("contact_stiffness", 0.0) > 0:
        d = contact_distance(cfg)
        gap, what = _initial_gap(cfg)
        if gap is not None and gap <= d:
            given_d = cfg.get("contact_distance", 0.0) > 0
            names = ("contact_distance", *what) if given_d else (*what, "contact_stiffness")
            raise ConfigError(
                blame(*names),
                f"the initial rod has points {gap:.3g} apart ({what[0]} = "
                f"{cfg[what[0]]:g}), "
                f"within the contact distance d = {d:.3g}: they would repel at once; take a larger {what[0]} "
                "or a smaller contact_distance",
            )
    if model in GRID_MODELS:
        L = cfg["length"]
        if shape in ("helix", "hopf"):
            span = np.ptp(np.concatenate([np.asarray(x) for x in _points(cfg)]), axis=0)
            if span.max() >= L:
                names = {"helix": ("rod_length", "radius", "pitch"), "hopf": ("radius", "offset")}[shape]
                name = blame(*names, "length")
                raise ConfigError(
                    name,
                    f"the {shape} spans {span.max():.3g} along {'xyz'[int(np.argmax(span))]}, which must be "
                    f"< length = {L:g} for it to fit in the box (got {name} = "
                    f"{cfg[name]:g})",
                )
        elif shape == "ring":
            for name in ("radius", "amplitude"):
                if abs(cfg[name]) >= L / 2:
                    raise ConfigError(
                        blame(name, "length"),
                        f"|{name}| must be < length/2 = {L / 2:g} for the ring to fit in the box (got "
                        f"{name} = {cfg[name]:g}, length = {L:g})",
                    )
        elif cfg["rod_length"] >= L:
            raise ConfigError(
                blame("rod_length", "length"),
                f"rod_length must be < length = {L:g} for the rod to fit in the box (got "
                f"rod_length = {cfg['rod_length']:g})",
            )
    return cfg


TRANSLATIONAL_RADIUS = 1.25
"""a_t/c, the translational radius of Peskin's 4-point delta in units of its width c (1.245–1.257 for
c = h, 1.30 for 2h, 1.31 for 3h; `jaxrod.coupling.hydrodynamic`, docs/model.md): the hydrodynamic radius
of the rod, from which the default contact distance 2a_t = 2.5c follows."""


CONTACT_ALL_PAIRS = 512
"""The presets' `Contact` evaluates every pair of segments up to this many segments in all (`terms`),
Contact's own choice (`method="auto"`) above."""


def contact_distance(cfg: dict) -> float:
    """The contact distance d of a config: `contact_distance`, else the rod's diameter 2a_t = 2.5c for the
    grid models (c = delta_cells·h, a_t the delta's translational radius, `TRANSLATIONAL_RADIUS`), 2ε for
    free-space (the blob's radius ε), else (dry) 2Δs."""
    if cfg.get("contact_distance", 0.0) > 0:
        return cfg["contact_distance"]
    if cfg["model"] in GRID_MODELS:
        return 2 * TRANSLATIONAL_RADIUS * cfg["delta_cells"] * cfg["length"] / cfg["n"]
    if cfg["model"] in FREE_MODELS:
        return 2 * cfg["epsilon"]
    arc = 2 * math.pi * cfg["radius"] if cfg["shape"] in CLOSED_SHAPES else cfg["rod_length"]
    return 2 * arc / cfg["nodes"]


def memory(cfg: dict, itemsize: int) -> dict[str, float]:
    """A lower bound of the memory (bytes) that the scene of a (checked) config holds in a step, by the key
    that sets it: `n`, the force density and the velocity on the grid (3n³ numbers each, for the grid
    models), and `nodes`, each rod's positions and triads before and after the step (2 × 12 numbers per
    node); `itemsize`: bytes per number."""
    rods = 2 if cfg["shape"] == "hopf" else 1
    out = {"nodes": 2 * 12 * cfg["nodes"] * rods * itemsize}
    if cfg["model"] in GRID_MODELS:
        out["n"] = 2 * 3 * cfg["n"] ** 3 * itemsize
    return out


def require_memory(cfg: dict, itemsize: int, where: str = "") -> None:
    """Refuse a config whose scene cannot fit in memory (`memory`, against `jaxrod._memory.available`)
    before anything is allocated. The message names the key that needs most (`n` or `nodes`), its value
    and the figure; `where` prefixes it (without one, `itemsize` is a lower bound: "4 bytes or more").
    **Raises:** `ConfigError` naming that key."""
    from .._memory import require

    need = memory(cfg, itemsize)
    key = max(need, key=need.get)
    size = f"{itemsize} bytes{'' if where else ' or more'}"
    if key == "n":
        subject = f"the grid of n = {cfg['n']}"
        what = f"its force density and velocity (2 × 3n³ numbers of {size}), with the rod,"
    else:
        subject = f"the rod of nodes = {cfg['nodes']}"
        what = f"its positions and triads before and after a step (24 numbers a node, of {size})"
    hint = "Take a smaller n." if key == "n" else "Take fewer nodes."
    try:
        require(f"{where}{subject}", what, sum(need.values()), hint)
    except ValueError as e:
        raise ConfigError(key, str(e)) from None


def _rotate(rod: Rod, Q) -> Rod:
    """The rod turned by the rotation matrix Q (points and the rows of every triad), on the host (in JAX,
    op by op, each product compiled a program of its own)."""
    X, D = np.asarray(rod.X), np.asarray(rod.D)
    Q = np.asarray(Q, X.dtype)
    return Rod(jnp.asarray(X @ Q.T), jnp.asarray(D @ Q.T), rod.ds, closed=rod.closed)


def _shifted(rod: Rod, shift) -> Rod:
    X = np.asarray(rod.X)
    return Rod(jnp.asarray(X + np.asarray(shift, X.dtype)), rod.D, rod.ds, closed=rod.closed)


def _rods(cfg: dict, dtype=None) -> list[Rod]:
    """The initial rods of a (resolved) config, before centring in the box: one, or two for `hopf` (the
    second ring turned into the xz-plane, x → x, y → z, and moved to x = offset·R, so that it passes
    through the first ring's disc at x = (offset − 1)R and outside it at (offset + 1)R)."""
    shape, nodes = cfg["shape"], cfg["nodes"]
    if shape == "straight":
        return [straight(nodes, cfg["rod_length"], dtype=dtype)]
    if shape == "helix":
        return [helix(nodes, cfg["radius"], cfg["pitch"], cfg["rod_length"], dtype=dtype)]
    amp, R = cfg["amplitude"], cfg["radius"]
    pert = (cfg["mode"], amp) if amp else None
    first = ring(nodes, R, cfg["twist"], perturbation=pert, dtype=dtype)
    if shape == "ring":
        return [first]
    second = ring(nodes, R, cfg["twist2"], perturbation=pert, dtype=dtype)
    xz = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]  # a quarter turn about x: y → z
    return [first, _shifted(_rotate(second, xz), (cfg["offset"] * R, 0.0, 0.0))]


def _points(cfg: dict) -> list[np.ndarray]:
    return [np.asarray(r.X, np.float64) for r in _rods(cfg)]


def _initial_gap(cfg: dict):
    """`(gap, keys)`: the smallest distance between parts of the initial rod that contact must keep
    apart, and the keys that set it, or `(None, ())` where there are none (a ring, a straight rod, a helix
    of one turn or less): for `hopf` the distance between the rings, for a helix that between its
    neighbouring turns, pitch·cos(α), α the pitch angle."""
    if cfg["shape"] == "hopf":
        X1, X2 = _points(cfg)
        gap = float(np.sqrt(np.min(np.sum((X1[:, None] - X2[None]) ** 2, -1))))
        return gap, ("offset", "radius")
    if cfg["shape"] == "helix":
        turn = math.hypot(2 * math.pi * cfg["radius"], cfg["pitch"])
        if cfg["rod_length"] > turn:
            return cfg["pitch"] * 2 * math.pi * cfg["radius"] / turn, ("pitch", "radius")
    return None, ()


def config(preset: str | None = None, **overrides) -> dict:
    """A full, checked config: the preset's values (default `michell`) updated by `overrides` (see
    `resolve`). **Raises:** `ValueError` for an unknown preset; `ConfigError` (a `ValueError`) naming the
    key for an unknown key, a value of the wrong type or out of range, or a key that does not apply;
    `TypeError` for a preset that is not a name."""
    name = "michell" if preset is None else preset
    if not isinstance(name, str):
        got = f"{type(name).__name__} {name!r}"
        raise TypeError(f"config: preset must be the name of a preset ({', '.join(PRESETS)}); got {got}")
    if name not in PRESETS:
        raise ValueError(f"config: unknown preset {name!r}; presets: {', '.join(PRESETS)}")
    return resolve(PRESETS[name], overrides)


def build(cfg: dict, dtype=None) -> Scene:
    """The `Scene` of a config (checked by `resolve`; missing keys at their defaults), the rod centred in
    the box for grid fluids, and for free-space with a `wall` (the plane z = 0) moved up so that its
    lowest point is `wall_gap` above it. `dtype`: `"float32"` or `"float64"` (default JAX's default
    float; float64 needs `jax_enable_x64`). **Raises:** `ConfigError` as `resolve`."""
    cfg = resolve({}, config_dict("build", "cfg", cfg))
    try:
        parsed = jnp.dtype(dtype) if dtype is not None else jnp.result_type(float)
    except TypeError:  # not a dtype at all: NumPy's "data type 'x' not understood"
        parsed = None
    if parsed not in (jnp.float32, jnp.float64):
        raise ValueError(
            f"build: dtype must be float32 or float64; got {parsed if parsed is not None else repr(dtype)}"
        )
    dtype = parsed
    if dtype == jnp.float64 and not jax.config.jax_enable_x64:
        raise ValueError("build: dtype float64 needs jax.config.update('jax_enable_x64', True)")
    require_memory(cfg, dtype.itemsize, "build: ")
    model = cfg["model"]
    rods = _rods(cfg, dtype)
    b = cfg["b"]
    kappa = [cfg["kappa1"], cfg["kappa2"], cfg["kappa3"]]
    if cfg["shape"] == "helix" and cfg["natural"]:  # jaxrod.helix's triads are Frenet frames: K = (0, κ, τ)
        curvature, torsion = helix_curvatures(cfg["radius"], cfg["pitch"])
        kappa = [kappa[0], kappa[1] + curvature, kappa[2] + torsion]
    moduli = Moduli(
        jnp.asarray([cfg["a"], cfg["a"], cfg["a3"]], dtype),
        jnp.asarray([b, b, cfg.get("b3", b)], dtype),
        jnp.asarray(kappa, dtype),
    )
    kT = cfg.get("kT", 0.0)
    if model == "dry":
        drag, rotational = (jnp.asarray(cfg[k], dtype) for k in ("drag", "rotational_drag"))
        fluid = Dry(drag, rotational, kT=jnp.asarray(kT, dtype))
        return _scene(cfg, rods, moduli, fluid, {})
    if model in FREE_MODELS:
        # imported here, as `jaxrod.FreeSpace` is loaded on first use (the messages that list the models
        # with a parameter name the loaded ones)
        from ..scene.free_space import FreeSpace

        wall = cfg["wall"]
        if wall:  # the wall z = 0, the rods' lowest point wall_gap above it
            low = min(
                float(np.min(np.concatenate([np.asarray(r.X), np.asarray(r.triad_points())])[:, 2]))
                for r in rods
            )
            rods = [_shifted(r, (0.0, 0.0, cfg["wall_gap"] - low)) for r in rods]
        mu, eps = jnp.asarray(cfg["mu"], dtype), jnp.asarray(cfg["epsilon"], dtype)
        thermal = {"kT": jnp.asarray(kT, dtype)} if kT > 0 else {}  # FreeSpace's kT: unbounded only
        fluid = FreeSpace(mu, eps, wall=jnp.asarray(0.0, dtype) if wall else None, **thermal)
        return _scene(cfg, rods, moduli, fluid, {"couples": cfg["couples"]})
    grid = Grid(cfg["n"], cfg["length"], dtype=dtype)
    delta = Delta(cfg["delta_cells"] * grid.h, cfg["kernel"])
    if len(rods) == 1:
        rods = [centered(rods[0], grid.length)]
    else:  # the rods' common centroid at the centre of the box
        centroid = jnp.mean(jnp.concatenate([r.X for r in rods]), axis=0)
        rods = [_shifted(r, 0.5 * grid.length - centroid) for r in rods]
    if model == "stokes":
        fluid = Stokes(grid, cfg["mu"], delta, kT=kT)
    else:
        fluid = NavierStokes(grid, cfg["rho"], cfg["mu"], delta, advect=model == "navier-stokes")
    return _scene(cfg, rods, moduli, fluid, {"couples": cfg["couples"]})


def terms(cfg: dict, rods) -> tuple:
    """The energy terms of a (resolved) config on its initial (centred) rods: `Contact` (contact_stiffness
    > 0, at `contact_distance(cfg)`), a `Tether` of the first point where it starts (clamp_stiffness >
    0), a `Motor` turning triad 0 about z (motor_rate ≠ 0) and a `BodyForce` along z (force_z ≠ 0)."""
    from ..loads.contact import Contact
    from ..loads.terms import BodyForce, Motor, Tether

    out = []
    if cfg.get("contact_stiffness", 0.0) > 0:
        # Every pair up to CONTACT_ALL_PAIRS segments: the cell list's capacity is fixed from the initial
        # rods (`Contact.prepare`), and rods that buckle into each other crowd more segments into a cell
        # than at the start (linked-rings overflowed it); S²/2 distances cost less than the Stokes solves.
        # Below ALL_PAIRS_UP_TO segments "auto" is that too, with a run's list of every partner (it
        # cannot overflow), whose pair evaluation is skipped while no pair is in range.
        from ..loads.contact import ALL_PAIRS_UP_TO

        S = sum(r.D.shape[-3] for r in rods)
        method = "all_pairs" if ALL_PAIRS_UP_TO <= S <= CONTACT_ALL_PAIRS else "auto"
        out.append(Contact(contact_distance(cfg), cfg["contact_stiffness"], method=method))
    if cfg.get("clamp_stiffness", 0.0) > 0:
        out.append(Tether((0,), stiffness=cfg["clamp_stiffness"], rod_at=rods[0]))
    if cfg.get("motor_rate", 0.0) != 0:
        out.append(Motor(0, cfg["motor_rate"], cfg["motor_stiffness"], axis=(0.0, 0.0, 1.0), rod_at=rods[0]))
    if cfg.get("force_z", 0.0) != 0:
        out.append(BodyForce((0.0, 0.0, cfg["force_z"])))
    return tuple(out)


def _scene(cfg, rods, moduli, fluid, options) -> Scene:
    rod = tuple(rods) if cfg["shape"] == "hopf" else rods[0]
    return Scene(rod, moduli, fluid, terms=terms(cfg, rods), **options)


def key(cfg: dict):
    """The random key of a (resolved) config: `jax.random.key(seed)` for a thermal one (kT > 0), else
    `None` (a deterministic run)."""
    return jax.random.key(cfg["seed"]) if cfg.get("kT", 0.0) > 0 else None


def run(
    cfg: dict,
    out=None,
    *,
    progress: bool = True,
    command: str | None = None,
    overwrite: bool = False,
    dtype=None,
    seed_origin: str = "config",
):
    """Build the scene of a config and `jaxrod.simulate` it with the config's t1, dt, save_every and
    method, and for a thermal config (kT > 0) the key of its `seed` (`key`); the checked config (JSON)
    and the `command` are stored as HDF5 attributes (`config` is what `jaxrod resume` reads), and for a
    thermal config `seed` and `seed.origin`, where the seed came from (`seed_origin`: the command line
    says `"default"` when no seed was given, so the file tells that it ran with the default seed 0). An
    existing `out` is an error unless `overwrite` (`FileExistsError`, raised by `simulate` before any
    computing). `dtype` as in `build`. Returns the Trajectory."""
    from ..integrate.drivers import simulate

    cfg = resolve({}, config_dict("run", "cfg", cfg))
    check_run(cfg)
    attrs = {"config": json.dumps(cfg)} | ({"command": command} if command else {})
    k = key(cfg)
    if k is not None:
        attrs |= {"seed": cfg["seed"], "seed.origin": str(seed_origin)}
    return simulate(
        build(cfg, dtype),
        cfg["t1"],
        cfg["dt"],
        save_every=cfg["save_every"],
        out=out,
        progress=progress,
        method=cfg["method"],
        attrs=attrs,
        overwrite=overwrite,
        key=k,
    )
