"""The HDF5 files of ensembles (`jaxrod.io`): a `Trajectory` with a leading batch axis and its per-member
values."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .. import _checks
from .layout import FileFormatError, _open, _path, _version
from .trajectory import Trajectory
from .writer import check_attrs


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
