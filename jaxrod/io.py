"""HDF5 output of simulations (the only module that imports h5py), with an XDMF sidecar for ParaView.

**Layout** (T frames, T_f fluid snapshots):

| path | shape | |
|---|---|---|
| `/t`, `/step` | (T,) | time and step index of each frame |
| `/rod/X` | (T, Mx, 3) | centerline points |
| `/rod/D` | (T, M, 3, 3) | triads, `D[t, k, i]` = Dⁱ⁺¹ |
| `/energy` | (T,) | elastic energy (eq. 70) |
| `/fluid/kinetic_energy` | (T,) | NS only |
| `/fluid/u`, `/fluid/t` | (T_f, 3, n, n, n), (T_f,) | optional velocity snapshots (NS); axes x-fastest |
| `/state/u`, `/state/frames` | (2, 3, n, n, n), (2,) | NS restart state, double-buffered |

`/fluid/u[t, c, k, j, i]` is component c at (x_i, y_j, z_k): the grid axes are stored reversed, the
order in which XDMF/VTK read a grid (x fastest), so ParaView shows the fluid in the rod's frame;
`velocity(path, i)` returns snapshot i in jaxrod's `(3, n, n, n)` layout.

Attributes of `/`: every scene parameter (`scene.*`), the run parameters (`run.*`), the jaxrod and JAX
versions, the dtype, and the command line when run from the CLI.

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

from .scene import Dry, NavierStokes, Scene, Stokes
from .trajectory import Trajectory


def scene_attrs(scene: Scene) -> dict:
    """The scene's parameters as a flat dict of HDF5 attributes."""
    fl, rod, m = scene.fluid, scene.rod, scene.moduli
    a = {
        "scene.kind": scene.kind,
        "scene.couples": scene.couples,
        "rod.closed": rod.closed,
        "rod.M": rod.n_triads,
        "rod.ds": float(rod.ds),
        "moduli.a": np.asarray(m.a, np.float64),
        "moduli.b": np.asarray(m.b, np.float64),
        "moduli.kappa": np.asarray(m.kappa, np.float64),
        "dtype": str(rod.X.dtype),
        "jaxrod.version": _version(),
        "jax.version": jax.__version__,
    }
    if isinstance(fl, (Stokes, NavierStokes)):
        a.update(
            {
                "fluid.n": fl.grid.n,
                "fluid.length": fl.grid.length,
                "fluid.mu": float(fl.mu),
                "fluid.delta.width": fl.delta.width,
                "fluid.delta.kind": fl.delta.kind,
            }
        )
    if isinstance(fl, NavierStokes):
        a.update({"fluid.rho": float(fl.rho), "fluid.advect": fl.advect})
    if isinstance(fl, Dry):
        a.update({"fluid.drag": float(fl.drag), "fluid.rotational_drag": float(fl.rotational_drag)})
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


def _version() -> str:
    from . import __version__

    return __version__


class Writer:
    """Streaming HDF5 writer of `simulate` (see the module docstring). Use as a context manager."""

    def __init__(self, path, scene: Scene, attrs: dict | None = None, *, fluid_snapshots=False, resume=False):
        self.path = Path(path)
        self.ns = isinstance(scene.fluid, NavierStokes)
        rod = scene.rod
        dt = rod.X.dtype
        if resume:
            self.f = h5py.File(self.path, "r+", libver="latest")
            self.f.swmr_mode = True
            return
        self.f = f = h5py.File(self.path, "w", libver="latest")
        Mx, M = rod.X.shape[0], rod.n_triads
        mk = lambda name, shape, dtype=dt: f.create_dataset(
            name,
            shape=(0,) + shape,
            maxshape=(None,) + shape,
            dtype=dtype,
            chunks=(max(1, 4096 // max(1, int(np.prod(shape)))),) + shape,
        )
        mk("t", ())
        mk("step", (), np.int64)
        mk("rod/X", (Mx, 3))
        mk("rod/D", (M, 3, 3))
        mk("energy", ())
        if self.ns:
            mk("fluid/kinetic_energy", ())
        n = scene.fluid.grid.n if isinstance(scene.fluid, (Stokes, NavierStokes)) else 0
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
        for key in list(FRAMES)[1:] + ["t"]:
            if FRAMES[key] not in self.f:  # kinetic energy: NS only
                continue
            ds = self.f[FRAMES[key]]
            ds.resize(T0 + T, axis=0)
            ds[T0:] = np.asarray(chunk[key])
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
    return min(int(f[name].shape[0]) for name in FRAMES.values() if name in f)


def _restart(f):
    """`(frames, u)` of the newest complete NS restart state (`(0, None)` if there is none)."""
    if "state/frames" not in f:
        return 0, None
    fr = f["state/frames"][...]
    slot = int(np.argmax(fr))
    return (int(fr[slot]), f["state/u"][slot]) if fr[slot] > 0 else (0, None)


def read_restart(path):
    """`(frames, X, D, step, t, u)`: the last complete frame of a file for `simulate(resume=...)`. For NS
    the frame is the one of the newest complete restart state, and `u` its velocity."""
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        T = _frame_count(f)
        u = None
        if "state/frames" in f:
            frames, u = _restart(f)
            if u is None:
                raise ValueError(f"resume: {path} holds no complete restart state yet.")
            T = min(T, frames)
        if T == 0:
            raise ValueError(f"resume: {path} holds no complete frame.")
        i = T - 1
        return T, f["rod/X"][i], f["rod/D"][i], int(f["step"][i]), float(f["t"][i]), u


def truncate(path, frames: int):
    """Rewrite the file with its first `frames` frames (before resuming a killed run).

    A process killed while writing in SWMR mode leaves the file marked as open for writing, so it can be
    read but not reopened for writing; the file is therefore copied (every attribute and dataset, the
    frame datasets cut to `frames`) to a temporary file that then replaces it atomically."""
    import os

    path = Path(path)
    tmp = path.with_name(path.name + ".resume-tmp")
    with h5py.File(path, "r", libver="latest", swmr=True) as src, h5py.File(tmp, "w", libver="latest") as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v

        def copy(name, obj):
            if not isinstance(obj, h5py.Dataset):
                return
            data = obj[:frames] if name in FRAMES.values() else obj[...]
            resizable = obj.maxshape[0] is None
            dst.create_dataset(
                name,
                data=data,
                maxshape=(None,) + obj.shape[1:] if resizable else None,
                chunks=obj.chunks if resizable else None,
            )

        src.visititems(copy)
    os.replace(tmp, path)


def load(path) -> Trajectory:
    """The `Trajectory` saved in an HDF5 file by `simulate` (every complete frame; also a file left by a
    killed run). `u` is the newest restart velocity of an NS run, or `None`."""
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        T = _frame_count(f)
        fields = {k: f[name][:T] if name in f else np.zeros(T) for k, name in FRAMES.items()}
        return Trajectory(
            **fields, ds=np.asarray(f.attrs["rod.ds"]), u=_restart(f)[1], closed=bool(f.attrs["rod.closed"])
        )


def velocity(path, i: int = -1) -> np.ndarray:
    """Fluid snapshot `i` of `/fluid/u` in jaxrod's `(3, n, n, n)` layout (u[c, i, j, k] at x_i, y_j, z_k)."""
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        return np.swapaxes(f["fluid/u"][i], 1, 3)


def attributes(path) -> dict:
    """The root attributes of a file (scene and run parameters, versions, command line)."""
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()}


def datasets(path) -> dict:
    """`{name: (shape, dtype)}` of every dataset in a file."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = (obj.shape, str(obj.dtype))

    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        f.visititems(visit)
    return out


def command_line() -> str:
    """The current process's command line, for the `command` attribute."""
    return json.dumps(sys.argv)


def write_xdmf(path, xdmf_path=None) -> Path:
    """Write an XDMF sidecar next to the HDF5 file so that ParaView opens the rod as a polyline with the
    director fields D¹, D², D³ on its segments (one segment per triad), and the velocity snapshots on the
    grid. Returns the sidecar's path."""
    path = Path(path)
    xdmf_path = Path(xdmf_path) if xdmf_path else path.with_suffix(".xdmf")
    h5 = path.name
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        T = _frame_count(f)
        _, Mx, _ = f["rod/X"].shape
        M = f["rod/D"].shape[1]
        closed = bool(f.attrs["rod.closed"])
        t = f["t"][:T]
        prec = 8 if f["rod/X"].dtype == np.float64 else 4
        has_u = "fluid/u" in f
        Tu = f["fluid/u"].shape[0] if has_u else 0
        tu = f["fluid/t"][:Tu] if has_u else []
        n = f["fluid/u"].shape[-1] if has_u else 0
        L = float(f.attrs.get("fluid.length", 0.0))
    # Segment k joins the two centerline points around triad k.
    seg = [((k - 1) % Mx, k) for k in range(M)] if closed else [(k, k + 1) for k in range(M)]
    conn = " ".join(f"{a} {b}" for a, b in seg)
    frames = []
    for i in range(T):
        geometry = _hyperslab(h5, "/rod/X", (T, Mx, 3), (i, 0, 0), (1, Mx, 3), prec)
        director = lambda d: _hyperslab(h5, "/rod/D", (T, M, 3, 3), (i, 0, d, 0), (1, M, 1, 3), prec)
        dirs = "".join(
            f'<Attribute Name="D{d + 1}" AttributeType="Vector" Center="Cell">'
            f'<DataItem ItemType="Function" Function="$0" Dimensions="{M} 3">'
            f"{director(d)}</DataItem></Attribute>"
            for d in range(3)
        )
        frames.append(
            f'<Grid Name="rod{i}" GridType="Uniform"><Time Value="{t[i]:.9g}"/>'
            f'<Topology TopologyType="Polyline" NodesPerElement="2" NumberOfElements="{M}">'
            f'<DataItem Dimensions="{M} 2" NumberType="Int" Format="XML">{conn}</DataItem></Topology>'
            f'<Geometry GeometryType="XYZ">{geometry}</Geometry>{dirs}</Grid>'
        )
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
    body = f'<Grid Name="rod" GridType="Collection" CollectionType="Temporal">{"".join(frames)}</Grid>'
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
    path = Path(path)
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
    with h5py.File(path, "r") as f:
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
