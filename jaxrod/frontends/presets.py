"""Named run configurations of the `jaxrod` command line, the schema of their keys, and the builder from a
flat config to a Scene.

A config is a flat dict (TOML keys, `--set key=value`) of the keys of `KEYS`, each with a type, a default
(the `michell` preset's), an accepted range and the models (and rod shapes) it applies to; `key_table()`
lists them (`jaxrod presets`):

- `model`: `"navier-stokes"`, `"unsteady-stokes"`, `"stokes"` or `"dry"`.
- Grid fluids: `n` (grid points per side), `length` (box side L), `mu`, `delta_cells` (c/h), `kernel`
  (`"peskin4"` or `"cosine"`), `couples`; also `rho` for the two inertial models. `dry`: `drag`,
  `rotational_drag`.
- Rod: `shape` (`"ring"`, closed, or `"straight"`, open along z, of length `rod_length`), `nodes`
  (triads); for a ring `radius`, `twist` (integer turns), `mode` and `amplitude` of the out-of-plane
  perturbation.
- Moduli: `a` (a₁ = a₂), `a3`, `b` (b₁ = b₂, and b₃ unless `b3` is given), `b3`, `kappa1`, `kappa2`,
  `kappa3`.
- Run: `t1`, `dt`, `save_every` (steps between frames), `method` (`"midpoint"`, `"adaptive"` or `"rkc"`).

`config(preset, **overrides)` checks every value against its key (type, range, choices, and that the key
applies to the chosen model and shape) and raises `ConfigError` (a `ValueError`) naming the key, the value
and what is accepted. A preset's keys that do not apply after an override (e.g. `rho` of `michell` with
`model="stokes"`) are dropped; keys the caller gives that do not apply are errors. The result holds every
key that applies (missing ones at their defaults), typed: it is what `run` stores in the HDF5 attribute
`config`, from which `jaxrod resume` rebuilds the scene. `check_run` checks the run keys against each other
(`method` and `model`, t1/dt a whole number of steps); `run` and the command line call it, `config` and
`build` do not (a scene built from a config need not be run to its t1).
"""

from __future__ import annotations

import difflib
import json
import math
import re
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from ..coupling.delta import KINDS, Delta
from ..fluid.grid import Grid
from ..integrate.drivers import ALIASES
from ..rod.rod import Moduli, ring, straight
from ..scene import Dry, NavierStokes, Scene, Stokes, centered

MODELS = ("navier-stokes", "unsteady-stokes", "stokes", "dry")
GRID_MODELS = ("navier-stokes", "unsteady-stokes", "stokes")
INERTIAL_MODELS = ("navier-stokes", "unsteady-stokes")
SHAPES = ("ring", "straight")
METHODS = tuple(ALIASES)  # the method strings: aliases of the steppers (jaxrod.integrate.drivers)
_TRUE, _FALSE = ("true", "yes", "1"), ("false", "no", "0")


class ConfigError(ValueError):
    """A config value or key that is not accepted. `key` is the config key it is about; the message names
    the key, the value received and what is accepted."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def _show(value) -> str:
    return repr(value) if isinstance(value, str) else str(value)


@dataclass(frozen=True)
class Key:
    """One config key: `name`, `type` (`int`, `float`, `bool` or `str`, the latter with `choices`), its
    `default` (`None`: none, see `meaning`), the range of numbers (`low`, excluded when `strict`; `even`
    integers only) and the `models` and `shapes` it applies to."""

    name: str
    type: type
    default: object
    meaning: str
    low: float | None = None
    strict: bool = False
    even: bool = False
    choices: tuple = ()
    models: tuple = MODELS
    shapes: tuple = SHAPES

    def accepted(self) -> str:
        """What the key accepts, in words: "an integer ≥ 3", "a finite number > 0", "one of ..."."""
        if self.type is bool:
            return "true, false, yes, no, 1 or 0"
        if self.type is str:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        bound = "" if self.low is None else f" {'>' if self.strict else '≥'} {self.low:g}"
        if self.type is int:
            return ("an even integer" if self.even else "an integer") + bound
        return "a finite number" + bound

    def short(self) -> str:
        """What the key accepts, for the key table: "even ≥ 4", "> 0", "any", "ring|straight"."""
        if self.type is bool:
            return "true/false"
        if self.type is str:
            return "|".join(self.choices)
        bound = "any" if self.low is None else f"{'>' if self.strict else '≥'} {self.low:g}"
        return f"even {bound}" if self.even else bound

    def applies(self, model: str, shape: str) -> bool:
        """Whether the key is used by a config of this model and rod shape."""
        return model in self.models and shape in self.shapes

    def where(self) -> str:
        """The models and shapes the key applies to, in words."""
        parts = []
        if self.models != MODELS:
            names = {GRID_MODELS: "grid models", INERTIAL_MODELS: "inertial models"}
            parts.append(names.get(self.models, "/".join(self.models)))
        if self.shapes != SHAPES:
            parts.append(f"shape={'/'.join(self.shapes)}")
        return ", ".join(parts) or "all"

    def _reject(self, shown: str):
        raise ConfigError(self.name, f"{self.name} must be {self.accepted()} (got {shown})")

    def check(self, value, shown: str | None = None):
        """`value` as the key's type, or `ConfigError` naming the key, the value (`shown`, default its repr)
        and what is accepted. Never converts with loss: an integer key rejects 1.5, "1.5" and True."""
        shown = _show(value) if shown is None else shown
        if self.type is bool:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            if isinstance(value, (int, np.integer)) and value in (0, 1):
                return bool(value)
            if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
                return value.strip().lower() in _TRUE
            self._reject(shown)
        if self.type is str:
            if isinstance(value, str) and value in self.choices:
                return value
            self._reject(shown)
        if isinstance(value, (bool, np.bool_)):
            self._reject(shown)
        if self.type is int:
            if not isinstance(value, (int, np.integer)):
                self._reject(shown)
            v = int(value)
            if (self.even and v % 2) or (self.low is not None and v < self.low):
                self._reject(shown)
            return v
        if not isinstance(value, (int, float, np.integer, np.floating)):
            self._reject(shown)
        v = float(value)
        if not math.isfinite(v) or (
            self.low is not None and (v <= self.low if self.strict else v < self.low)
        ):
            self._reject(shown)
        return v

    def parse(self, text: str):
        """The value of a `--set key=TEXT`, read with the key's type (not guessed) and checked."""
        t = text.strip()
        if self.type is int:
            value = int(t) if re.fullmatch(r"[+-]?\d+", t) else t
        elif self.type is float:
            try:
                value = float(t)
            except ValueError:
                value = t
        else:
            value = t
        if isinstance(value, str) and self.type in (int, float):
            self._reject(text)
        return self.check(value, shown=text)


# Defaults: IBAMR's examples/IB/explicit/ex4 (the twisted ring of Lim et al. 2008): L = 10, ρ = 1,
# μ = 0.01, n = 64, 200 nodes, R = 2.5, a = 0.3, a3 = 0.2, b = 54, twist 5, Δt = 0.01. The keys that
# `michell` does not use have the `relax` and `helix` presets' values (b3 defaults to b).
_POS = dict(low=0.0, strict=True)
_RING = dict(shapes=("ring",))
KEYS: dict[str, Key] = {
    k.name: k
    for k in (
        Key("model", str, "navier-stokes", "fluid model (dry: local drag, no fluid)", choices=MODELS),
        Key("n", int, 64, "grid points per side of the periodic box", low=4, even=True, models=GRID_MODELS),
        Key("length", float, 10.0, "side L of the periodic box [0, L)³", **_POS, models=GRID_MODELS),
        Key("rho", float, 1.0, "fluid density ρ", **_POS, models=INERTIAL_MODELS),
        Key("mu", float, 0.01, "fluid viscosity μ", **_POS, models=GRID_MODELS),
        Key("delta_cells", int, 1, "width c of the IB delta in mesh widths, c/h", low=1, models=GRID_MODELS),
        Key("kernel", str, "peskin4", "IB delta kernel", choices=KINDS, models=GRID_MODELS),
        Key(
            "couples",
            bool,
            True,
            "exchange couples with the fluid (false: local rotational drag)",
            models=GRID_MODELS,
        ),
        Key("drag", float, 1.0, "drag ζ (force per length per velocity)", **_POS, models=("dry",)),
        Key(
            "rotational_drag",
            float,
            1.0,
            "rotational drag ζ_r (torque per length per angular velocity)",
            **_POS,
            models=("dry",),
        ),
        Key(
            "shape",
            str,
            "ring",
            "initial rod: ring (closed, xy-plane) or straight (open, along z)",
            choices=SHAPES,
        ),
        Key("nodes", int, 200, "number of triads of the rod", low=3),
        Key("radius", float, 2.5, "ring radius R", **_POS, **_RING),
        Key("twist", int, 5, "turns of the triads about the tangent per loop", **_RING),
        Key(
            "mode", int, 2, "mode of the out-of-plane perturbation z = amplitude·cos(mode·θ)", low=1, **_RING
        ),
        Key("amplitude", float, 0.01, "amplitude of that perturbation (0: none)", **_RING),
        Key("rod_length", float, 8.0, "length of the straight rod", **_POS, shapes=("straight",)),
        Key("a", float, 0.3, "bend modulus a₁ = a₂", **_POS),
        Key("a3", float, 0.2, "twist modulus a₃", **_POS),
        Key("b", float, 54.0, "shear modulus b₁ = b₂ (and stretch b₃ unless b3 is given)", **_POS),
        Key("b3", float, None, "stretch modulus b₃ (default: b)", **_POS),
        Key("kappa1", float, 0.0, "intrinsic curvature κ₁"),
        Key("kappa2", float, 0.0, "intrinsic curvature κ₂"),
        Key("kappa3", float, 0.0, "intrinsic twist κ₃"),
        Key("t1", float, 100.0, "final time", low=0.0),
        Key("dt", float, 0.01, "time step (t1/dt must be a whole number of steps)", **_POS),
        Key("save_every", int, 50, "steps between saved frames", low=1),
        Key(
            "method", str, "midpoint", "time stepper (adaptive and rkc: stokes and dry only)", choices=METHODS
        ),
    )
}


def _applicable(d: dict) -> dict:
    model, shape = d.get("model", KEYS["model"].default), d.get("shape", KEYS["shape"].default)
    return {k: v for k, v in d.items() if KEYS[k].applies(model, shape)}


EX4 = {
    k.name: k.default for k in KEYS.values() if k.default is not None and k.applies("navier-stokes", "ring")
}

DESCRIPTIONS = {
    "michell": "IBAMR ex4's twisted ring (twist 5) in Navier–Stokes: n = 64, 200 nodes, t1 = 100",
    "michell-stokes": "the same ring in quasi-static Stokes flow: n = 32, 96 nodes, RKC, Δt = 0.1, t1 = 60",
    "relax": "a perturbed ring below the Michell threshold relaxing back to a circle by local drag",
    "helix": "an open straight rod with intrinsic curvature and twist relaxing to its helix by local drag",
}

PRESETS = {
    "michell": dict(EX4),
    # Quasi-static, with Runge–Kutta–Chebyshev steps (`jaxrod.chebyshev`): the explicit midpoint step is
    # limited by b to Δt ≲ 2μc²/(0.0196 b) = 1.8e-3 here (`jaxrod.stable_dt`), and at 0.54× that it
    # blew up at t ≈ 20, when the buckled strands came within 0.3h of each other and the spectral radius
    # grew. RKC at Δt = 0.1 (54× the estimate) ran to t = 60 with a non-increasing energy and Lk = 5
    # at every saved frame, the strands 0.026 apart at the end (README, "Stiff rods").
    "michell-stokes": _applicable(
        {
            **EX4,
            "model": "stokes",
            "n": 32,
            "nodes": 96,
            "dt": 0.1,
            "t1": 60.0,
            "save_every": 10,
            "method": "rkc",
        }
    ),
    # A perturbed ring below the Michell threshold relaxing back to the circle by local drag.
    "relax": _applicable(
        {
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
        }
    ),
    # An open straight rod with intrinsic curvature κ1 and twist κ3 relaxing to its helix by local drag
    # (curvature radius κ1/(κ1² + κ3²) = 0.8; explicit Δt limited by b/(ζ Δs²)).
    "helix": _applicable(
        {
            **EX4,
            "model": "dry",
            "drag": 1.0,
            "rotational_drag": 1.0,
            "shape": "straight",
            "nodes": 40,
            "rod_length": 8.0,
            "a": 1.0,
            "a3": 1.0,
            "b": 20.0,
            "kappa1": 1.0,
            "kappa3": 0.5,
            "dt": 0.0002,
            "t1": 60.0,
            "save_every": 10000,
        }
    ),
}


def _unknown(k) -> ConfigError:
    near = difflib.get_close_matches(str(k), KEYS, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return ConfigError(str(k), f"unknown config key {k!r}{hint}; keys: {', '.join(KEYS)}")


def resolve(base: dict, overrides: dict) -> dict:
    """The checked, complete config of `base` updated by `overrides`.

    Every value is checked against its key (`Key.check`). A key of `overrides` that does not apply to the
    resulting model and shape raises; one of `base` is dropped. Keys that apply and are missing get their
    defaults. Also checked: for grid models, that the rod fits in the box (the run keys are checked
    against each other by `check_run`, as `run` does). **Raises:** `ConfigError` naming the key (its
    `key`)."""
    for k in (*base, *overrides):
        if k not in KEYS:
            raise _unknown(k)
    values = {k: KEYS[k].check(v) for k, v in base.items()}
    values.update({k: KEYS[k].check(v) for k, v in overrides.items()})
    model = values.get("model", KEYS["model"].default)
    shape = values.get("shape", KEYS["shape"].default)
    for k in overrides:
        key = KEYS[k]
        if not key.applies(model, shape):
            what = f"model {model!r}" if model not in key.models else f"shape {shape!r}"
            raise ConfigError(k, f"{k} ({key.meaning}) applies to {key.where()} only, not to {what}")
    cfg = {}
    for name, key in KEYS.items():
        if key.applies(model, shape):
            if name in values:
                cfg[name] = values[name]
            elif key.default is not None:
                cfg[name] = key.default

    def blame(*names):
        return next((n for n in names if n in overrides), names[0])

    if model in GRID_MODELS:
        L = cfg["length"]
        if shape == "ring":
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


def check_run(cfg: dict, given=()) -> int:
    """The checks of a config's run keys against each other: `method` against `model` (the inertial models
    have the explicit step only) and t1/dt a whole number of steps. `given`: the keys the user set, named
    in the error rather than the others. Returns the number of steps. **Raises:** `ConfigError`."""

    def blame(*names):
        return next((n for n in names if n in given), names[0])

    method, model = cfg["method"], cfg["model"]
    if method != "midpoint" and model in INERTIAL_MODELS:
        raise ConfigError(
            blame("method", "model"),
            f"method {method!r} is for the stokes and dry models only (they have no fluid state); model "
            f"{model!r} needs method 'midpoint'",
        )
    t1, dt = cfg["t1"], cfg["dt"]
    steps = t1 / dt
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise ConfigError(
            blame("t1", "dt"),
            f"t1/dt must be a whole number of steps (got t1 = {t1:g}, dt = {dt:g}: t1/dt = {steps:.6g})",
        )
    return round(steps)


def config(preset: str | None = None, **overrides) -> dict:
    """A full, checked config: the preset's values (default `michell`) updated by `overrides` (see
    `resolve`). **Raises:** `ValueError` for an unknown preset; `ConfigError` (a `ValueError`) naming the
    key for an unknown key, a value of the wrong type or out of range, or a key that does not apply."""
    name = "michell" if preset is None else preset
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; presets: {', '.join(PRESETS)}")
    return resolve(PRESETS[name], overrides)


def key_table() -> str:
    """The table of every config key: type, default, accepted values, where it applies, meaning."""
    rows = [("KEY", "TYPE", "DEFAULT", "ACCEPTED", "APPLIES TO", "MEANING")]
    for k in KEYS.values():
        typ = "choice" if k.type is str else k.type.__name__
        default = "= b" if k.default is None else k.default if k.type is str else json.dumps(k.default)
        rows.append((k.name, typ, default, k.short(), k.where(), k.meaning))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5] for r in rows]
    return "\n".join(line.rstrip() for line in lines) + (
        "\n\nGrid models: navier-stokes, unsteady-stokes, stokes; inertial models: navier-stokes, "
        "unsteady-stokes. Numbers must be finite; booleans accept true/false, yes/no, 1/0."
    )


def as_toml(cfg: dict) -> str:
    """A config as a flat TOML table (`jaxrod presets NAME`; `tomllib.loads` reads it back)."""
    return "\n".join(f"{k} = {json.dumps(v)}" for k, v in cfg.items()) + "\n"


def build(cfg: dict, dtype=None) -> Scene:
    """The `Scene` of a config (checked by `resolve`; missing keys at their defaults), the rod centred in
    the box for grid fluids. `dtype`: `"float32"` or `"float64"` (default JAX's default float; float64
    needs `jax_enable_x64`). **Raises:** `ConfigError` as `resolve`."""
    cfg = resolve({}, cfg)
    dtype = jnp.dtype(dtype) if dtype is not None else jnp.result_type(float)
    if dtype not in (jnp.float32, jnp.float64):
        raise ValueError(f"build: dtype must be float32 or float64; got {dtype}")
    if dtype == jnp.float64 and not jax.config.jax_enable_x64:
        raise ValueError("build: dtype float64 needs jax.config.update('jax_enable_x64', True)")
    model = cfg["model"]
    if cfg["shape"] == "ring":
        amp = cfg["amplitude"]
        pert = (cfg["mode"], amp) if amp else None
        rod = ring(cfg["nodes"], cfg["radius"], cfg["twist"], perturbation=pert, dtype=dtype)
    else:
        rod = straight(cfg["nodes"], cfg["rod_length"], dtype=dtype)
    b = cfg["b"]
    moduli = Moduli(
        jnp.asarray([cfg["a"], cfg["a"], cfg["a3"]], dtype),
        jnp.asarray([b, b, cfg.get("b3", b)], dtype),
        jnp.asarray([cfg["kappa1"], cfg["kappa2"], cfg["kappa3"]], dtype),
    )
    if model == "dry":
        fluid = Dry(jnp.asarray(cfg["drag"], dtype), jnp.asarray(cfg["rotational_drag"], dtype))
        return Scene(rod, moduli, fluid)
    grid = Grid(cfg["n"], cfg["length"], dtype=dtype)
    delta = Delta(cfg["delta_cells"] * grid.h, cfg["kernel"])
    rod = centered(rod, grid.length)
    if model == "stokes":
        fluid = Stokes(grid, cfg["mu"], delta)
    else:
        fluid = NavierStokes(grid, cfg["rho"], cfg["mu"], delta, advect=model == "navier-stokes")
    return Scene(rod, moduli, fluid, couples=cfg["couples"])


def run(
    cfg: dict,
    out=None,
    *,
    progress: bool = True,
    command: str | None = None,
    overwrite: bool = False,
    dtype=None,
):
    """Build the scene of a config and `jaxrod.simulate` it with the config's t1, dt, save_every and
    method; the checked config (JSON) and the `command` are stored as HDF5 attributes (`config` is what
    `jaxrod resume` reads). An existing `out` is an error unless `overwrite` (`FileExistsError`, raised by
    `simulate` before any computing). `dtype` as in `build`. Returns the Trajectory."""
    from ..integrate.drivers import simulate

    cfg = resolve({}, cfg)
    check_run(cfg)
    attrs = {"config": json.dumps(cfg)} | ({"command": command} if command else {})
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
    )
