"""The `jaxrod` command line: `jaxrod run`, `jaxrod plot`, `jaxrod info`.

    jaxrod run PRESET|FILE.toml [--set key=value ...] --out FILE.h5 [--float32] [--no-progress]
    jaxrod plot FILE.h5 [--out DIR] [--gif] [--frames 6]
    jaxrod info FILE.h5

Presets: `michell` (IBAMR ex4's twisted ring in Navier–Stokes), `michell-stokes`, `relax`, `helix`; the
keys are those of `jaxrod.presets` (a TOML file is a flat table of them, optionally with
`preset = "..."` as its base).
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path


def _value(text: str):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def load_config(source: str, sets: list[str]) -> dict:
    """The config of a preset name or TOML file, with `key=value` overrides."""
    from .presets import PRESETS, config

    overrides = {}
    if source.endswith(".toml"):
        table = tomllib.loads(Path(source).read_text())
        preset = table.pop("preset", None)
        overrides.update(table)
    elif source in PRESETS:
        preset = source
    else:
        raise SystemExit(
            f"jaxrod run: {source!r} is neither a preset ({', '.join(PRESETS)}) nor a .toml file."
        )
    for item in sets:
        if "=" not in item:
            raise SystemExit(f"jaxrod run: --set expects key=value; got {item!r}.")
        k, v = item.split("=", 1)
        overrides[k.strip()] = _value(v.strip())
    try:
        return config(preset, **overrides)
    except ValueError as e:
        raise SystemExit(f"jaxrod run: {e}") from None


def run(args) -> int:
    import jax

    if not args.float32:
        jax.config.update("jax_enable_x64", True)
    from .presets import run as run_config

    cfg = load_config(args.source, args.set)
    t0 = time.perf_counter()
    command = " ".join(["jaxrod", *args.argv])
    tr = run_config(cfg, args.out, progress=not args.no_progress, command=command)
    print(
        f"jaxrod run: {len(tr)} frames to t = {float(tr.t[-1]):g} in {time.perf_counter() - t0:.1f} s "
        f"-> {args.out}"
    )
    return 0


def info(args) -> int:
    from .io import attributes, datasets

    for k, v in sorted(attributes(args.file).items()):
        print(f"{k:24s} {v}")
    for k, (shape, dtype) in sorted(datasets(args.file).items()):
        print(f"/{k:23s} {shape} {dtype}")
    return 0


def plot(args) -> int:
    from .diagnostics import plot_file

    paths = plot_file(args.file, args.out, frames=args.frames, gif=args.gif)
    for p in paths:
        print(p)
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jaxrod", description="Kirchhoff rods with twist and bend in fluid.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a preset or a TOML config to an HDF5 file")
    r.add_argument("source", help="preset name (michell, michell-stokes, relax, helix) or FILE.toml")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    r.add_argument("--out", required=True, help="output HDF5 file")
    r.add_argument("--float32", action="store_true", help="run in float32 (default float64)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=run)
    q = sub.add_parser("plot", help="PNG snapshots and time series of an HDF5 file")
    q.add_argument("file")
    q.add_argument("--out", default=None, help="output folder (default: next to the file)")
    q.add_argument("--frames", type=int, default=6, help="number of 3D snapshots")
    q.add_argument("--gif", action="store_true", help="also write an animation")
    q.set_defaults(func=plot)
    i = sub.add_parser("info", help="attributes and datasets of an HDF5 file")
    i.add_argument("file")
    i.set_defaults(func=info)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    args.argv = argv
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
