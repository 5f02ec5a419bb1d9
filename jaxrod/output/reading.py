"""Reading `simulate`'s HDF5 files (`jaxrod.io`): the saved `Trajectory`, the fluid snapshots, and the
attributes and datasets of any HDF5 file.
"""

from __future__ import annotations

import h5py
import numpy as np

from .. import _checks
from .layout import PER_ROD, _frame_datasets, _good_frames, _open, _read, _restart, _rod_layouts, _several
from .trajectory import Trajectory, of_rods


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
        frames = {}
        for k, names in _frame_datasets(f).items():
            v = _read(f, names, slice(0, T)) if all(n in f for n in names) else (np.zeros(T),)
            frames[k] = v if k in PER_ROD else v[0]
        return of_rods(frames, *_rod_layouts(f), _several(f), _restart(f)[1])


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
    several rods also those of each rod's group, as `rods/<j>/<name>` (`rods/0/ds`, …). Any HDF5 file.

    The values are plain Python objects (`plain`): a number is an `int`, `float`, `complex` or `bool`,
    a string a `str`, and an array a list (nested for more than one axis) of them, whatever its size:
    `moduli.a` is `[a1, a2, a3]` and the `points` of a one-point `Tether` `[k]`, never NumPy scalars
    or arrays."""
    with _open(path, "attributes", kind=None) as f:
        out = {k: plain(v) for k, v in f.attrs.items()}
        if _several(f) and "rods" in f:
            for j in f["rods"]:
                out.update({f"rods/{j}/{k}": plain(v) for k, v in f[f"rods/{j}"].attrs.items()})
        return out


def plain(v):
    """An HDF5 attribute as a plain Python object: NumPy scalars as `int`, `float`, `complex`, `bool`;
    bytes as `str`; arrays as (nested) lists of those; an empty attribute as `None`."""
    if isinstance(v, h5py.Empty):
        return None
    if isinstance(v, np.ndarray):
        return [plain(x) for x in v] if v.ndim else plain(v[()])
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    return v


def datasets(path) -> dict:
    """`{name: (shape, dtype)}` of every dataset in a file."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = (obj.shape, str(obj.dtype))

    with _open(path, "datasets", kind=None) as f:
        f.visititems(visit)
    return out
