"""The keys of a `jaxrod` config (the command line's `--set key=value` and TOML files, `jaxrod.presets`):
each key's type, default, accepted range and the models and rod shapes it applies to, and the checks of a
config against them.

A config is a flat dict (TOML keys, `--set key=value`) of the keys of `KEYS`, each with a type, a default
(the `michell` preset's), an accepted range and the models (and rod shapes) it applies to; `key_table()`
lists them (`jaxrod presets`):

- `model`: `"navier-stokes"`, `"unsteady-stokes"`, `"stokes"` or `"dry"`.
- Grid fluids: `n` (grid points per side), `length` (box side L), `mu`, `delta_cells` (c/h), `kernel`
  (`"peskin4"` or `"cosine"`), `couples`; also `rho` for the two inertial models. `dry`: `drag`,
  `rotational_drag`.
- Rod: `shape` (`"ring"`, closed; `"straight"`, open along z, of length `rod_length`; `"helix"`, open
  about z, `radius`, `pitch`, `rod_length`, `natural`; `"hopf"`, two rings linked once, the second in the
  xz-plane at x = `offset`·R, twisted `twist2`), `nodes` (triads, of each ring); for a ring `radius`,
  `twist` (integer turns), `mode` and `amplitude` of the out-of-plane perturbation.
- Moduli: `a` (a₁ = a₂), `a3`, `b` (b₁ = b₂, and b₃ unless `b3` is given), `b3`, `kappa1`, `kappa2`,
  `kappa3`.
- Energy terms (`terms`; each there exactly when its key is non-zero): `contact_stiffness` and
  `contact_distance` (`jaxrod.Contact`; d defaults to the rod's diameter 2a_t = 2.5c, `contact_distance`),
  `clamp_stiffness` (a `jaxrod.Tether` of the first point of an open rod), `motor_rate` and
  `motor_stiffness` (a `jaxrod.Motor` turning triad 0 about z), `force_z` (`jaxrod.BodyForce`).
- Run: `t1`, `dt`, `save_every` (steps between frames), `method` (`"midpoint"`, `"adaptive"` or `"rkc"`).

A key may need another (`Key.needs`: `contact_distance` is used only with a `contact_stiffness`,
`motor_stiffness` only with a `motor_rate`); it is then treated as one that does not apply.

`check_keys(base, overrides)` checks every value against its key (type, range, choices, and that the key
applies to the chosen model and shape) and raises `ConfigError` (a `ValueError`) naming the key, the value
and what is accepted. A key of `base` that does not apply after an override (e.g. `rho` of `michell` with
`model="stokes"`) is dropped; keys of `overrides` that do not apply are errors. `check_run` checks the run
keys against each other (`method` and `model`, t1/dt a whole number of steps). The checks that need the
rod itself (that it fits in the box, that contact does not push at once) are `jaxrod.presets.resolve`'s.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from dataclasses import dataclass

import numpy as np

from ..coupling.delta import KINDS
from ..integrate.drivers import ALIASES

MODELS = ("navier-stokes", "unsteady-stokes", "stokes", "dry")
GRID_MODELS = ("navier-stokes", "unsteady-stokes", "stokes")
INERTIAL_MODELS = ("navier-stokes", "unsteady-stokes")
SHAPES = ("ring", "straight", "helix", "hopf")
CLOSED_SHAPES = ("ring", "hopf")
OPEN_SHAPES = ("straight", "helix")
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
    integers only), the `models` and `shapes` it applies to, and `needs`: a key whose value must be
    non-zero for this one to be used (`motor_stiffness` is used only with a `motor_rate`)."""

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
    needs: str = ""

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

    def used(self, values: dict) -> bool:
        """Whether the key is used by a config of these (checked) values: it applies to the model and
        shape, and the key it `needs` (if any) is non-zero (at its default when missing)."""
        model = values.get("model", KEYS["model"].default)
        shape = values.get("shape", KEYS["shape"].default)
        if not self.applies(model, shape):
            return False
        return not self.needs or bool(values.get(self.needs, KEYS[self.needs].default))

    def where(self) -> str:
        """The models and shapes the key applies to, in words."""
        parts = []
        if self.models != MODELS:
            names = {GRID_MODELS: "grid models", INERTIAL_MODELS: "inertial models"}
            parts.append(names.get(self.models, "/".join(self.models)))
        if self.shapes != SHAPES:
            parts.append(f"shape={'/'.join(self.shapes)}")
        if self.needs:
            parts.append(f"{self.needs} ≠ 0")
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
_RING = dict(shapes=CLOSED_SHAPES)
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
            "initial rod: ring (closed, xy-plane), straight (open, along z), helix (open, about the z "
            "axis) or hopf (two rings linked once: the ring and a second one in the xz-plane, its centre "
            "at x = offset·radius)",
            choices=SHAPES,
        ),
        Key("nodes", int, 200, "number of triads of the rod (of each ring for hopf)", low=3),
        Key(
            "radius",
            float,
            2.5,
            "ring radius R (each ring's for hopf; the helix's radius)",
            **_POS,
            shapes=("ring", "hopf", "helix"),
        ),
        Key(
            "twist",
            int,
            5,
            "turns of the triads about the tangent per loop (the first ring's for hopf)",
            **_RING,
        ),
        Key("twist2", int, 5, "twist of the second ring of hopf (turns per loop)", shapes=("hopf",)),
        Key(
            "offset",
            float,
            1.0,
            "distance between the centres of the two rings of hopf, in radii: < 2 for them to link (1: each "
            "ring through the other's centre)",
            **_POS,
            shapes=("hopf",),
        ),
        Key(
            "mode",
            int,
            2,
            "mode of the out-of-plane perturbation z = amplitude·cos(mode·θ) (each ring's, out of its plane)",
            low=1,
            **_RING,
        ),
        Key("amplitude", float, 0.01, "amplitude of that perturbation (0: none)", **_RING),
        Key(
            "rod_length", float, 8.0, "length of the open rod (straight or helix)", **_POS, shapes=OPEN_SHAPES
        ),
        Key("pitch", float, 3.0, "rise of the helix per turn (> 0: right-handed)", **_POS, shapes=("helix",)),
        Key(
            "natural",
            bool,
            True,
            "the helix is the rod's rest shape: its curvature κ and torsion τ are added to kappa2 and kappa3 "
            "(false: a straight rod bent into a helix)",
            shapes=("helix",),
        ),
        Key("a", float, 0.3, "bend modulus a₁ = a₂", **_POS),
        Key("a3", float, 0.2, "twist modulus a₃", **_POS),
        Key("b", float, 54.0, "shear modulus b₁ = b₂ (and stretch b₃ unless b3 is given)", **_POS),
        Key("b3", float, None, "stretch modulus b₃ (default: b)", **_POS),
        Key("kappa1", float, 0.0, "intrinsic curvature κ₁"),
        Key("kappa2", float, 0.0, "intrinsic curvature κ₂"),
        Key("kappa3", float, 0.0, "intrinsic twist κ₃"),
        Key(
            "contact_stiffness",
            float,
            0.0,
            "stiffness k of the self- and rod–rod contact (jaxrod.Contact; force per length; 0: no contact)",
            low=0.0,
        ),
        Key(
            "contact_distance",
            float,
            0.0,
            "contact distance d, the rod's diameter (0: 2.5c, twice the delta's translational radius "
            "1.25c; dry: 2Δs)",
            low=0.0,
            needs="contact_stiffness",
        ),
        Key(
            "clamp_stiffness",
            float,
            0.0,
            "stiffness of a Tether holding the first point of the rod where "
            "it starts (force per length; 0: free)",
            low=0.0,
            shapes=OPEN_SHAPES,
        ),
        Key(
            "motor_rate",
            float,
            0.0,
            "rate ω of a Motor turning triad 0 about the z axis (rad per time; 0: no motor)",
            shapes=OPEN_SHAPES,
        ),
        Key(
            "motor_stiffness",
            float,
            1.0,
            "rotational stiffness k_r of the Motor (torque per angle)",
            **_POS,
            shapes=OPEN_SHAPES,
            needs="motor_rate",
        ),
        Key("force_z", float, 0.0, "uniform body force per length along z (jaxrod.BodyForce; 0: none)"),
        Key("t1", float, 100.0, "final time", low=0.0),
        Key("dt", float, 0.01, "time step (t1/dt must be a whole number of steps)", **_POS),
        Key("save_every", int, 50, "steps between saved frames", low=1),
        Key(
            "method", str, "midpoint", "time stepper (adaptive and rkc: stokes and dry only)", choices=METHODS
        ),
    )
}


def _applicable(d: dict) -> dict:
    """The keys of `d` that its model and shape use, and the defaults of the used keys it lacks."""
    return {
        k: d.get(k, key.default)
        for k, key in KEYS.items()
        if key.used(d) and (k in d or key.default is not None)
    }


def _unknown(k) -> ConfigError:
    near = difflib.get_close_matches(str(k), KEYS, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return ConfigError(str(k), f"unknown config key {k!r}{hint}; keys: {', '.join(KEYS)}")


def check_keys(base: dict, overrides: dict) -> dict:
    """The complete config of `base` updated by `overrides`, each key checked on its own.

    Every value is checked against its key (`Key.check`). A key of `overrides` that does not apply to the
    resulting model and shape raises; one of `base` is dropped. Keys that apply and are missing get their
    defaults. `jaxrod.presets.resolve` adds the checks that need the rod. **Raises:** `ConfigError` naming
    the key (its `key`)."""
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
        if not key.used(values):
            raise ConfigError(
                k,
                f"{k} is used only with {key.needs} ≠ 0 (got {key.needs} = "
                f"{values.get(key.needs, KEYS[key.needs].default):g}); set {key.needs} too",
            )
    cfg = {}
    for name, key in KEYS.items():
        if key.used(values):
            if name in values:
                cfg[name] = values[name]
            elif key.default is not None:
                cfg[name] = key.default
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
