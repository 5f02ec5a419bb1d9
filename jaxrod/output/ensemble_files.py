"""The HDF5 files of ensembles (`jaxrod.io`): a `Trajectory` with a leading batch axis and its per-member
values."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .. import _checks
from .layout import FileFormatError, _open, _version
from .trajectory import Trajectory
from .writer import check_attrs, check_output


def save_ensemble(
    path, trajectory: Trajectory, values: dict, attrs: dict | None = None, *, overwrite: bool = False
) -> Path:
    """Write an ensemble (a `Trajectory` with a leading batch axis, from `jaxrod.ensemble`) to HDF5:
    `/t` (B, T), `/step` (B, T), `/rod/X` (B, T, Mx, 3), `/rod/D` (B, T, M, 3, 3), `/energy` (B, T), and
    `/batch/<name>` (B, ...) for each entry of `values` (the parameters that differ between members, or
    results per member such as growth rates). `attrs` become root attributes (not jaxrod's own names,
    as for `simulate`).

    An existing file is replaced only with `overwrite=True`. Everything is checked before the file is
    touched. **Raises:** `FileExistsError` for an existing file without `overwrite=True`;
    `ValueError` for a path not ending in .h5 or .hdf5, a trajectory of one run or of several rods, or
    values without one entry per member; `IsADirectoryError`, `FileNotFoundError`,
    `NotADirectoryError` for a path that is a folder or whose folder does not exist or is a file."""
    where = "save_ensemble"
    _checks.instance(where, "trajectory", trajectory, Trajectory, "jaxrod.Trajectory")
    _checks.instance(where, "values", values, dict, "dict of per-member arrays")
    attrs = check_attrs(attrs, where)
    if trajectory.several:
        raise ValueError(
            f"save_ensemble: trajectory holds {trajectory.n_rods} rods; an ensemble file holds one rod's "
            "frames (save each rod's part, trajectory.part(j), to its own file)."
        )
    if np.ndim(trajectory.t) != 2:
        raise ValueError(
            f"save_ensemble: trajectory must be an ensemble's (jaxrod.ensemble: t of shape (B, T)); got t of "
            f"shape {np.shape(trajectory.t)}, one run's frames (simulate(..., out=path) writes those)."
        )
    B = int(np.shape(trajectory.t)[0])
    values = {k: _member_values(k, v, B) for k, v in values.items()}
    path = check_output(path, overwrite, where, "path", resumable=False)
    with h5py.File(path, "w") as f:
        f["t"], f["step"] = np.asarray(trajectory.t), np.asarray(trajectory.step)
        f["rod/X"], f["rod/D"] = np.asarray(trajectory.X), np.asarray(trajectory.D)
        f["energy"] = np.asarray(trajectory.energy)
        f["fluid/kinetic_energy"] = np.asarray(trajectory.kinetic_energy)
        for name, v in values.items():
            f[f"batch/{name}"] = v
        f.attrs["rod.closed"] = bool(trajectory.closed)
        f.attrs["rod.ds"] = np.asarray(trajectory.ds)
        f.attrs["jaxrod.version"] = _version()
        for k, v in attrs.items():
            f.attrs[k] = v
    return path


def _member_values(name, v, B: int) -> np.ndarray:
    """`values[name]` of `save_ensemble` as a numeric array with one entry per member (leading size B)."""
    where = "save_ensemble"
    if not isinstance(name, str) or not name or "/" in name:
        raise ValueError(
            f"{where}: values keys must be non-empty names without '/' (each is the dataset /batch/<name>); "
            f"got {_checks.show(name)}."
        )
    try:
        a = np.asarray(v)
    except Exception:
        a = np.asarray(None)
    if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype.kind == "b"):
        raise TypeError(
            f"{where}: values[{name!r}] must be a numeric array with one entry per member; got "
            f"{type(v).__name__} {_checks.show(v)}."
        )
    if a.ndim == 0 or a.shape[0] != B:
        raise ValueError(
            f"{where}: values[{name!r}] must have one entry per member, a leading size of {B} (the "
            f"trajectory's batch); got shape {a.shape}."
        )
    return a


def load_ensemble(path) -> tuple[Trajectory, dict]:
    """`(trajectory, values)` of a file written by `save_ensemble`.

    **Raises:** `FileNotFoundError`, `IsADirectoryError`; `FileFormatError` for a file that is not HDF5
    or not written by `save_ensemble` (a file of `simulate` is named as such: read it with
    `jaxrod.load`)."""
    with _open(path, "load_ensemble", kind="ensemble") as f:
        B, T = f["t"].shape
        for name in ("step", "rod/X", "rod/D", "energy"):
            if name not in f or f[name].shape[:2] != (B, T):
                got = f"shape {f[name].shape}" if name in f else "no such dataset"
                raise FileFormatError(
                    f"load_ensemble: {path} is damaged: /{name} must have leading shape {(B, T)}, as /t; got "
                    f"{got}."
                )
        ke = f["fluid/kinetic_energy"][:] if "fluid/kinetic_energy" in f else np.zeros((B, T))
        tr = Trajectory(
            t=f["t"][:],
            X=f["rod/X"][:],
            D=f["rod/D"][:],
            energy=f["energy"][:],
            kinetic_energy=ke,
            step=f["step"][:],
            ds=np.asarray(f.attrs["rod.ds"]),
            closed=bool(f.attrs.get("rod.closed", True)),
        )
        values = {k: f[f"batch/{k}"][:] for k in f["batch"]} if "batch" in f else {}
    return tr, values
