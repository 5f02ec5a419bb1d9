"""The XDMF sidecar of an HDF5 file (`jaxrod.io`), with which ParaView shows the rods and the fluid."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .layout import _frame_datasets, _open, _path, _rod_layouts, _several, _xdmf_data, complete_frames


def write_xdmf(path, xdmf_path=None) -> Path:
    """Write an XDMF sidecar next to the HDF5 file so that ParaView opens the rod as a polyline with the
    director fields D¹, D², D³ on its segments (one segment per triad), and the velocity snapshots on the
    grid. A file of several rods gives one temporal collection per rod (`rod 0`, `rod 1`, …), which
    ParaView shows together as blocks of one dataset. Returns the sidecar's path.

    `xdmf_path` (default: `path` with the suffix .xdmf) must end in .xdmf or .xmf. An existing XDMF
    file there is replaced (it holds no data, only references into the HDF5 file, and is written anew
    from it); any other existing file is refused (`FileExistsError`), and so is the HDF5 file itself.
    **Raises:** the errors of `jaxrod.load` for `path` (`FileFormatError` for a file that is not one
    of `simulate`'s); `ValueError`, `FileExistsError`, `IsADirectoryError`, `FileNotFoundError` for
    `xdmf_path`."""
    where = "write_xdmf"
    path = _path(path, f"{where}: path")
    xdmf_path = (
        _path(xdmf_path, f"{where}: xdmf_path") if xdmf_path is not None else path.with_suffix(".xdmf")
    )
    h5 = path.name
    with _open(path, where) as f:
        _check_sidecar(path, xdmf_path)
        T = complete_frames(f)[0]
        names = _frame_datasets(f)
        # The collection and grid names of rod j: "rod" of a one-rod file, "rod j" of a file of several.
        label = (lambda j: (f"rod {j}", f"rod{j}_")) if _several(f) else (lambda j: ("rod", "rod"))
        rods = [
            (*label(j), "/" + x, "/" + d, closed)
            for j, (x, d, closed) in enumerate(zip(names["X"], names["D"], _rod_layouts(f)[1]))
        ]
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


def _check_sidecar(path: Path, xdmf_path: Path):
    """The checks of `write_xdmf`'s `xdmf_path` against the data file `path` (see `write_xdmf`)."""
    where = "write_xdmf"
    if xdmf_path.suffix.lower() not in (".xdmf", ".xmf"):
        got = f"the suffix {xdmf_path.suffix!r}" if xdmf_path.suffix else "no suffix"
        raise ValueError(f"{where}: xdmf_path = {xdmf_path} must end in .xdmf or .xmf; got {got}.")
    if xdmf_path.is_dir():
        raise IsADirectoryError(f"{where}: xdmf_path = {xdmf_path} is a directory; give a file name.")
    if not xdmf_path.parent.is_dir():
        raise FileNotFoundError(
            f"{where}: the folder of xdmf_path = {xdmf_path} does not exist: {xdmf_path.parent}"
        )
    if xdmf_path.exists() and (xdmf_path.samefile(path) or _xdmf_data(xdmf_path) is None):
        raise FileExistsError(
            f"{where}: xdmf_path = {xdmf_path} exists and is not an XDMF file (only an XDMF sidecar is "
            "replaced); give another path."
        )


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
