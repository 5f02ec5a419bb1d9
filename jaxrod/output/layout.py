"""The layout of `simulate`'s HDF5 files, shared by the writer and the readers (`jaxrod.io` describes it):
the errors about a file, opening and recognizing a file, the frame datasets, and the count of complete
frames.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .. import _checks


class FileFormatError(ValueError):
    """A file that `jaxrod` cannot read as its own output: not HDF5, not written by `jaxrod.simulate`,
    or damaged so that not even one complete frame can be read. The message names the file."""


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
    """Whether an open file has the layout of `simulate`'s files: one rod or several (`jaxrod.io`)."""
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


# The fields of a saved frame (`simulate`'s chunks, `Trajectory`) and their datasets (for `X` and `D`
# one per rod: those of a one-rod file).
FRAMES = {
    "t": "t",
    "step": "step",
    "X": "rod/X",
    "D": "rod/D",
    "energy": "energy",
    "kinetic_energy": "fluid/kinetic_energy",
}


# The fields of a frame that hold one entry per rod.
PER_ROD = ("X", "D")


def rod_groups(several: bool, n: int) -> tuple[str, ...]:
    """The group of each rod's frame datasets: `("rod",)` in a one-rod file, `rods/<j>` for each of the
    `n` rods of a file of several (`several`: a scene of a tuple of rods, even of one). The one place
    that tells the two layouts apart, with `_several` for an open file."""
    return tuple(f"rods/{j}" for j in range(n)) if several else ("rod",)


def _rod_groups(f) -> tuple[str, ...]:
    """`rod_groups` of an open file."""
    return rod_groups(_several(f), int(f.attrs.get("scene.rods", 1)))


def _rod_layouts(f) -> tuple[tuple, tuple]:
    """`(ds, closed)` of an open file, tuples with one entry per rod: the root attributes `rod.ds`,
    `rod.closed` of a one-rod file, the attributes `ds`, `closed` of each group `/rods/<j>` of a file
    of several."""
    if _several(f):
        groups = [f[g].attrs for g in _rod_groups(f)]
        return tuple(np.asarray(g["ds"]) for g in groups), tuple(bool(g["closed"]) for g in groups)
    return (np.asarray(f.attrs["rod.ds"]),), (bool(f.attrs["rod.closed"]),)


def _frame_datasets(f) -> dict:
    """The dataset names of each field of a saved frame in an open file, as tuples: one name for `t`,
    `step`, `energy` and `kinetic_energy`, one per rod for `X` and `D` (`rod/X` in a one-rod file,
    `rods/<j>/X` in a file of several)."""
    groups = _rod_groups(f)
    names = {k: (v,) for k, v in FRAMES.items()}
    return {**names, **{k: tuple(f"{g}/{k}" for g in groups) for k in PER_ROD}}


def _frame_names(f) -> list[str]:
    """Every frame dataset (leading frame axis) that the file has."""
    return [name for names in _frame_datasets(f).values() for name in names if name in f]


def _version() -> str:
    from .. import __version__

    return __version__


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


def _read(f, names: tuple, index) -> tuple:
    """`f[name][index]` of each dataset name of a tuple (`_frame_datasets`), as a tuple."""
    return tuple(f[name][index] for name in names)
