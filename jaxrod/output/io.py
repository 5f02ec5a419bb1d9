"""HDF5 output of simulations, with an XDMF sidecar for ParaView.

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
| `/rng/key` | (T, words) | thermal runs only: the random key after each frame (uint32 key data) |
| `/complete_frames` | (1,) | the number of frames completely written |

`/fluid/u[t, c, k, j, i]` is component c at (x_i, y_j, z_k): the grid axes are stored reversed, the
order in which XDMF/VTK read a grid (x fastest), so ParaView shows the fluid in the rod's frame;
`velocity(path, i)` returns snapshot i in jaxrod's `(3, n, n, n)` layout.

Attributes of `/`: every scene parameter (`scene.*`, the rod's `rod.closed`, `rod.M`, `rod.ds`, its
`moduli.a`, `moduli.b`, `moduli.kappa`, the fluid's `fluid.*`), the run parameters (`run.*`), the
jaxrod and JAX versions, the dtype, and the command line when run from the CLI. A thermal run (kT > 0)
adds its random key: `rng.impl` (`jax.random.key_impl`, e.g. `"threefry2x32"`) and `rng.initial` (the
initial key's data, uint32 `(words,)`); a deterministic run's file has neither, nor `/rng/key`.

**Random keys.** Frame i's row of `/rng/key` is the key after frame i's last step (frame 0: the initial
key), so `jax.random.wrap_key_data(f["rng/key"][i], impl=f.attrs["rng.impl"])` (`saved_key(path, i)`)
continues the random stream from frame i: `simulate(..., resume=path)` restores it from the last complete
frame and reaches the uninterrupted run bit for bit. `load` reads the frames and not the keys.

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
the slot with the larger complete frame count and truncates frames written after it). A frame's
datasets are written before `/t` (a thermal run's random key last of them), so a frame counts as
complete only once all of them, its key included, are on disk.

**Overwriting, attributes, errors.** No file is replaced without `overwrite=True` (`simulate`'s `out`,
`save_ensemble`'s `path`: `FileExistsError`); an output path must end in .h5 or .hdf5 (`check_output`).
A user's `attrs` may not take jaxrod's own names (`check_attrs`: `dtype`, the versions, and the names in
`scene.`, `rod.`, `rods/`, `moduli.`, `fluid.`, `terms.`, `run.`, `rng.`). `attributes` returns plain Python
values (arrays as lists). Every reader names a file of another kind in one line (`FileFormatError`): an
ensemble file given to `load`, a run's file given to `load_ensemble`, an XDMF sidecar, an empty, foreign
or truncated file.

**Modules.** The names of this module come from the file modules of `jaxrod.output` (the only modules
that import h5py), one part of the files each:

| module | what |
|---|---|
| `layout` | the errors about a file, opening and recognizing it, the frame datasets, `complete_frames` |
| `writer` | the checks of the output path and the attributes, `scene_attrs`, `key_attrs`, `Writer` |
| `resume` | `check_resume`, `read_restart`, `resume_key`, `saved_key`, `truncate`, `ResumeError` |
| `reading` | `load`, `velocity`, `attributes`, `datasets` |
| `xdmf` | `write_xdmf` |
| `ensemble_files` | `save_ensemble`, `load_ensemble` |

**Tracked centerlines.** `load_observations` and `save_observations` read and write the plain CSV and
NPZ files of tracked centerline points (`jaxrod.Observations`; the layout: `jaxrod.inverse.tracks`).
They come from `jaxrod.inverse.tracks` on first use, which imports no h5py.
"""

from typing import TYPE_CHECKING

from .ensemble_files import load_ensemble, save_ensemble
from .layout import (
    FRAMES,
    DamagedFileWarning,
    FileFormatError,
    _path,  # noqa: F401  (`simulate` checks its `resume` path with it)
    complete_frames,
)
from .reading import attributes, datasets, load, velocity
from .resume import ResumeError, check_resume, read_restart, resume_key, saved_key, truncate
from .writer import (
    Writer,
    check_attrs,
    check_output,
    command_line,
    key_attrs,
    rod_attrs,
    scene_attrs,
    term_attrs,
)
from .xdmf import write_xdmf

if TYPE_CHECKING:  # the same names for type checkers and the API reference (griffe reads these)
    from ..inverse.tracks import load_observations as load_observations
    from ..inverse.tracks import save_observations as save_observations

# The names of `jaxrod.inverse.tracks`, imported on first use: `jaxrod.inverse`'s modules import
# `jaxrod.output`, so an import at the top here could close a cycle.
_TRACKS = ("load_observations", "save_observations")

__all__ = [
    "FRAMES",
    "DamagedFileWarning",
    "FileFormatError",
    "ResumeError",
    "Writer",
    "attributes",
    "check_attrs",
    "check_output",
    "check_resume",
    "command_line",
    "complete_frames",
    "datasets",
    "key_attrs",
    "load",
    "load_ensemble",
    "load_observations",
    "read_restart",
    "resume_key",
    "rod_attrs",
    "save_ensemble",
    "save_observations",
    "saved_key",
    "scene_attrs",
    "term_attrs",
    "truncate",
    "velocity",
    "write_xdmf",
]


def __getattr__(name: str):
    """`load_observations`, `save_observations` on first use (from `jaxrod.inverse.tracks`), kept in this
    module's namespace."""
    if name in _TRACKS:
        from ..inverse import tracks

        value = globals()[name] = getattr(tracks, name)
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_TRACKS})
