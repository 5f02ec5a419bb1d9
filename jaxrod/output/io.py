"""HDF5 output of simulations (the only module that imports h5py), with an XDMF sidecar for ParaView.

**Layout of a scene of one rod** (T frames, T_f fluid snapshots):

| path | shape | |
|---|---|---|
| `/t`, `/step` | (T,) | time and step index of each frame |
| `/rod/X` | (T, Mx, 3) | centerline points |
| `/rod/D` | (T, M, 3, 3) | triads, `D[t, k, i]` = Dⁱ⁺¹ |
| `/energy` | (T,) | potential energy: elastic (eq. 70) plus the scene's terms |
| `/fluid/kinetic_energy` | (T,) | NS only |
| `/fluid/u`, `/fluid/t` | (T_f, 3, n, n, n), (T_f,) | optional velocity snapshots (NS); axes x-fastest |
| `/state/u`, `/state/frames` | (2, 3, n, n, n), (2,) | NS restart state, double-buffered |
| `/complete_frames` | (1,) | the number of frames completely written |

`/fluid/u[t, c, k, j, i]` is component c at (x_i, y_j, z_k): the grid axes are stored reversed, the
order in which XDMF/VTK read a grid (x fastest), so ParaView shows the fluid in the rod's frame;
`velocity(path, i)` returns snapshot i in jaxrod's `(3, n, n, n)` layout.

Attributes of `/`: every scene parameter (`scene.*`, the rod's `rod.closed`, `rod.M`, `rod.ds`, its
`moduli.a`, `moduli.b`, `moduli.kappa`, the fluid's `fluid.*`), the run parameters (`run.*`), the
jaxrod and JAX versions, the dtype, and the command line when run from the CLI.

**Layout of a scene of several rods** (`Scene((rod0, rod1, ...), ...)`, even a tuple of one): one group
per rod, `/rods/<j>` for rod j = 0, 1, …, in the scene's order; everything else as above, shared by the
rods (`/t`, `/step`, `/energy` (the total potential energy of all rods and terms),
`/fluid/kinetic_energy`, `/fluid/u`, `/state/*`, `/complete_frames`):

| path | shape | |
|---|---|---|
| `/rods/<j>/X` | (T, Mx_j, 3) | centerline points of rod j |
| `/rods/<j>/D` | (T, M_j, 3, 3) | triads of rod j |

Attributes of `/rods/<j>`: `closed`, `M` (triads; Mx_j = M_j for a closed rod, M_j + 1 for an open
one), `ds`, `moduli.a`, `moduli.b`, `moduli.kappa` (float64). The root attributes are those above but
the per-rod ones (no `rod.*`, `moduli.*`), with `scene.rods`, the number of rods, which marks the layout.

**Energy terms.** A scene with terms (`Scene(..., terms=...)`) records them as root attributes:
`terms.count` and, for term i, `terms.<i>.<name>` for each entry of its `attributes()` (`terms.0.kind`,
`terms.0.stiffness`, …). A scene without terms writes none of them (the files of earlier versions).

**Crash safety.** The file is written in HDF5's single-writer/multiple-reader mode (SWMR,
`libver="latest"`), in which the file on disk is a consistent HDF5 file after every flush. Each chunk
of frames is appended and flushed; the NS restart state goes to the buffer slot not holding the
current restart state, is flushed, and only then is its frame count written (and flushed), so a
process killed at any point leaves a file whose frames and restart state agree (`read_restart` uses
the slot with the larger complete frame count and truncates frames written after it).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py
import jax
import numpy as np

from .. import _checks
from ..scene import Scene
from .trajectory import Trajectory


class FileFormatError(ValueError):
    """A file that `jaxrod` cannot read as its own output: not HDF5, not written by `jaxrod.simulate`,
    or damaged so that not even one complete frame can be read. The message names the file."""


class ResumeError(ValueError):
    """`simulate(resume=...)` with a file that the run cannot continue exactly: the file was written by
    another scene or run (the message names each differing attribute with both values), or `t1` lies
    before the file's last frame."""


class DamagedFileWarning(UserWarning):
    """A file with frames that were not completely written (a killed process, a copy cut short): `load`
    and `resume` use the complete frames before the first damaged one, and this warning names the file
    and how many frames were dropped."""


def _path(path, where: str) -> Path:
    if not isinstance(path, (str, Path)) and not hasattr(path, "__fspath__"):
        raise TypeError(f"{where}: a file path must be a str or os.PathLike; got {_checks.show(path)}.")
    return Path(path)


def _open(path, where: str, *, jaxrod_file: bool = True):
    """`h5py.File(path, "r")` (SWMR) with one-line errors: `FileNotFoundError`, `IsADirectoryError`,
    `FileFormatError` for a file that is not HDF5 or (with `jaxrod_file`) not written by `simulate`."""
    path = _path(path, where)
    if not path.exists():
        raise FileNotFoundError(f"{where}: no such file at path {path}")
    if path.is_dir():
        raise IsADirectoryError(f"{where}: {path} is a directory, not an HDF5 file.")
    size, stored = path.stat().st_size, _stored_eof(path)
    if stored is not None and size < stored:
        raise FileFormatError(
            f"{where}: {path} is damaged: it was cut short ({size} of its {stored} bytes are there), so no "
            "frame of it can be trusted."
        )
    try:  # a normal read first: HDF5 then checks the file's integrity itself
        f = h5py.File(path, "r", libver="latest")
    except OSError as e:
        if "signature" in str(e) or "truncated" in str(e):
            raise FileFormatError(
                f"{where}: the file at path {path} is not a readable HDF5 file ({_first_line(e)})."
            ) from None
        try:  # a file still open for writing, or left so by a killed run: read it as SWMR does
            f = h5py.File(path, "r", libver="latest", swmr=True)
        except OSError as e:
            raise FileFormatError(
                f"{where}: the file at path {path} is not a readable HDF5 file ({_first_line(e)})."
            ) from None
    if jaxrod_file and not _is_jaxrod(f):
        f.close()
        raise FileFormatError(
            f"{where}: {path} is an HDF5 file but not one written by jaxrod.simulate (it lacks /t, /rod/X or "
            "the rod.ds and rod.closed attributes, or for several rods the scene.rods attribute and "
            "/rods/0/X)."
        )
    return f


def _is_jaxrod(f) -> bool:
    """Whether an open file has the layout of `simulate`'s files: one rod or several (module docstring)."""
    if "t" not in f:
        return False
    if "scene.rods" in f.attrs:
        n = f.attrs["scene.rods"]
        return (
            np.ndim(n) == 0
            and int(n) >= 1
            and all(
                f"rods/{j}/X" in f and f"rods/{j}/D" in f and "ds" in f[f"rods/{j}"].attrs
                for j in range(int(n))
            )
        )
    return "rod/X" in f and "rod.ds" in f.attrs and "rod.closed" in f.attrs


def _several(f) -> bool:
    """Whether an open `simulate` file has the layout of several rods (`/rods/<j>`)."""
    return "scene.rods" in f.attrs


def _stored_eof(path: Path) -> int | None:
    """The end-of-file address that an HDF5 superblock of version 2 or 3 (what `libver="latest"`
    writes) records, or `None` for other files. A file shorter than it was cut short: HDF5 itself
    reports that on a normal open, but a reader in SWMR mode (needed for a file left open by a killed
    run) would retry its metadata reads for minutes instead."""
    with open(path, "rb") as fh:
        head = fh.read(48)
    if len(head) < 12 or head[:8] != b"\x89HDF\r\n\x1a\n" or head[8] not in (2, 3):
        return None
    so = head[9]  # size of offsets
    start = 12 + 2 * so  # signature, version, sizes, flags; base address, extension address; then EOF
    if so not in (4, 8) or len(head) < start + so:
        return None
    return int.from_bytes(head[start : start + so], "little")


def _first_line(e) -> str:
    return str(e).splitlines()[0] if str(e) else type(e).__name__


def check_output(path, overwrite: bool, where: str = "simulate") -> Path:
    """The checks on an output path before any computing: its folder exists, it is not a folder, and an
    existing file is only replaced with `overwrite=True` (`FileExistsError` otherwise)."""
    path = _path(path, f"{where}: out")
    overwrite = _checks.boolean(where, "overwrite", overwrite)
    if path.is_dir():
        raise IsADirectoryError(f"{where}: out = {path} is a directory; give a file name such as run.h5.")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"{where}: the folder of out = {path} does not exist: {path.parent}")
    if path.exists() and not overwrite:
        raise FileExistsError(
            f"{where}: out = {path} exists; pass overwrite=True (CLI: --force) to replace it, or "
            f"resume={str(path)!r} (CLI: jaxrod resume) to continue it."
        )
    return path


def check_attrs(attrs, where: str = "simulate") -> dict:
    """`attrs` as a dict of HDF5-storable attributes (str keys; numbers, strings, booleans or numeric
    arrays as values)."""
    if attrs is None:
        return {}
    _checks.instance(where, "attrs", attrs, dict, "dict of HDF5 attributes")
    for k, v in attrs.items():
        if not isinstance(k, str) or not k:
            raise TypeError(f"{where}: attrs keys must be non-empty strings; got {_checks.show(k)}.")
        ok = isinstance(v, (str, bytes, bool, int, float, np.bool_, np.number))
        if not ok:
            try:
                a = np.asarray(v)
                ok = a.dtype != object and (np.issubdtype(a.dtype, np.number) or a.dtype.kind in "bSU")
            except Exception:
                ok = False
        if not ok:
            raise TypeError(
                f"{where}: attrs[{k!r}] must be a number, string, boolean or numeric array (an HDF5 "
                f"attribute); got {type(v).__name__} {_checks.show(v)}."
            )
    return dict(attrs)


def scene_attrs(scene: Scene) -> dict:
    """The scene's parameters as a flat dict of HDF5 attributes of `/`: for a scene of several rods
    without the per-rod ones (`rod_attrs`), with `scene.rods`; with the terms' (`term_attrs`) when the
    scene has terms."""
    fl, rod = scene.fluid, scene.rods[0]
    a = {"scene.kind": scene.kind, "scene.couples": scene.couples}
    if scene.several:
        a["scene.rods"] = len(scene.rods)
    else:  # rod.closed, rod.M, rod.ds, moduli.a, moduli.b, moduli.kappa
        one = _one_rod_attrs(scene.rod, scene.moduli)
        a.update({k if k.startswith("moduli.") else f"rod.{k}": v for k, v in one.items()})
    a.update({"dtype": str(rod.X.dtype), "jaxrod.version": _version(), "jax.version": jax.__version__})
    a.update(fl.attributes())  # each fluid model names its own parameters
    a.update(term_attrs(scene))
    return a


def _one_rod_attrs(rod, m) -> dict:
    return {
        "closed": rod.closed,
        "M": rod.n_triads,
        "ds": float(rod.ds),
        "moduli.a": np.asarray(m.a, np.float64),
        "moduli.b": np.asarray(m.b, np.float64),
        "moduli.kappa": np.asarray(m.kappa, np.float64),
    }


def rod_attrs(scene: Scene) -> list[dict]:
    """The attributes of each rod's group `/rods/<j>` of a several-rod file: `closed`, `M`, `ds`,
    `moduli.a`, `moduli.b`, `moduli.kappa`."""
    return [_one_rod_attrs(r, m) for r, m in zip(scene.rods, scene.moduli_list)]


def term_attrs(scene: Scene) -> dict:
    """The scene's energy terms as attributes: `terms.count` and `terms.<i>.<name>` for each entry of
    term i's `attributes()` (lists as arrays); empty for a scene without terms."""
    if not scene.terms:
        return {}
    a = {"terms.count": len(scene.terms)}
    for i, term in enumerate(scene.terms):
        for k, v in term.attributes().items():
            if isinstance(v, (list, tuple)):
                v = np.asarray(v, np.float64 if any(isinstance(x, float) for x in v) else np.int64)
            a[f"terms.{i}.{k}"] = v
    return a


# The fields of a saved frame (`simulate`'s chunks, `Trajectory`) and their datasets.
FRAMES = {
    "t": "t",
    "step": "step",
    "X": "rod/X",
    "D": "rod/D",
    "energy": "energy",
    "kinetic_energy": "fluid/kinetic_energy",
}


def _frame_datasets(f) -> dict:
    """`FRAMES` of an open file: for a several-rod file `X` and `D` are tuples of the datasets of each
    rod (`rods/<j>/X`, `rods/<j>/D`)."""
    if not _several(f):
        return FRAMES
    n = int(f.attrs["scene.rods"])
    return {
        **FRAMES,
        "X": tuple(f"rods/{j}/X" for j in range(n)),
        "D": tuple(f"rods/{j}/D" for j in range(n)),
    }


def _flat(names) -> tuple:
    return names if isinstance(names, tuple) else (names,)


def _frame_names(f) -> list[str]:
    """Every frame dataset (leading frame axis) that the file has."""
    return [name for names in _frame_datasets(f).values() for name in _flat(names) if name in f]


def _version() -> str:
    from .. import __version__

    return __version__


class Writer:
    """Streaming HDF5 writer of `simulate` (see the module docstring). Use as a context manager."""

    def __init__(self, path, scene: Scene, attrs: dict | None = None, *, fluid_snapshots=False, resume=False):
        self.path = Path(path)
        self.ns = scene.u is not None  # a fluid state to restart from (NavierStokes)
        dt = scene.rods[0].X.dtype
        if resume:
            # Attributes can only change before SWMR writing starts (`attrs`: e.g. a later run.t1).
            self.f = h5py.File(self.path, "r+", libver="latest")
            for k, v in (attrs or {}).items():
                self.f.attrs[k] = v
            if "complete_frames" not in self.f:  # a file of an earlier version
                self.f.create_dataset("complete_frames", data=np.array([_frame_count(self.f)], np.int64))
            self.f.swmr_mode = True
            return
        self.f = f = h5py.File(self.path, "w", libver="latest")
        # Unwritten or lost chunks read as the fill value: NaN (and step −1), never as zeros, so that a
        # damaged file is detected (`complete_frames`).
        mk = lambda name, shape, dtype=dt: f.create_dataset(
            name,
            shape=(0,) + shape,
            maxshape=(None,) + shape,
            dtype=dtype,
            chunks=(max(1, 4096 // max(1, int(np.prod(shape)))),) + shape,
            fillvalue=-1 if np.issubdtype(dtype, np.integer) else np.nan,
        )
        f.create_dataset("complete_frames", data=np.zeros(1, np.int64))
        mk("t", ())
        mk("step", (), np.int64)
        if scene.several:  # one group per rod, its layout and moduli as the group's attributes
            for j, (rod, a) in enumerate(zip(scene.rods, rod_attrs(scene))):
                mk(f"rods/{j}/X", (rod.X.shape[0], 3))
                mk(f"rods/{j}/D", (rod.n_triads, 3, 3))
                for k, v in a.items():
                    f[f"rods/{j}"].attrs[k] = v
        else:
            mk("rod/X", (scene.rod.X.shape[0], 3))
            mk("rod/D", (scene.rod.n_triads, 3, 3))
        mk("energy", ())
        if self.ns:
            mk("fluid/kinetic_energy", ())
        grid = getattr(scene.fluid, "grid", None)
        n = grid.n if grid is not None else 0
        if fluid_snapshots and n:
            f.create_dataset(
                "fluid/u",
                shape=(0, 3, n, n, n),
                maxshape=(None, 3, n, n, n),
                dtype=dt,
                chunks=(1, 3, n, n, n),
            )
            mk("fluid/t", ())
        if self.ns:
            f.create_dataset("state/u", shape=(2, 3, n, n, n), dtype=dt)
            f.create_dataset("state/frames", data=np.zeros(2, np.int64))
        for k, v in {**scene_attrs(scene), **(attrs or {})}.items():
            f.attrs[k] = v
        f.swmr_mode = True
        f.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self.f.id.valid:
            self.f.flush()
            self.f.close()

    @property
    def frames(self) -> int:
        return int(self.f["t"].shape[0])

    def append(self, chunk: dict):
        """Append frames (a dict of arrays with leading frame axis) and flush."""
        T0, T = self.frames, len(chunk["t"])
        if T == 0:
            return
        # Every dataset but /t first, then /t: a reader (or `read_restart`) takes the frame count from
        # the shortest dataset, so a frame is complete once /t has it.
        names = _frame_datasets(self.f)
        for key in list(FRAMES)[1:] + ["t"]:
            values = chunk[key] if isinstance(names[key], tuple) else (chunk[key],)
            for name, value in zip(_flat(names[key]), values):
                if name not in self.f:  # kinetic energy: NS only
                    continue
                ds = self.f[name]
                ds.resize(T0 + T, axis=0)
                ds[T0:] = np.asarray(value)
        self.f.flush()
        # The count of complete frames, written once the frames are on disk.
        self.f["complete_frames"][0] = T0 + T
        self.f.flush()

    def write_state(self, u, frames: int):
        """The NS restart state after `frames` frames, double-buffered (see the module docstring)."""
        fr = self.f["state/frames"]
        slot = int(np.argmin(fr[...]))
        fr[slot] = -1  # this slot is being overwritten: not a valid restart state until its count is set
        self.f.flush()
        self.f["state/u"][slot] = np.asarray(u)
        self.f.flush()
        fr[slot] = frames
        self.f.flush()

    def snapshot(self, t, u):
        """Append a fluid velocity snapshot (when the file was opened with `fluid_snapshots=True`)."""
        if "fluid/u" not in self.f:
            return
        for name, v in (("fluid/u", np.asarray(u)[None]), ("fluid/t", np.asarray([t]))):
            ds = self.f[name]
            ds.resize(ds.shape[0] + 1, axis=0)
            ds[-1:] = np.swapaxes(v, 2, 4) if name == "fluid/u" else v
        self.f.flush()


def _frame_count(f) -> int:
    """Frames recorded: the shortest frame dataset, and at most the `complete_frames` count."""
    T = min(int(f[name].shape[0]) for name in _frame_names(f))
    if "complete_frames" in f:
        T = min(T, int(f["complete_frames"][0]))
    return T


def complete_frames(f) -> tuple[int, int]:
    """`(good, recorded)`: of the `recorded` frames (`_frame_count`), the number `good` before the first
    damaged one. A frame is damaged when any of its values is non-finite (lost chunks read as NaN; a
    finished frame is always finite, since `simulate` stops before writing a non-finite one), its step
    is not larger than the previous one, or its time is not step·dt."""
    T = _frame_count(f)
    if T == 0:
        return 0, 0
    t, step = np.asarray(f["t"][:T], np.float64), np.asarray(f["step"][:T])
    ok = np.isfinite(t) & (step >= 0)
    ok[1:] &= np.diff(step) > 0
    dt = f.attrs.get("run.dt")
    if dt is not None:
        eps = np.finfo(f["t"].dtype).eps
        ok &= np.abs(t - step * float(dt)) <= 100 * eps * np.maximum(1.0, np.abs(t))
    for name in _frame_names(f):
        if name not in ("t", "step"):
            ok &= np.isfinite(np.asarray(f[name][:T]).reshape(T, -1)).all(axis=1)
    bad = np.flatnonzero(~ok)
    return (int(bad[0]) if bad.size else T), T


def _good_frames(f, path, where: str) -> int:
    """`complete_frames` with the damage reported: `FileFormatError` when no frame is complete, else a
    `DamagedFileWarning` when frames are dropped."""
    good, recorded = complete_frames(f)
    if good == 0:
        raise FileFormatError(
            f"{where}: {path} holds no complete frame"
            + (f" ({recorded} recorded, the first one damaged)." if recorded else ".")
        )
    if good < recorded:
        import warnings

        warnings.warn(
            f"{where}: {path} is damaged: frame {good} of {recorded} (step {int(f['step'][good])}) and later "
            f"are incomplete; using the {good} complete frames before it.",
            DamagedFileWarning,
            stacklevel=3,
        )
    return good


def _restart(f):
    """`(frames, u)` of the newest complete, finite NS restart state (`(0, None)` if there is none)."""
    if "state/frames" not in f:
        return 0, None
    fr = f["state/frames"][...]
    for slot in np.argsort(fr)[::-1]:
        if fr[slot] <= 0:
            break
        u = f["state/u"][int(slot)]
        if np.all(np.isfinite(u)):
            return int(fr[slot]), u
    return 0, None


def read_restart(path, where: str = "resume"):
    """`(frames, X, D, step, t, u)`: the last complete frame of a file for `simulate(resume=...)`. For NS
    the frame is the one of the newest complete restart state, and `u` its velocity. For a several-rod
    file `X` and `D` are tuples, one array per rod."""
    with _open(path, where) as f:
        T = _good_frames(f, path, where)
        u = None
        if "state/frames" in f:
            frames, u = _restart(f)
            if u is None:
                raise FileFormatError(f"{where}: {path} holds no complete restart state of the fluid yet.")
            T = min(T, frames)
        i = T - 1
        names = _frame_datasets(f)
        X, D = (_read(f, names[k], i) for k in "XD")
        return T, X, D, int(f["step"][i]), float(f["t"][i]), u


def _read(f, names, index):
    """`f[name][index]` of a dataset name, or a tuple of them for a tuple of names (several rods)."""
    if isinstance(names, tuple):
        return tuple(f[name][index] for name in names)
    return f[names][index]


def _differences(file_attrs: dict, want: dict, of: str = "") -> list[str]:
    """`"name: file X, this run Y"` (`"name<of>: ..."`, e.g. `of=" of rod 1"`) for each attribute of
    `want` that the file lacks or holds otherwise (numbers to 1e-12 relative: the file stores the run's
    values in float64)."""
    out = []
    for k, v in want.items():
        if k not in file_attrs:
            out.append(f"{k}{of}: not in the file, this run {_fmt(v)}")
            continue
        f = file_attrs[k]
        if isinstance(v, str) or isinstance(f, (str, bytes)):
            same = str(f.decode() if isinstance(f, bytes) else f) == str(v)
        else:
            a, b = np.asarray(f, np.float64), np.asarray(v, np.float64)
            same = a.shape == b.shape and np.allclose(a, b, rtol=1e-12, atol=0)
        if not same:
            out.append(f"{k}{of}: file {_fmt(f)}, this run {_fmt(v)}")
    return out


def _fmt(v) -> str:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, np.ndarray):
        return repr(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (np.floating, float)):
        return f"{float(v):.12g}"
    return repr(v.decode() if isinstance(v, bytes) else v)


def _term_differences(file_attrs: dict, terms: dict, scene: Scene) -> list[str]:
    """The differences of the energy terms: their number (`terms.count`, 0 when absent: a file without
    terms), then, for as many as both have, every `terms.<i>.*` attribute in either."""
    n_file, n_run = int(file_attrs.get("terms.count", 0)), len(scene.terms)
    if n_file != n_run:
        kinds = lambda ks: " (" + ", ".join(ks) + ")" if ks else ""
        file_kinds = [str(_fmt(file_attrs.get(f"terms.{i}.kind", "?"))).strip("'") for i in range(n_file)]
        run_kinds = [type(term).__name__ for term in scene.terms]
        return [f"terms.count: file {n_file}{kinds(file_kinds)}, this run {n_run}{kinds(run_kinds)}"]
    out = _differences(file_attrs, {k: v for k, v in terms.items() if k != "terms.count"})
    extra = [k for k in file_attrs if k.startswith("terms.") and k != "terms.count" and k not in terms]
    return out + [f"{k}: file {_fmt(file_attrs[k])}, not in this run" for k in extra]


# Attributes that describe the software, not the physics or the run: not compared by `resume`.
_NOT_COMPARED = ("jaxrod.version", "jax.version")


def check_resume(path, scene: Scene, run: dict, where: str = "simulate: resume"):
    """Check that `simulate(scene, ..., resume=path)` can continue the file exactly, and return
    `read_restart(path)` (for a scene of several rods, with `X` and `D` tuples). `run` holds the run's
    `run.*` attributes (`run.t1`, `run.dt`, `run.save_every`, `run.method`).

    Compared: `run.dt`, `run.save_every`, `run.method` and the stepper's settings `run.<method>.*`
    (when the file has them); every scene attribute of `scene_attrs` (the
    node count, closedness and Δs, the moduli a, b and κ, the fluid model and its parameters, the grid,
    the delta's width and kind, the couples switch, the dtype); the energy terms (their number and each
    one's `attributes()`); and the initial rod (frame 0) with `scene.rod`. For several rods: their
    number, and for each rod j the attributes of `/rods/<j>` (`rod_attrs`) and its initial rod, each
    difference named with the rod's index. `run.t1` must be no earlier than the file's last frame.
    **Raises:** `ResumeError` naming each differing attribute with the file's and the run's values;
    `FileNotFoundError`, `FileFormatError` for a missing, foreign or damaged file."""
    with _open(path, where) as f:
        file_attrs = dict(f.attrs)
        want = {k: v for k, v in scene_attrs(scene).items() if k not in _NOT_COMPARED}
        terms = {k: want.pop(k) for k in list(want) if k.startswith("terms.")}
        file_several = _several(f)
        diffs = []
        if file_several != scene.several:  # one layout against the other: the per-rod attributes differ
            count = lambda n: f"{n} rods (a tuple of rods)" if n != 1 else "a tuple of one rod"
            diffs.append(
                "scene.rods: file "
                + (count(int(file_attrs["scene.rods"])) if file_several else "a single rod (not a tuple)")
                + ", this run "
                + (count(len(scene.rods)) if scene.several else "a single rod (not a tuple)")
            )
            per_rod = ("rod.", "moduli.", "scene.rods")
            want = {k: v for k, v in want.items() if not k.startswith(per_rod)}
        # The stepper's settings (`run.<method>.*`) are compared when the file has them: files of jaxrod
        # 0.1.0 recorded the method alone.
        want.update({k: v for k, v in run.items() if k != "run.t1" and (k.count(".") < 2 or k in file_attrs)})
        diffs += _differences(file_attrs, want)
        diffs += _term_differences(file_attrs, terms, scene)
        if file_several and scene.several:
            n = min(int(file_attrs["scene.rods"]), len(scene.rods))
            for j, mine in enumerate(rod_attrs(scene)[:n]):
                diffs += _differences(dict(f[f"rods/{j}"].attrs), mine, f" of rod {j}")
        if not diffs and f["t"].shape[0]:
            names = _frame_datasets(f)
            for j, rod in enumerate(scene.rods):
                for key, mine in (("X", rod.X), ("D", rod.D)):
                    name = names[key][j] if scene.several else names[key]
                    if not f[name].shape[0]:
                        continue
                    a, b = np.asarray(f[name][0], np.float64), np.asarray(mine, np.float64)
                    if a.shape != b.shape or not np.allclose(
                        a, b, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max())
                    ):
                        err = np.abs(a - b).max() if a.shape == b.shape else np.inf
                        what = (
                            f"initial {key} of rod {j} (the file's frame 0 against scene.rods[{j}])"
                            if scene.several
                            else f"initial rod.{key} (the file's frame 0 against scene.rod)"
                        )
                        diffs.append(f"{what}: max difference {err:.3g}")
    if diffs:
        raise ResumeError(
            f"{where}: {path} was written by another scene or run, so it cannot be continued exactly: "
            + "; ".join(diffs)
            + "."
        )
    restart = read_restart(path, where)
    t_last, t1 = restart[4], float(run["run.t1"])
    if t1 < t_last * (1 - 1e-12):
        raise ResumeError(
            f"{where}: t1 = {t1:g} is before the last frame of {path} (t = {t_last:g}); give t1 ≥ {t_last:g}."
        )
    return restart


def truncate(path, frames: int):
    """Rewrite the file with its first `frames` frames (before resuming a killed run).

    A process killed while writing in SWMR mode leaves the file marked as open for writing, so it can be
    read but not reopened for writing; the file is therefore copied (every attribute, group and
    dataset, the frame datasets cut to `frames`) to a temporary file that then replaces it atomically."""
    import os

    path = Path(path)
    tmp = path.with_name(path.name + ".resume-tmp")
    with h5py.File(path, "r", libver="latest", swmr=True) as src, h5py.File(tmp, "w", libver="latest") as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v
        frame_names = set(_frame_names(src))

        def copy(name, obj):
            if isinstance(obj, h5py.Group):  # a rod's group (`/rods/<j>`) and its attributes
                g = dst.require_group(name)
                for k, v in obj.attrs.items():
                    g.attrs[k] = v
                return
            if not isinstance(obj, h5py.Dataset):
                return
            if name == "complete_frames":
                dst.create_dataset(name, data=np.array([frames], np.int64))
                return
            if name == "state/frames":  # a restart state of a later frame than those kept is dropped
                fr = obj[...]
                dst.create_dataset(name, data=np.where(fr <= frames, fr, 0))
                return
            data = obj[:frames] if name in frame_names else obj[...]
            resizable = obj.maxshape[0] is None
            dst.create_dataset(
                name,
                data=data,
                maxshape=(None,) + obj.shape[1:] if resizable else None,
                chunks=obj.chunks if resizable else None,
                fillvalue=obj.fillvalue if resizable else None,
            )

        src.visititems(copy)
    os.replace(tmp, path)


def load(path) -> Trajectory:
    """The `Trajectory` saved in an HDF5 file by `simulate` (every complete frame; also a file left by a
    killed run). `u` is the newest restart velocity of an NS run, or `None`. A file of several rods
    (`/rods/<j>`) gives a several-rod trajectory: `X`, `D`, `ds`, `closed` tuples, one entry per rod.

    **Raises:** `FileNotFoundError`; `FileFormatError` for a file that is not HDF5, was not written by
    `jaxrod.simulate`, or holds no complete frame. A damaged file (frames not completely written) gives
    its complete frames before the first damaged one, with a `DamagedFileWarning`: never frames of
    zeros."""
    with _open(path, "load") as f:
        T = _good_frames(f, path, "load")
        names = _frame_datasets(f)
        fields = {
            k: _read(f, name, slice(0, T)) if all(n in f for n in _flat(name)) else np.zeros(T)
            for k, name in names.items()
        }
        if _several(f):
            groups = [f[f"rods/{j}"].attrs for j in range(len(names["X"]))]
            ds = tuple(np.asarray(g["ds"]) for g in groups)
            closed = tuple(bool(g["closed"]) for g in groups)
        else:
            ds, closed = np.asarray(f.attrs["rod.ds"]), bool(f.attrs["rod.closed"])
        return Trajectory(**fields, ds=ds, u=_restart(f)[1], closed=closed)


def velocity(path, i: int = -1) -> np.ndarray:
    """Fluid snapshot `i` of `/fluid/u` in jaxrod's `(3, n, n, n)` layout (u[c, i, j, k] at x_i, y_j, z_k)."""
    with _open(path, "velocity") as f:
        if "fluid/u" not in f:
            raise ValueError(
                f"velocity: {path} holds no velocity snapshots (simulate(..., save_fluid=True))."
            )
        Tu = f["fluid/u"].shape[0]
        i = _checks.integer("velocity", "i", i, -Tu, Tu - 1) if Tu else 0
        if not Tu:
            raise ValueError(f"velocity: {path} holds no velocity snapshot yet.")
        return np.swapaxes(f["fluid/u"][i], 1, 3)


def attributes(path) -> dict:
    """The root attributes of a file (scene and run parameters, versions, command line); for a file of
    several rods also those of each rod's group, as `rods/<j>/<name>` (`rods/0/ds`, …)."""
    show = lambda v: v.tolist() if isinstance(v, np.ndarray) else v
    with _open(path, "attributes", jaxrod_file=False) as f:
        out = {k: show(v) for k, v in f.attrs.items()}
        if _several(f) and "rods" in f:
            for j in f["rods"]:
                out.update({f"rods/{j}/{k}": show(v) for k, v in f[f"rods/{j}"].attrs.items()})
        return out


def datasets(path) -> dict:
    """`{name: (shape, dtype)}` of every dataset in a file."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = (obj.shape, str(obj.dtype))

    with _open(path, "datasets", jaxrod_file=False) as f:
        f.visititems(visit)
    return out


def command_line() -> str:
    """The current process's command line, for the `command` attribute."""
    return json.dumps(sys.argv)


def write_xdmf(path, xdmf_path=None) -> Path:
    """Write an XDMF sidecar next to the HDF5 file so that ParaView opens the rod as a polyline with the
    director fields D¹, D², D³ on its segments (one segment per triad), and the velocity snapshots on the
    grid. A file of several rods gives one temporal collection per rod (`rod 0`, `rod 1`, …), which
    ParaView shows together as blocks of one dataset. Returns the sidecar's path."""
    path = Path(path)
    xdmf_path = Path(xdmf_path) if xdmf_path else path.with_suffix(".xdmf")
    h5 = path.name
    with _open(path, "write_xdmf") as f:
        T = complete_frames(f)[0]
        names = _frame_datasets(f)
        if _several(f):
            rods = [
                (f"rod {j}", f"rod{j}_", "/" + x, "/" + d, bool(f[f"rods/{j}"].attrs["closed"]))
                for j, (x, d) in enumerate(zip(names["X"], names["D"]))
            ]
        else:
            rods = [("rod", "rod", "/rod/X", "/rod/D", bool(f.attrs["rod.closed"]))]
        rods = [(*r, f[r[2]].shape[1], f[r[3]].shape[1]) for r in rods]
        t = f["t"][:T]
        prec = 8 if f["t"].dtype == np.float64 else 4
        has_u = "fluid/u" in f
        Tu = f["fluid/u"].shape[0] if has_u else 0
        tu = f["fluid/t"][:Tu] if has_u else []
        n = f["fluid/u"].shape[-1] if has_u else 0
        L = float(f.attrs.get("fluid.length", 0.0))
    body = ""
    for collection, prefix, X, D, closed, Mx, M in rods:
        # Segment k joins the two centerline points around triad k.
        seg = [((k - 1) % Mx, k) for k in range(M)] if closed else [(k, k + 1) for k in range(M)]
        conn = " ".join(f"{a} {b}" for a, b in seg)
        frames = []
        for i in range(T):
            geometry = _hyperslab(h5, X, (T, Mx, 3), (i, 0, 0), (1, Mx, 3), prec)
            director = lambda d: _hyperslab(h5, D, (T, M, 3, 3), (i, 0, d, 0), (1, M, 1, 3), prec)
            dirs = "".join(
                f'<Attribute Name="D{d + 1}" AttributeType="Vector" Center="Cell">'
                f'<DataItem ItemType="Function" Function="$0" Dimensions="{M} 3">'
                f"{director(d)}</DataItem></Attribute>"
                for d in range(3)
            )
            frames.append(
                f'<Grid Name="{prefix}{i}" GridType="Uniform"><Time Value="{t[i]:.9g}"/>'
                f'<Topology TopologyType="Polyline" NodesPerElement="2" NumberOfElements="{M}">'
                f'<DataItem Dimensions="{M} 2" NumberType="Int" Format="XML">{conn}</DataItem></Topology>'
                f'<Geometry GeometryType="XYZ">{geometry}</Geometry>{dirs}</Grid>'
            )
        head = f'<Grid Name="{collection}" GridType="Collection" CollectionType="Temporal">'
        body += f"{head}{''.join(frames)}</Grid>"
    fluid = []
    for i in range(Tu):
        comps = "".join(
            _hyperslab(h5, "/fluid/u", (Tu, 3, n, n, n), (i, c, 0, 0, 0), (1, 1, n, n, n), prec)
            for c in range(3)
        )
        h = L / n
        fluid.append(
            f'<Grid Name="u{i}" GridType="Uniform"><Time Value="{tu[i]:.9g}"/>'
            f'<Topology TopologyType="3DCoRectMesh" Dimensions="{n} {n} {n}"/>'
            f'<Geometry GeometryType="ORIGIN_DXDYDZ"><DataItem Dimensions="3" Format="XML">0 0 0</DataItem>'
            f'<DataItem Dimensions="3" Format="XML">{h} {h} {h}</DataItem></Geometry>'
            f'<Attribute Name="u" AttributeType="Vector" Center="Node">'
            f'<DataItem ItemType="Function" Function="JOIN($0, $1, $2)" Dimensions="{n} {n} {n} 3">'
            f"{comps}</DataItem></Attribute></Grid>"
        )
    if fluid:
        body += f'<Grid Name="fluid" GridType="Collection" CollectionType="Temporal">{"".join(fluid)}</Grid>'
    xdmf_path.write_text(
        '<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
        f'<Xdmf Version="3.0"><Domain>{body}</Domain></Xdmf>\n'
    )
    return xdmf_path


def _hyperslab(h5, name, full, start, count, prec) -> str:
    """An XDMF HyperSlab DataItem: the block `start` + `count` (stride 1) of dataset `name` shaped `full`;
    its own dimensions are `count` without the leading singleton (frame and component) axes."""
    dims = list(count)
    while len(dims) > 1 and dims[0] == 1:
        dims.pop(0)
    d = " ".join(map(str, dims))
    sel = " ".join(map(str, start)) + " " + " ".join("1" for _ in full) + " " + " ".join(map(str, count))
    return (
        f'<DataItem ItemType="HyperSlab" Dimensions="{d}" Type="HyperSlab">'
        f'<DataItem Dimensions="3 {len(full)}" Format="XML">{sel}</DataItem>'
        f'<DataItem Dimensions="{" ".join(map(str, full))}" NumberType="Float" Precision="{prec}" '
        f'Format="HDF">{h5}:{name}</DataItem></DataItem>'
    )


def save_ensemble(path, trajectory: Trajectory, values: dict, attrs: dict | None = None) -> Path:
    """Write an ensemble (a `Trajectory` with a leading batch axis, from `jaxrod.ensemble`) to HDF5:
    `/t` (B, T), `/step` (B, T), `/rod/X` (B, T, Mx, 3), `/rod/D` (B, T, M, 3, 3), `/energy` (B, T), and
    `/batch/<name>` (B, ...) for each entry of `values` (the parameters that differ between members, or
    results per member such as growth rates). `attrs` become root attributes."""
    path = _path(path, "save_ensemble")
    _checks.instance("save_ensemble", "trajectory", trajectory, Trajectory, "jaxrod.Trajectory")
    _checks.instance("save_ensemble", "values", values, dict, "dict of per-member arrays")
    attrs = check_attrs(attrs, "save_ensemble")
    if trajectory.several:
        raise ValueError(
            f"save_ensemble: trajectory holds {trajectory.n_rods} rods; an ensemble file holds one rod's "
            "frames (save each rod's part, trajectory.part(j), to its own file)."
        )
    if path.is_dir():
        raise IsADirectoryError(f"save_ensemble: path = {path} is a directory; give a file name.")
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f["t"], f["step"] = np.asarray(trajectory.t), np.asarray(trajectory.step)
        f["rod/X"], f["rod/D"] = np.asarray(trajectory.X), np.asarray(trajectory.D)
        f["energy"] = np.asarray(trajectory.energy)
        f["fluid/kinetic_energy"] = np.asarray(trajectory.kinetic_energy)
        for name, v in values.items():
            f[f"batch/{name}"] = np.asarray(v)
        f.attrs["rod.closed"] = bool(trajectory.closed)
        f.attrs["rod.ds"] = np.asarray(trajectory.ds)
        f.attrs["jaxrod.version"] = _version()
        for k, v in (attrs or {}).items():
            f.attrs[k] = v
    return path


def load_ensemble(path) -> tuple[Trajectory, dict]:
    """`(trajectory, values)` of a file written by `save_ensemble`."""
    with _open(path, "load_ensemble", jaxrod_file=False) as f:
        if not all(k in f for k in ("t", "rod/X", "rod/D", "energy")) or "rod.ds" not in f.attrs:
            raise FileFormatError(f"load_ensemble: {path} is not a file written by jaxrod.io.save_ensemble.")
        tr = Trajectory(
            t=f["t"][:],
            X=f["rod/X"][:],
            D=f["rod/D"][:],
            energy=f["energy"][:],
            kinetic_energy=f["fluid/kinetic_energy"][:],
            step=f["step"][:],
            ds=np.asarray(f.attrs["rod.ds"]),
            closed=bool(f.attrs["rod.closed"]),
        )
        values = {k: f[f"batch/{k}"][:] for k in f["batch"]} if "batch" in f else {}
    return tr, values
