"""The `jaxrod` command line: `jaxrod run`, `resume`, `fit`, `plot`, `info`, `presets`.

    jaxrod run PRESET|FILE.toml [--set key=value ...] [--seed N] --out FILE.h5 [--force] [--float32]
               [--no-progress] [--cache-dir DIR | --no-cache]
    jaxrod fit PRESET|FILE.toml --data TRACKS.csv|.npz --out RESULT.json [--force] [--set key=value ...]
               [--params a12,a3] [--dt DT] [--steps N] [--optimizer lm|adam] [--loss squares|huber]
               [--huber-scale X] [--noise SIGMA] [--frame box|rigid] [--project xy|MATRIX] [--t0 T]
               [--match points|arclength] [--twist-unknown [--depth K] [--twist-modes K] [--lk N|scan|fit]]
               [--no-progress] [--cache-dir DIR | --no-cache]
    jaxrod resume FILE.h5 [--t1 T] [--no-progress] [--cache-dir DIR | --no-cache]
    jaxrod plot FILE.h5 [--out DIR] [--gif] [--frames 6] [--flow xy|xz|yz]
    jaxrod info FILE.h5
    jaxrod presets [NAME]
    jaxrod --version

Presets: `michell` (IBAMR ex4's twisted ring in Navier–Stokes), `michell-stokes`, `relax`, `helix`, and
with energy terms `plectoneme` (self-contact), `flagellum` (a clamped helix turned by a motor) and
`linked-rings` (two rods, contact); in free space (`jaxrod.FreeSpace`) `helix-swimmer` (a helix turned
by a motor, swimming) and `cilium` (a bent rod on a no-slip wall, whirled by a motor at its base); at
temperature `thermal-filament` (an actin-like filament, dry) and `dna-minicircle` (a supercoiled DNA
ring with contact, dry). The keys are those of `jaxrod.presets.KEYS` (`jaxrod presets` lists them with
type, default, range and meaning). A TOML file is a flat table of them, optionally with
`preset = "..."` as its base; `--set` values are read with the key's type and checked (`twist=1.5` is an
error, not 1).

**Temperature.** `--set kT=...` (models stokes, free-space, dry; with method midpoint) runs with thermal
noise drawn from the random key `jax.random.key(seed)`: `--seed N` (the config key `seed`, an integer
0 ≤ N < 2³²; the same seed gives the same run bit for bit) or, without it, the default seed 0. The file
records the seed and where it came from (`seed`, `seed.origin`: `default`, `--seed N`, `--set seed=N` or
the TOML file), with the key itself (`rng.impl`, `rng.initial`, and the key after each frame in
`/rng/key`), and `jaxrod resume` continues the same random stream. `--seed` of a run at kT = 0 is an
error (it would change nothing).

**Fitting.** `jaxrod fit` fits parameters of a config's scene (its values the starting guess) to tracked
centerlines in a file (`jaxrod.io.load_observations`: CSV or NPZ) with `jaxrod.fit`, prints the
`FitResult` summary (estimates ± standard errors) and writes the result as JSON (`fit_record`). The
simulation steps at the config's `dt` (or `--dt`) with its `method`; the config's `t1` and `save_every`
are not used (the data's times are). `--params` default `a12,a3`; `--optimizer lm` (default) is
`optimistix.LevenbergMarquardt(rtol=1e-8, atol=1e-10)`, `adam` jaxrod.fit's `optax.adam(0.05)`. See
docs/cli.md, "jaxrod fit".

**Errors.** A user error (a bad value, key, file or option) prints one line, `jaxrod COMMAND: message`,
to stderr and exits with status 2; a run stopped as unstable (`jaxrod.StabilityError`), non-finite
(`jaxrod.NonFiniteError`) or by a check inside the compiled run (`eqx.error_if`: e.g. a point of a
`jaxrod.FreeSpace` rod that reached the wall) prints one line, the check's message and the file that
keeps the frames up to then, and exits with 1 (so does a fit whose simulation turned non-finite,
`FloatingPointError`); Ctrl-C prints where the frames written so far are and
exits with 130 (`jaxrod resume FILE` continues). Anything else is a bug: one line `internal error: ...`
and status 1. With the environment variable `JAXROD_DEBUG=1` every error is raised with its traceback
instead. Warnings (e.g. `jaxrod.StabilityWarning`) print one line each.

**Compilation cache.** `run`, `resume` and `fit` keep JAX's compiled programs in a folder on disk
(`jaxrod.enable_compilation_cache`), so that a second run of the same structure in a new process loads
them instead of compiling: `--cache-dir DIR`, else the environment variable `JAXROD_CACHE_DIR`, else the
user's cache folder (`$XDG_CACHE_HOME/jaxrod/jax`, `~/.cache/jaxrod/jax`). `--no-cache`, or
`JAXROD_CACHE_DIR=off`, runs without it; an empty `JAXROD_CACHE_DIR` counts as unset. `main` puts JAX's
cache options back as it found them after the command.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shlex
import sys
import time
import tomllib
import warnings
from pathlib import Path

EXIT_USAGE, EXIT_FAILED, EXIT_INTERRUPTED = 2, 1, 130

# The errors that are the user's: bad values, keys, files. ResumeError and ConfigError are ValueErrors;
# tomllib.TOMLDecodeError and UnicodeDecodeError too.
USER_ERRORS = (ValueError, TypeError, OSError, KeyError)


def _read_toml(path: Path) -> dict:
    """The table of a TOML config file, or one-line errors naming the file."""
    if not path.exists():
        raise FileNotFoundError(f"config file {path} does not exist")
    if path.is_dir():
        raise IsADirectoryError(f"config file {path} is a directory")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"config file {path} is not UTF-8 text ({e.reason} at byte {e.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"config file {path} is not valid TOML: {e}") from None


def _key_value(name: str, read, origin: str):
    """`read(KEYS[name])`, the value of a config key read from a file or `--set`; `ValueError` naming
    `origin` for an unknown key or a value the key does not accept."""
    from .presets import KEYS, ConfigError, _unknown

    try:
        if name not in KEYS:
            raise _unknown(name)
        return read(KEYS[name])
    except ConfigError as e:
        raise ValueError(f"{origin}: {e}") from None


def load_config(
    source: str, sets: list[str], itemsize: int = 4, seed: str | None = None, origins: dict | None = None
) -> dict:
    """The checked config of a preset name or TOML file, with `--set key=value` overrides (read with each
    key's type; a key may be set once) and `--seed N` (`seed`: the text of N, the key `seed`), its scene
    refused if it cannot fit in memory at `itemsize` bytes a number (`jaxrod.presets.require_memory`).
    `origins`, a dict, receives where each key given came from (`"--set nodes=16"`, `"--seed 3"`, the
    TOML file). **Raises:** `ValueError` (one line, naming the file, the `--set` item or `--seed`),
    `OSError`."""
    from .presets import KEYS, PRESETS, ConfigError, check_run, config, require_memory

    file_values, origin = {}, {}
    if source in PRESETS:
        preset = source
    elif Path(source).is_dir():
        raise IsADirectoryError(
            f"{source} is a directory, neither a preset ({', '.join(PRESETS)}) nor a .toml file"
        )
    elif source.endswith(".toml") or Path(source).is_file():
        path = Path(source)
        table = _read_toml(path)
        preset = table.pop("preset", "michell")
        if not (isinstance(preset, str) and preset in PRESETS):
            raise ValueError(f"{path}: preset must be one of {', '.join(PRESETS)} (got {preset!r})")
        for k, v in table.items():
            if isinstance(v, dict):
                raise ValueError(
                    f"{path}: [{k}] is a table; a config is one flat table of keys (see jaxrod presets)"
                )
            file_values[k] = _key_value(k, lambda key: key.check(v), f"{path}")
            origin[k] = f"{path}"
    else:
        raise ValueError(f"{source!r} is neither a preset ({', '.join(PRESETS)}) nor a .toml file")
    overrides, given = dict(file_values), {}
    for item in sets:
        k, eq, text = item.partition("=")
        k = k.strip()
        if not eq or not k:
            raise ValueError(f"--set {item}: expected KEY=VALUE")
        if k in given:
            raise ValueError(f"--set {item}: {k} is set twice ({given[k]} and --set {item}); set it once")
        if k in KEYS and not text.strip():
            raise ValueError(f"--set {item}: no value for {k}; it must be {KEYS[k].accepted()}")
        overrides[k] = _key_value(k, lambda key: key.parse(text), f"--set {item}")
        origin[k] = given[k] = f"--set {item}"
    if seed is not None:
        item = f"--seed {seed}"
        if "seed" in given:
            raise ValueError(f"{item}: seed is set twice ({given['seed']} and {item}); set it once")
        if not seed.strip():
            raise ValueError(f"--seed: no value; it must be {KEYS['seed'].accepted()}")
        overrides["seed"] = _key_value("seed", lambda key: key.parse(seed), item)
        origin["seed"] = given["seed"] = item
    if origins is not None:
        origins.update(origin)
    try:
        cfg = config(preset, **overrides)
        check_run(cfg, given=origin)
        require_memory(cfg, itemsize)
    except ConfigError as e:
        where = origin.get(e.key, f"preset {preset}")
        raise ValueError(f"{where}: {e}") from None
    return cfg


def _check_file(path) -> Path:
    """An existing file, or `FileNotFoundError` / `IsADirectoryError` naming it (`jaxrod.io` then says
    whether it is a jaxrod HDF5 file)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p} does not exist")
    if p.is_dir():
        raise IsADirectoryError(f"{p} is a directory, not an HDF5 file")
    return p


def _check_out(out: str, force: bool, example: str = "run.h5", hint: str | None = None) -> Path:
    """`--out` checked before anything is built: its directory exists, it is not a directory, and it does
    not exist unless `--force` (`simulate` checks it again). `example`: the file name the messages
    suggest; `hint`: what an existing file's message adds after `--force overwrites it` (default: that
    `jaxrod resume` continues it)."""
    if not out.strip():
        raise ValueError(f"--out must be a file name such as {example}; got an empty string")
    p = Path(out)
    if p.is_dir():
        raise IsADirectoryError(f"--out {p} is a directory; give a file name such as {example}")
    above = next((q for q in p.parents if q.exists()), None)
    if above is not None and not above.is_dir():
        raise NotADirectoryError(f"--out {p}: {above} is a file, not a directory")
    if not p.parent.is_dir():
        raise FileNotFoundError(f"--out {p}: the directory {p.parent} does not exist")
    if p.exists() and not force:
        hint = f" (jaxrod resume {p} continues it)" if hint is None else hint
        raise FileExistsError(f"--out {p} exists; --force overwrites it{hint}")
    return p


def _set_x64(args, on: bool):
    """Enable or disable float64 in JAX for this command (`main` restores the previous setting)."""
    import jax

    if not hasattr(args, "restore_x64"):
        args.restore_x64 = bool(jax.config.jax_enable_x64)
    jax.config.update("jax_enable_x64", on)


CACHE_ENV = "JAXROD_CACHE_DIR"
"""The environment variable of the compilation cache folder (`off`: no cache)."""


def cache_dir(option: str | None, no_cache: bool, environ=None) -> tuple[Path | None, str]:
    """The compilation cache folder a command uses (not made or checked yet), with the name of where it
    came from for error messages: `--cache-dir`, else `$JAXROD_CACHE_DIR` (unset or empty: ignored; `off`,
    in any case: no cache), else the user's cache folder. `(None, ...)`: run without the cache."""
    from ..integrate.compilation import default_cache_dir

    environ = os.environ if environ is None else environ
    if no_cache:
        return None, "--no-cache"
    if option is not None:
        return Path(option) if option.strip() else option, "--cache-dir"
    value = environ.get(CACHE_ENV, "")
    if value.strip().lower() == "off":
        return None, f"{CACHE_ENV}=off"
    if value:
        return Path(value) if value.strip() else value, CACHE_ENV
    return default_cache_dir(), f"the default cache folder (${CACHE_ENV} unset)"


def _enable_cache(args):
    """Enable the compilation cache of `args` (`cache_dir`) for this command (`main` restores JAX's
    options afterwards); one-line errors naming the option or the variable."""
    from ..integrate.compilation import _settings, cache_folder, enable_compilation_cache

    path, origin = cache_dir(args.cache_dir, args.no_cache)
    if path is None:
        return
    hint = f"{CACHE_ENV}=off" if origin == CACHE_ENV else "--no-cache"
    try:
        folder = cache_folder(path, origin)
    except (TypeError, ValueError, OSError) as e:
        raise type(e)(f"{e} ({hint} runs without the compilation cache)") from None
    if not hasattr(args, "restore_cache"):
        args.restore_cache = _settings()
    enable_compilation_cache(folder)


def run(args) -> int:
    from .presets import run as run_config

    origins = {}
    cfg = load_config(
        args.source, args.set, itemsize=4 if args.float32 else 8, seed=args.seed, origins=origins
    )
    out = _check_out(args.out, args.force)
    args.frames_file = out
    _enable_cache(args)
    _set_x64(args, not args.float32)
    t0 = time.perf_counter()
    command = shlex.join(["jaxrod", *args.argv])
    tr = run_config(
        cfg,
        out,
        progress=not args.no_progress,
        command=command,
        overwrite=args.force,
        dtype="float32" if args.float32 else "float64",
        seed_origin=origins.get("seed", "default"),
    )
    thermal = ""
    if cfg.get("kT", 0.0) > 0:
        how = f"from {origins['seed']}" if "seed" in origins else "the default; --seed N for another"
        thermal = f" (kT = {cfg['kT']:g}, seed {cfg['seed']}: {how})"
    print(
        f"jaxrod run: {len(tr)} frames to t = {float(tr.t[-1]):g} in {time.perf_counter() - t0:.1f} s "
        f"-> {out}{thermal}"
    )
    return 0


def resume(args) -> int:
    from ..integrate.drivers import simulate
    from ..output import io
    from .presets import ConfigError, build, check_run, key, resolve

    path = _check_file(args.file)
    attrs = io.attributes(path)
    cfg, dtype = _file_config(
        path,
        attrs,
        "",
        "`jaxrod resume` needs a file written by `jaxrod run`; for a file written from Python use "
        "jaxrod.simulate(scene, t1, dt, ..., resume=path)",
    )
    # the time of the last complete frame, where the run continues
    t_done = io.read_restart(path, "resume")[4]
    half = 0.5 * cfg["dt"]
    if args.t1 is None:
        t1 = float(attrs.get("run.t1", cfg["t1"]))
        if t1 - t_done < half:
            print(f"jaxrod resume: {path} is complete (t = {t_done:g}); nothing to run (--t1 T extends it)")
            return 0
    else:
        t1 = args.t1
        if t1 < t_done - half:
            raise ValueError(f"--t1 {t1:g}: must be ≥ the time of the file's last frame, t = {t_done:g}")
    try:
        cfg = resolve(cfg, {"t1": t1})
        check_run(cfg, given=("t1",))
    except ConfigError as e:
        raise ValueError(f"--t1 {t1:g}: {e}") from None
    args.frames_file = path
    _enable_cache(args)
    _set_x64(args, dtype == "float64")
    t0 = time.perf_counter()
    tr = simulate(
        build(cfg, dtype),
        cfg["t1"],
        cfg["dt"],
        save_every=cfg["save_every"],
        method=cfg["method"],
        resume=path,
        progress=not args.no_progress,
        key=key(cfg),  # a thermal run's seed: checked against the file's initial key
    )
    print(
        f"jaxrod resume: {len(tr)} frames to t = {float(tr.t[-1]):g} in {time.perf_counter() - t0:.1f} s "
        f"-> {path}"
    )
    return 0


FIT_PARAMS = ("a12", "a3")
"""The parameters `jaxrod fit` fits by default: the bend modulus a₁ = a₂ and the twist modulus a₃."""

LM_TOLERANCES = {"rtol": 1e-8, "atol": 1e-10}
"""The tolerances of `jaxrod fit --optimizer lm` (`optimistix.LevenbergMarquardt`)."""


def _param_names(text: str) -> tuple[str, ...]:
    """The names of `--params a12,a3` (comma-separated, spaces ignored)."""
    names = tuple(n.strip() for n in text.split(","))
    if not text.strip() or any(not n for n in names):
        raise ValueError(
            f"--params {text}: expected parameter names separated by commas, such as a12,a3 (an empty name "
            "is not one)"
        )
    return names


def _check_data(data: str) -> Path:
    """`--data` checked before the scene is built: an existing `.csv` or `.npz` file."""
    from ..inverse.tracks import FORMATS

    p = Path(data)
    if not p.exists():
        raise FileNotFoundError(f"--data {p} does not exist")
    if p.is_dir():
        raise IsADirectoryError(f"--data {p} is a directory, not a CSV or NPZ file")
    if p.suffix.lower() not in FORMATS:
        raise ValueError(
            f"--data {p}: the file of tracked centerlines must end in .csv or .npz (got "
            f"{p.suffix or 'no suffix'!r}); see jaxrod.io.load_observations for the layout"
        )
    return p


# The loader's words for its Python arguments, as the command line's options.
_LOADER_WORDS = (
    ("the argument project is", "--project is"),
    ("give project=None", "no --project"),
    (
        "give match='arclength' to resample every frame to one count (points=, default the largest)",
        "give --match arclength to resample every frame to the largest count",
    ),
)


def _load_tracks(args, path: Path, scene):
    """The `jaxrod.Observations` of `--data`, with `--project`, `--frame`, `--t0` and `--match`, each rod
    closed or open as the scene's; the loader's one-line errors about the file say `--data FILE`."""
    from ..io import load_observations

    closed = tuple(bool(r.closed) for r in scene.rods)
    try:
        return load_observations(
            path,
            project=args.project,
            frame=args.frame or "box",
            t0=0.0 if args.t0 is None else args.t0,
            match=None if args.match == "nearest" else args.match,
            closed=closed[0] if len(set(closed)) == 1 else closed,
        )
    except ValueError as e:
        text = str(e)
        for prefix in (f"load_observations: path {path}", "load_observations: "):
            if text.startswith(prefix):
                text = f"--data {path}" + (": " if prefix.endswith(": ") else "") + text[len(prefix) :]
                break
        for python, option in _LOADER_WORDS:
            text = text.replace(python, option)
        raise ValueError(text) from None


def _initial_state(args):
    """The `jaxrod.InitialState` of `--twist-unknown` (`--depth`, `--twist-modes`, `--lk`), or `None`."""
    from ..inverse.experiment import InitialState

    given = [
        f"--{name.replace('_', '-')}"
        for name in ("depth", "twist_modes", "lk")
        if getattr(args, name) is not None
    ]
    if not args.twist_unknown:
        if given:
            raise ValueError(
                f"{given[0]} is an option of --twist-unknown (the initial rod built from the first observed "
                "frame); add --twist-unknown"
            )
        return None
    return InitialState(
        depth=args.depth or 0,
        twist=args.twist_modes or 0,
        lk="scan" if args.lk is None else args.lk,
    )


def _json_value(v):
    """A number or array as JSON: a float, or nested lists of them; non-finite entries (an undetermined
    standard error, `inf`; its covariance, `nan`) are `None` (JSON `null`)."""
    import numpy as np

    a = np.asarray(v, np.float64)
    if a.ndim == 0:
        x = float(a)
        return x if math.isfinite(x) else None
    return [_json_value(x) for x in a]


def fit_record(
    result, *, config: dict | None = None, source=None, data=None, settings=None, command=None
) -> dict:
    """The JSON object of `jaxrod fit`'s `--out` file: a `FitResult` and the inputs that gave it.

    Keys: `jaxrod` (the version), `command`, `source` (the preset or TOML file), `config` (the checked
    config of the scene, as `jaxrod run` stores it), `data` (the tracks file), `settings` (the fit's
    options: params, dt, steps, optimizer, loss, huber_scale, noise given, frame, project, t0, match,
    initial), `params` (name → value: a number, or a list for a vector), `stderr` (name → standard
    errors, same shapes), `labels` (the flattened fitted numbers in covariance order, `a12`,
    `frame.rotation[0]`, …), `covariance` and `correlation` (`(P, P)` nested lists in `labels` order),
    `loss` (the loss at each iteration), `iterations`, `history` (name → values at each iteration),
    `noise` (σ used for the covariance), `initial` (`null`, or the initial-state report of
    `FitResult.initial` with its `rod` as `{"X": ..., "D": ..., "closed": ...}` and `lk_scan` as
    candidate → loss). A value the data do not determine (an `inf` standard error, `nan` covariance
    entries) is `null`: the file is strict JSON.
    """
    import numpy as np

    from .. import __version__

    labels = []
    for n, v in result.params.items():
        shape = np.shape(v)
        labels += [n] if shape == () else [f"{n}[{i}]" for i in range(int(np.prod(shape)))]
    none = lambda x: None if x is None else _json_value(x)
    initial = None
    if result.initial is not None:
        initial = {}
        for k, v in result.initial.items():
            if k == "rod":
                initial[k] = {"X": _json_value(v.X), "D": _json_value(v.D), "closed": bool(v.closed)}
            elif k == "lk_scan":
                initial[k] = {str(c): _json_value(x) for c, x in v.items()}
            elif k == "lk_mode":
                initial[k] = str(v)
            else:
                initial[k] = _json_value(v)
    loss = np.asarray(result.loss)
    return {
        "jaxrod": __version__,
        "command": command,
        "source": None if source is None else str(source),
        "config": config,
        "data": None if data is None else str(data),
        "settings": settings,
        "params": {n: _json_value(v) for n, v in result.params.items()},
        "stderr": None if result.stderr is None else {n: _json_value(v) for n, v in result.stderr.items()},
        "labels": labels,
        "covariance": none(result.covariance),
        "correlation": none(result.correlation),
        "loss": _json_value(loss),
        "iterations": int(loss.size - 1),
        "history": {n: _json_value(v) for n, v in result.history.items()},
        "noise": none(result.noise),
        "initial": initial,
    }


def _initial_lines(info: dict | None) -> list[str]:
    """The summary's lines about a fitted initial state (its Lk, how it was found, its writhe and the
    twisting moment)."""
    if not info or "lk" not in info:
        return []
    lk = info["lk"]
    lines = [
        f"  initial state: Lk = {lk:.6g} ({info['lk_mode']}), writhe {info['writhe']:.4g}"
        + (f"; scanned {', '.join(map(str, info['lk_scan']))}" if "lk_scan" in info else "")
    ]
    if "moment" in info:
        lines.append(
            f"  twisting moment a₃τ = {info['moment']:.6g} ± {info['moment_stderr']:.2g} "
            f"(ρ(a₃, Lk) = {info['correlation_a3_lk']:+.2f})"
        )
    return lines


def fit_command(args) -> int:
    import numpy as np
    import optimistix as optx

    from ..inverse.fit import fit
    from ..inverse.problem import check_params
    from .presets import build

    if args.loss == "huber" and args.huber_scale is None:
        raise ValueError(
            "--loss huber needs --huber-scale X, the distance (length units) beyond which a point's residual "
            "counts linearly (e.g. 2–3 times the tracking noise)"
        )
    if args.loss != "huber" and args.huber_scale is not None:
        raise ValueError(f"--huber-scale {args.huber_scale:g} is the scale of --loss huber; add --loss huber")
    params = _param_names(args.params)
    initial = _initial_state(args)
    data = _check_data(args.data)
    cfg = load_config(args.source, args.set, itemsize=8)
    out = _check_out(args.out, args.force, example="fit.json", hint="")
    _enable_cache(args)
    _set_x64(args, True)
    scene = build(cfg, "float64")
    try:
        check_params(scene, params)
    except (ValueError, TypeError) as e:
        raise type(e)(f"--params {args.params}: {str(e).removeprefix('fit: ')}") from None
    observed = _load_tracks(args, data, scene)
    dt = cfg["dt"] if args.dt is None else args.dt
    optimizer = optx.LevenbergMarquardt(**LM_TOLERANCES) if args.optimizer == "lm" else None
    t = time.perf_counter()
    result = fit(
        scene,
        observed,
        params,
        optimizer=optimizer,
        steps=args.steps,
        dt=dt,
        stepper=cfg["method"],
        match=args.match,
        noise=args.noise,
        loss=args.loss,
        huber_scale=args.huber_scale,
        initial=initial,
        progress=not args.no_progress,
    )
    seconds = time.perf_counter() - t
    loss = np.asarray(result.loss, np.float64)
    values = np.concatenate([np.ravel(np.asarray(v, np.float64)) for v in result.params.values()])
    if not (np.all(np.isfinite(values)) and np.isfinite(loss[-1])):
        raise FloatingPointError(
            f"the fit ended at non-finite values (loss {loss[-1]:g}); reduce --dt or start closer (--set)"
        )
    P = observed.projection
    settings = {
        "params": list(params),
        "dt": dt,
        "steps": args.steps,
        "method": cfg["method"],
        "optimizer": (
            f"optimistix.LevenbergMarquardt({LM_TOLERANCES})"
            if args.optimizer == "lm"
            else "optax.adam(0.05)"
        ),
        "loss": args.loss,
        "huber_scale": args.huber_scale,
        "noise": args.noise,
        "frame": observed.frame,
        "project": None if P is None else P.tolist(),
        "t0": observed.t0,
        "match": args.match,
        "frames": int(observed.t.size),
        "points": [int(x.shape[1]) for x in observed.rods],
        "initial": None
        if initial is None
        else {"depth": initial.depth, "twist": initial.twist, "lk": initial.lk},
    }
    record = fit_record(
        result,
        config=cfg,
        source=args.source,
        data=data,
        settings=settings,
        command=shlex.join(["jaxrod", *args.argv]),
    )
    text = json.dumps(record, indent=1, allow_nan=False)
    out.write_text(text + "\n", encoding="utf-8")
    print(result.summary())
    for line in _initial_lines(result.initial):
        print(line)
    points = "/".join(str(n) for n in settings["points"])
    print(
        f"jaxrod fit: {settings['frames']} frames of {points} points from {data}, {len(loss) - 1} iterations "
        f"in {seconds:.1f} s -> {out}"
    )
    return 0


def info(args) -> int:
    from ..output.io import attributes, datasets

    path = _check_file(args.file)
    attrs = attributes(path)
    for k, v in sorted(attrs.items()):
        print(f"{k:24s} {v}")
    names = datasets(path)
    for k, (shape, dtype) in sorted(names.items()):
        print(f"/{k:23s} {shape} {dtype}")
    if "rng.impl" in attrs:  # a thermal run: its random key
        seed = f", seed {attrs['seed']} ({attrs.get('seed.origin', '?')})" if "seed" in attrs else ""
        frames = (
            f"; the key after each of its {names['rng/key'][0][0]} frames in /rng/key"
            if "rng/key" in names
            else ""
        )
        print(
            f"{'random key':24s} {attrs['rng.impl']}, initial data {attrs.get('rng.initial')}{seed}{frames} "
            "(resume continues its stream)"
        )
    return 0


def plot(args) -> int:
    from ..analysis.diagnostics import plot_file
    from ..output.io import load

    path = _check_file(args.file)
    load(path)  # a jaxrod file, before plot_file makes the output folder
    if args.out is not None and Path(args.out).exists() and not Path(args.out).is_dir():
        raise NotADirectoryError(f"--out {args.out} is a file, not a directory")
    scene = None if args.flow is None else _stored_scene(args, path)  # before any figure is written
    for p in plot_file(path, args.out, frames=args.frames, gif=args.gif):
        print(p)
    if scene is not None:
        print(_flow_figure(args, path, scene))
    return 0


def _file_config(path: Path, attrs: dict, prefix: str, missing: str) -> tuple[dict, str]:
    """`(config, dtype)` of a file written by `jaxrod run`, from its `config` and `dtype` attributes
    (`jaxrod resume`, `jaxrod plot --flow`); `ValueError` starting with `prefix` for a file without a
    config (`missing` says what the command needs), an invalid config or dtype."""
    from .presets import resolve

    if "config" not in attrs:
        raise ValueError(f"{prefix}{path} has no 'config' attribute: {missing}")
    try:
        stored = json.loads(attrs["config"])
        if not isinstance(stored, dict):
            raise ValueError(f"a JSON {type(stored).__name__}, not an object")
        cfg = resolve(stored, {})
    except ValueError as e:  # also ConfigError, json.JSONDecodeError
        raise ValueError(f"{prefix}{path}: its 'config' attribute is not a valid config: {e}") from None
    dtype = str(attrs.get("dtype", "float64"))
    if dtype not in ("float32", "float64"):
        raise ValueError(f"{prefix}{path}: dtype attribute must be float32 or float64 (got {dtype!r})")
    return cfg, dtype


def _stored_scene(args, path: Path):
    """The scene of a file written by `jaxrod run`, rebuilt from its `config` attribute (`--flow`)."""
    from ..output import io
    from .presets import build

    cfg, dtype = _file_config(
        path,
        io.attributes(path),
        f"--flow {args.flow}: ",
        "the flow needs the scene, which `jaxrod plot` rebuilds from the config of a file written by "
        "`jaxrod run` (from Python: jaxrod.output.plot.plot_flow(scene, traj.rod(-1)))",
    )
    _set_x64(args, dtype == "float64")
    scene = build(cfg, dtype)
    if not scene.fluid.quasi_static and "fluid/u" not in io.datasets(path):
        raise ValueError(
            f"--flow {args.flow}: {path} holds no velocity snapshots (/fluid/u): the flow of model "
            f"'{scene.kind}' is the fluid's state, not a function of the rod's loads, and this file did not "
            "save it"
        )
    return scene


def _flow_figure(args, path: Path, scene) -> Path:
    """`<stem>_flow_<plane>.png`: `jaxrod.output.plot.plot_flow` of the file's last frame, through the rods'
    centre; a fluid with a velocity state (Navier–Stokes) draws its last saved snapshot."""
    from ..output import io
    from ..output.plot import plot_flow

    tr = io.load(path)
    u = None if scene.fluid.quasi_static else io.velocity(path, -1).astype(scene.rods[0].X.dtype)
    out = Path(args.out) if args.out else path.parent
    p = out / f"{path.stem}_flow_{args.flow}.png"
    plot_flow(scene, tr.rod(-1), plane=args.flow, t=float(tr.t[-1]), u=u, path=p)
    return p


def presets_command(args) -> int:
    from .schema import DESCRIPTIONS, PRESETS, as_toml, check_keys, key_table

    if args.name is not None:  # a preset is a complete, checked config (tests/frontends/test_cli.py)
        print(f"# jaxrod preset {args.name}: {DESCRIPTIONS[args.name]}")
        print(as_toml(check_keys(PRESETS[args.name], {})), end="")
        return 0
    print("Presets (jaxrod run PRESET; jaxrod presets NAME prints one as a TOML file):\n")
    width = max(map(len, PRESETS))
    for name in PRESETS:
        print(f"  {name:{width}s}  {DESCRIPTIONS[name]}")
    print("\nConfig keys (--set KEY=VALUE, or KEY = VALUE in a TOML file):\n")
    print(key_table())
    return 0


def _parsed(convert, ok, accepted: str):
    """An argparse `type`: `convert(text)` where it succeeds and `ok` holds of the value, else the usage
    error "must be {accepted} (got 'text')"."""

    def parse(text: str):
        try:
            v = convert(text)
        except ValueError:
            v = None
        if v is None or not ok(v):
            raise argparse.ArgumentTypeError(f"must be {accepted} (got {text!r})")
        return v

    return parse


_positive_int = _parsed(int, lambda v: v >= 1, "a positive integer")
_time = _parsed(float, lambda v: math.isfinite(v) and v >= 0, "a finite time ≥ 0")
_count = _parsed(int, lambda v: v >= 0, "an integer ≥ 0")
_positive = _parsed(float, lambda v: math.isfinite(v) and v > 0, "a finite number > 0")
_finite = _parsed(float, math.isfinite, "a finite number")


def _linking_number(text: str):
    if text in ("scan", "fit"):
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be scan, fit or an integer (got {text!r})") from None


def _projection(text: str):
    """`--project`: `xy`, or a JSON `(2, 3)` matrix (its rows the image axes in lab coordinates)."""
    from ..inverse.experiment import PROJECTIONS, projection_matrix

    if text in PROJECTIONS:
        return text
    try:
        P = json.loads(text)
        projection_matrix(P, "--project")
    except (ValueError, TypeError):
        raise argparse.ArgumentTypeError(
            f"must be {', '.join(PROJECTIONS)} or a JSON (2, 3) matrix of rank 2 such as "
            f"'[[1,0,0],[0,0,1]]' (got {text!r})"
        ) from None
    return P


FIT_EPILOG = """\
The scene is the config's (a preset, or a TOML file as for jaxrod run, with --set overrides); its
values of the fitted parameters are the starting guess. The simulation steps at the config's dt (or
--dt) with its method; the observed times (minus t0) must be whole numbers of steps. The tracks file
is read by jaxrod.io.load_observations: CSV columns t, point, x, y[, z][, rod] (no z: 2-D points, the
xy projection unless --project or the file says otherwise), or NPZ arrays t, X. Prints the estimates
with standard errors and writes --out (JSON: params, stderr, covariance, correlation, loss, history,
noise, the config, the data file, the settings and the initial-state report). Examples:

  jaxrod fit relax --data tracks.csv --out fit.json
  jaxrod fit ring.toml --data tracks.csv --params a12,a3,t0 --frame rigid --out fit.json
  jaxrod fit ring.toml --data movie.csv --twist-unknown --depth 3 --lk scan --out fit.json
  jaxrod fit ring.toml --data tracks.csv --loss huber --huber-scale 0.03 --optimizer adam --out fit.json

Exit status: 0 done; 2 a usage or input error (one line on stderr); 1 a fit whose simulation turned
non-finite (one line)."""


def _fit_parser(sub, raw):
    from .schema import PRESETS

    f = sub.add_parser(
        "fit",
        help="fit moduli of a preset or TOML config to tracked centerlines (CSV/NPZ), with standard errors",
        description="Fit parameters of a preset's or TOML config's scene to tracked centerlines in a CSV or\n"
        "NPZ file (jaxrod.fit), print the estimates with standard errors and write the result as JSON.",
        epilog=FIT_EPILOG,
        formatter_class=raw,
    )
    f.add_argument("source", help=f"preset name ({', '.join(PRESETS)}) or FILE.toml: the scene and start")
    f.add_argument("--data", required=True, metavar="TRACKS", help="tracked centerlines, a .csv or .npz file")
    f.add_argument(
        "--out", required=True, metavar="FILE.json", help="the JSON result (its directory must exist)"
    )
    f.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    f.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    f.add_argument(
        "--params",
        default=",".join(FIT_PARAMS),
        metavar="NAMES",
        help="the fitted parameters, comma-separated (default a12,a3; e.g. a12,a3,b, a12,a3,t0; "
        "names of jaxrod.parameters)",
    )
    f.add_argument(
        "--dt", type=_positive, default=None, metavar="DT", help="time step (default: the config's dt)"
    )
    f.add_argument(
        "--steps",
        type=_count,
        default=300,
        metavar="N",
        help="iterations at most (default 300; lm stops when converged)",
    )
    f.add_argument(
        "--optimizer",
        choices=("lm", "adam"),
        default="lm",
        help="lm: optimistix.LevenbergMarquardt(rtol=1e-8, atol=1e-10) (default); adam: optax.adam(0.05)",
    )
    f.add_argument(
        "--loss", choices=("squares", "huber"), default="squares", help="the loss (default squares)"
    )
    f.add_argument(
        "--huber-scale",
        type=_positive,
        default=None,
        metavar="X",
        help="with --loss huber: the residual distance (length units) beyond which a point counts linearly",
    )
    f.add_argument(
        "--noise",
        type=_positive,
        default=None,
        metavar="SIGMA",
        help="the tracking noise σ per coordinate, for the standard errors (default: from the residuals)",
    )
    f.add_argument(
        "--frame",
        choices=("box", "rigid"),
        default=None,
        help="box: the points are in the scene's frame; rigid: in a lab frame, whose rotation and "
        "translation are fitted too (default: the file's, else box)",
    )
    f.add_argument(
        "--project",
        type=_projection,
        default=None,
        metavar="xy|MATRIX",
        help="the projection of 2-D points: xy or a JSON (2, 3) matrix (default: the file's, else xy)",
    )
    f.add_argument(
        "--t0",
        type=_finite,
        default=None,
        metavar="T",
        help="the lab time of the simulation's t = 0 (default: the file's, else 0); --params ...,t0 fits it",
    )
    f.add_argument(
        "--match",
        choices=("points", "arclength", "nearest"),
        default=None,
        help="points: point j against the rod's point j; arclength: resampled by arclength, also frames of "
        "different point counts; nearest: each point against the closest point of the rod (default: points "
        "when the counts agree)",
    )
    f.add_argument(
        "--twist-unknown",
        action="store_true",
        help="build the initial rod from the first observed frame, its twist (a ring's linking number) "
        "unknown (jaxrod.InitialState)",
    )
    f.add_argument(
        "--depth",
        type=_count,
        default=None,
        metavar="K",
        help="with --twist-unknown: fitted depth coefficients of 2-D data (default 0)",
    )
    f.add_argument(
        "--twist-modes",
        type=_count,
        default=None,
        metavar="K",
        help="with --twist-unknown: fitted twist coefficients (default 0)",
    )
    f.add_argument(
        "--lk",
        type=_linking_number,
        default=None,
        metavar="N|scan|fit",
        help="with --twist-unknown, a ring's linking number: N, scan the integers 0..10 (default) or fit it",
    )
    f.add_argument("--no-progress", action="store_true", help="no progress bar")
    _cache_options(f)
    f.set_defaults(func=fit_command)


RUN_EPILOG = """\
A TOML file is a flat table of the keys below, optionally with preset = "NAME" as its base; --set values
override it (and the preset), each read with its key's type. Keys that do not apply to the chosen model
or shape are errors. Examples:

  jaxrod run relax --set nodes=32 --set t1=4 --out relax.h5
  jaxrod run michell --set model=stokes --set n=32 --set method=rkc --set dt=0.1 --out ring.h5
  jaxrod run thermal-filament --seed 1 --out filament.h5
  jaxrod run relax --set kT=0.01 --seed 3 --out warm.h5

Keys:

"""

MAIN_EPILOG = """\
Exit status: 0 done; 2 a usage or input error (one line on stderr); 1 a run stopped as unstable or
non-finite (its frames up to then are kept), a fit whose simulation turned non-finite, or an internal
error; 130 interrupted (jaxrod resume FILE continues).
JAXROD_DEBUG=1 shows tracebacks. run, resume and fit keep compiled programs in --cache-dir, else
$JAXROD_CACHE_DIR, else ~/.cache/jaxrod/jax ($XDG_CACHE_HOME/jaxrod/jax); --no-cache or
JAXROD_CACHE_DIR=off runs without."""


def _cache_options(p: argparse.ArgumentParser):
    """`--cache-dir DIR | --no-cache` of `run` and `resume`."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--cache-dir",
        metavar="DIR",
        default=None,
        help=f"folder of the compilation cache (default: ${CACHE_ENV}, else ~/.cache/jaxrod/jax)",
    )
    g.add_argument("--no-cache", action="store_true", help=f"no compilation cache (also: {CACHE_ENV}=off)")


def parser() -> argparse.ArgumentParser:
    from .. import __version__
    from .schema import PRESETS, key_table

    raw = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(
        prog="jaxrod",
        description="Kirchhoff rods with twist and bend in fluid.",
        epilog=MAIN_EPILOG,
        formatter_class=raw,
    )
    p.add_argument("--version", action="version", version=f"jaxrod {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser(
        "run",
        help="run a preset or a TOML config to an HDF5 file",
        description="Run a preset or a TOML config to an HDF5 file.",
        epilog=RUN_EPILOG + key_table(),
        formatter_class=raw,
    )
    r.add_argument("source", help=f"preset name ({', '.join(PRESETS)}) or FILE.toml")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    r.add_argument(
        "--seed",
        default=None,
        metavar="N",
        help="seed of the thermal noise's random key, an integer 0 ≤ N < 2³² (kT > 0 only; default 0, "
        "recorded in the file): the same seed gives the same run",
    )
    r.add_argument(
        "--out", required=True, metavar="FILE.h5", help="output HDF5 file (its directory must exist)"
    )
    r.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    r.add_argument("--float32", action="store_true", help="run in float32 (default float64)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    _cache_options(r)
    r.set_defaults(func=run)
    s = sub.add_parser(
        "resume",
        help="continue a run of `jaxrod run` (killed, or to a later --t1)",
        description="Continue a run written by `jaxrod run` from its last complete frame, with the config "
        "stored in the file (attribute 'config'), to its t1 or to a later --t1.",
    )
    s.add_argument("file", help="HDF5 file written by jaxrod run")
    s.add_argument("--t1", type=_time, default=None, metavar="T", help="final time (default: the run's t1)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    _cache_options(s)
    s.set_defaults(func=resume)
    _fit_parser(sub, raw)
    q = sub.add_parser("plot", help="PNG snapshots and time series of an HDF5 file")
    q.add_argument("file")
    q.add_argument("--out", default=None, metavar="DIR", help="output folder (default: next to the file)")
    q.add_argument(
        "--frames", type=_positive_int, default=6, metavar="N", help="number of 3D snapshots (≥ 1)"
    )
    q.add_argument("--gif", action="store_true", help="also write an animation")
    q.add_argument(
        "--flow",
        choices=("xy", "xz", "yz"),
        default=None,
        metavar="PLANE",
        help="also the flow field of the last frame in the plane xy, xz or yz through the rods' centre "
        "(a file of `jaxrod run`: the scene is rebuilt from its config)",
    )
    q.set_defaults(func=plot)
    i = sub.add_parser("info", help="attributes and datasets of an HDF5 file")
    i.add_argument("file")
    i.set_defaults(func=info)
    k = sub.add_parser("presets", help="the presets and every config key (type, default, range, meaning)")
    k.add_argument("name", nargs="?", choices=list(PRESETS), help="print this preset's config as TOML")
    k.set_defaults(func=presets_command)
    return p


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _runtime_message(text: str) -> str:
    """The message of a check inside a compiled run (`eqx.error_if`): equinox puts it between the stack
    inside jit and its own advice on debugging, after `EquinoxRuntimeError: `."""
    m = re.search(r"EquinoxRuntimeError: (.*?)(?:\n\s*\n-{3,}|\Z)", text, re.S)
    return m.group(1) if m else text


def _message(e: BaseException) -> str:
    eqx = sys.modules.get("equinox")  # loaded by any run (a check inside one needs it)
    if eqx is not None and isinstance(e, eqx.EquinoxRuntimeError):
        return _one_line(_runtime_message(str(e)))
    if isinstance(e, OSError) and e.strerror and e.filename is not None:
        return _one_line(f"{e.filename}: {e.strerror}")
    if isinstance(e, KeyError) and len(e.args) == 1:
        return _one_line(e.args[0] if isinstance(e.args[0], str) else f"missing key {e.args[0]!r}")
    return _one_line(str(e) or type(e).__name__)


def _run_failures() -> tuple[type, ...]:
    """The errors of a run that failed rather than of its input: `jaxrod.NonFiniteError` (the state turned
    non-finite), `jaxrod.StabilityError` (the run turned unstable), equinox's `EquinoxRuntimeError`
    (a check of jaxrod inside the compiled run, `eqx.error_if`: a `FreeSpace` rod point that reached the
    wall, an adaptive run out of steps) and `FloatingPointError` (a fit whose simulation turned
    non-finite). Imported only once an error is caught, so that `--help` and
    `presets` import no JAX."""
    from equinox import EquinoxRuntimeError

    from ..integrate.drivers import NonFiniteError
    from ..integrate.timestep import StabilityError

    # FloatingPointError: `jaxrod.fit`'s simulation turned non-finite at an iterate (`jaxrod fit`)
    return NonFiniteError, StabilityError, EquinoxRuntimeError, FloatingPointError


def _failure(e: BaseException, out) -> str:
    """The one line of a failed run: its error, and where the frames before the failure are (unless the
    message says so already)."""
    text = _message(e)
    if out is not None and Path(out).is_file() and str(out) not in text:
        text = f"{text.rstrip('.')}; the frames before it are in {out}"
    return text


def main(argv: list[str] | None = None) -> int:
    """Run the command line `argv` (default `sys.argv[1:]`); returns the exit status (see the module
    docstring): 0, 1 (a non-finite run, an internal error), 2 (a usage or input error), 130 (Ctrl-C)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser().parse_args(argv)
    except SystemExit as e:  # --help, --version, usage errors (argparse prints them)
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_USAGE)
    args.argv = argv
    name = f"jaxrod {args.command}"
    debug = os.environ.get("JAXROD_DEBUG", "") not in ("", "0")

    def say(text):
        for where in (args.command, "attributes", "datasets", "load"):  # jaxrod.io's "load: ..."
            text = text.removeprefix(f"{where}: ")
        print(f"{name}: {text}", file=sys.stderr)

    def show_warning(message, category, filename, lineno, file=None, line=None):
        # a library warning that starts with the command's own name (`fit: ...` of `jaxrod fit`) drops it
        say(f"warning: {_one_line(message).removeprefix(f'{args.command}: ')}")

    with warnings.catch_warnings():
        warnings.showwarning = show_warning
        try:
            return args.func(args)
        except KeyboardInterrupt:
            if debug:
                raise
            out = getattr(args, "frames_file", None)
            if out is not None and Path(out).exists():
                say(f"interrupted; the frames written so far are in {out} (jaxrod resume {out} continues)")
            else:
                say("interrupted")
            return EXIT_INTERRUPTED
        except BrokenPipeError:  # e.g. `jaxrod presets | head`
            try:
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except (OSError, ValueError):
                pass
            return EXIT_FAILED
        except USER_ERRORS as e:
            if debug:
                raise
            say(_message(e))
            return EXIT_USAGE
        except Exception as e:
            if debug:
                raise
            if isinstance(e, _run_failures()):
                say(_failure(e, getattr(args, "frames_file", None)))
                return EXIT_FAILED
            say(
                f"internal error: {type(e).__name__}: {_message(e)} (please report it; JAXROD_DEBUG=1 "
                "shows the traceback)"
            )
            return EXIT_FAILED
        finally:
            if hasattr(args, "restore_cache"):
                from ..integrate.compilation import _restore

                _restore(args.restore_cache)
            if hasattr(args, "restore_x64"):
                import jax

                jax.config.update("jax_enable_x64", args.restore_x64)


if __name__ == "__main__":
    raise SystemExit(main())
