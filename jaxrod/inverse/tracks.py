"""Tracked centerlines in plain files: `load_observations` reads a CSV or NPZ file of tracked points as
`jaxrod.Observations`; `save_observations` writes one (or a simulated `Trajectory`'s centerlines) so
that loading it gives the same arrays back. Both are in `jaxrod.io`.

**CSV** (`.csv`): comma-separated, a header row naming the columns, then one row per tracked point.

| column | | |
|---|---|---|
| `t` | required | the frame's time on the lab clock; the rows of one frame share it |
| `point` | required | the point's integer index along the centerline, from the rod's first material point |
| `x`, `y` | required | the point's coordinates (lab frame; on the imaging plane without `z`) |
| `z` | optional | the third coordinate: 3-D points |
| `rod` | optional | an integer rod id, for several rods |

- Column names are read without case and surrounding spaces; columns of other names are ignored (the
  extra columns that tracking software writes: ids, intensities, ...), so a misspelt optional column
  (`zz`) is not read: 2-D data then load as a projection. A name given twice is refused.
- The times never decrease down the file: a frame's rows come together, frames in increasing order of
  t. Within a frame the rows may come in any order; the points of each rod are put in the order of
  `point`, which must run over 0, 1, …, n − 1, each once (n ≥ 2).
- Lines that start with `#` are comments and blank lines are skipped. Before the header, a comment
  `# project: ...`, `# frame: ...` or `# t0: ...` (what `save_observations` writes) gives the file's
  projection (`xy` or a JSON `[[..., ..., ...], [..., ..., ...]]`), frame and t0.
- Every cell of a read column must be a number: no empty cells, no NaN, no Inf.
- Without `z` the points are a projection on the imaging plane: `project` is the file's, else `"xy"`,
  unless the argument gives one (a `(2, 3)` matrix whose rows are the image axes in lab coordinates).
  With `z`, no projection may be given.
- With `rod`, the result holds a tuple of one `(T, Mo_j, d)` array per rod id, in increasing order of
  the ids (entry j for the j-th id; ids need not start at 0), and every frame must hold every rod.
  Without it, one array.

```text
# project: xy
t,point,x,y
0.0,0,1.0,0.0
0.0,1,0.5,0.866
...
0.1,0,0.99,0.01
```

**NPZ** (`.npz`, `numpy.savez`): arrays `t` `(T,)` and `X` `(T, Mo, 2 or 3)`, or `X0`, `X1`, … (one per
rod, no `X`); optionally `project` `(2, 3)` (2-D points; default the `"xy"` projection), and the 0-d
`frame` (a string) and `t0` (a number). Other arrays are ignored.

**Arguments of `load_observations` and the file's own values.** `project`, `frame` and `t0` left at
their defaults (`None`, `"box"`, `0.0`) take the file's values (`project`/`frame`/`t0` of an NPZ file,
the `# key: value` comments of a CSV file); given otherwise, they replace them.

**Point counts.** Each rod's frames must hold the same number of points, unless `match="arclength"`:
then every frame of every rod is resampled to `points` points (default: that rod's largest count)
evenly spaced in arclength along its recorded polyline (in the image plane for 2-D points), the first
at point 0 (as `jaxrod.observe` samples a simulated rod and `jaxrod.inverse.observations.resample`
interpolates: linearly within a segment); a closed rod (`closed`) includes the segment back from the
last point to the first.

**Exactness.** `save_observations` writes each number of a CSV file as Python's `repr` of the float64
(the shortest text that reads back to the same float), so a CSV round trip, like an NPZ one, gives the
identical arrays.

**Errors.** A missing file is a `FileNotFoundError`, a folder an `IsADirectoryError`; everything else
wrong with a file is a `ValueError` of one line that names the file and, in a CSV file, the line (lines
counted from 1, the header and comments included). All are one line, and subclasses of `OSError` or
`ValueError`, so that a command line can print them.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from pathlib import Path

import numpy as np

from .. import _checks
from ..output.trajectory import Trajectory
from .experiment import FRAMES, Observations, projection_matrix
from .observations import resample_host

FORMATS = (".csv", ".npz")
"""The suffixes `load_observations` and `save_observations` read and write."""

REQUIRED = ("t", "point", "x", "y")
"""The columns every CSV file of tracks names."""

OPTIONAL = ("z", "rod")
"""The columns a CSV file of tracks may name (3-D points; several rods)."""

MATCHES = (None, "points", "arclength")

_LOAD = "load_observations"
_SAVE = "save_observations"
_META = ("project", "frame", "t0")


class _File:
    """The messages about one file: `load_observations: path <path>[, line <n>]: <what>.`"""

    def __init__(self, path):
        self.path = path

    def error(self, what: str, line: int | None = None) -> ValueError:
        at = f", line {line}" if line is not None else ""
        return ValueError(f"{_LOAD}: path {self.path}{at}: {what}")


def _path(where: str, path) -> Path:
    """`path` as a `Path` with a suffix of `FORMATS`."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{where}: path must be a str or os.PathLike; got {_checks.show(path)}.")
    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise ValueError(
            f"{where}: path {p} must end in .csv or .npz (the formats of tracked centerlines); got "
            f"{p.suffix or 'no suffix'!r}."
        )
    return p


# ------------------------------------------------------------------------------------------------------
# Loading


def load_observations(
    path,
    *,
    project=None,
    frame: str = "box",
    t0: float = 0.0,
    match: str | None = None,
    points: int | None = None,
    rod: int | None = None,
    closed=False,
) -> Observations:
    """Tracked centerlines from a CSV or NPZ file (the layout: `jaxrod.inverse.tracks`' docstring, or
    the docs' "Fitting experimental data").

    **Arguments:**

    - `path`: a `.csv` or `.npz` file.
    - `project`: `None` (default: the file's projection; `"xy"` for 2-D points without one), `"xy"` or
      a `(2, 3)` matrix: the projection of 2-D points. 3-D points (a `z` column) take none.
    - `frame`: `"box"` or `"rigid"` (`jaxrod.Observations`); default the file's, else `"box"`.
    - `t0`: the lab time of the simulation's t = 0; default the file's, else 0.
    - `match`: `None` or `"points"`: the frames as recorded, each rod's of one point count;
      `"arclength"`: every frame resampled by arclength to `points` points.
    - `points`: with `match="arclength"`, the number of points per frame (≥ 2; default each rod's
      largest count).
    - `rod`: `None` (every rod of the file) or one rod id (a CSV `rod` value; the `j` of an NPZ `Xj`):
      that rod alone, as one array.
    - `closed`: whether the rods are closed (a bool, or one per rod): resampling by arclength then
      includes the segment from the last point back to the first.

    **Returns:** `jaxrod.Observations` (its `X` one array, or a tuple of one per rod id for a CSV file
    with a `rod` column or an NPZ file of `X0`, `X1`, …).

    **Raises:** `FileNotFoundError` for a missing file, `IsADirectoryError` for a folder; `ValueError` of
    one line naming the file (and the CSV line) for anything wrong in it: an unreadable file or one of
    another format, missing columns or arrays, empty, non-numeric, NaN or Inf cells, decreasing times,
    duplicate or missing point indices, frames of different point counts without `match="arclength"`, a
    projection given for 3-D points, arrays of the wrong shapes; `ValueError`/`TypeError` for bad
    arguments.
    """
    p = _path(_LOAD, path)
    if project is not None:
        projection_matrix(project, _LOAD)
    frame = _checks.choice(_LOAD, "frame", frame, FRAMES)
    t0 = _checks.real(_LOAD, "t0", t0)
    if not (match is None or isinstance(match, str)) or match not in MATCHES:
        raise ValueError(f"{_LOAD}: match must be None, 'points' or 'arclength'; got {_checks.show(match)}.")
    if points is not None:
        points = _checks.integer(_LOAD, "points", points, 2)
        if match != "arclength":
            raise ValueError(
                f"{_LOAD}: points (the count to resample to) needs match='arclength'; got "
                f"points={points} with match={match!r}."
            )
    if rod is not None:
        rod = _checks.integer(_LOAD, "rod", rod, 0)
    if not isinstance(closed, (bool, np.bool_, tuple, list)) or (
        isinstance(closed, (tuple, list)) and not all(isinstance(c, (bool, np.bool_)) for c in closed)
    ):
        raise TypeError(
            f"{_LOAD}: closed must be True or False, or a tuple of them (one per rod); got "
            f"{_checks.show(closed)}."
        )
    if not p.exists():
        raise FileNotFoundError(f"{_LOAD}: no such file at path {p}.")
    if p.is_dir():
        raise IsADirectoryError(f"{_LOAD}: path {p} is a directory, not a CSV or NPZ file.")
    if not p.is_file():
        raise ValueError(f"{_LOAD}: path {p} is not a regular file.")
    f = _File(p)
    read = _read_csv if p.suffix.lower() == ".csv" else _read_npz
    t, ids, X, dim, meta = read(p, f)

    # The rods asked for.
    if rod is not None:
        if ids == [None] and rod != 0:
            raise f.error(f"rod {rod} is not in the file: it holds one rod (no rod ids); give rod=None or 0.")
        if ids != [None] and rod not in ids:
            raise f.error(f"rod {rod} is not in the file (its rods: {list(ids)}).")
        j = 0 if ids == [None] else ids.index(rod)
        X, ids, several = [X[j]], [ids[j]], False
    else:
        several = ids != [None]
    if isinstance(closed, (tuple, list)):
        if len(closed) != len(X):
            raise ValueError(
                f"{_LOAD}: closed must be a bool or one per rod (path {p} holds {len(X)} rod"
                f"{'s' if len(X) > 1 else ''}); got {len(closed)} values."
            )
        closed_rods = [bool(c) for c in closed]
    else:
        closed_rods = [bool(closed)] * len(X)

    # Point counts: equal per rod, or resampled by arclength.
    out = []
    for j, frames in enumerate(X):
        which = "" if ids[j] is None else f"rod {ids[j]}: "
        counts = [x.shape[0] for x in frames]
        if match == "arclength":
            n = points if points is not None else max(counts)
            out.append(
                np.stack([_resample(f, x, n, closed_rods[j], which, t[i]) for i, x in enumerate(frames)])
            )
            continue
        if len(set(counts)) > 1:
            a = 0
            b = next(i for i, c in enumerate(counts) if c != counts[0])
            raise f.error(
                f"{which}frames of different point counts: frame {a} (t = {float(t[a])!r}) has {counts[a]} "
                f"points, frame {b} (t = {float(t[b])!r}) has {counts[b]}; give match='arclength' to "
                "resample every frame to one count (points=, default the largest)."
            )
        out.append(np.stack(frames))

    # Projection, frame, t0: the arguments, else the file's.
    file_project = meta.get("project")
    if dim == 3:
        if project is not None or file_project is not None:
            given = "the argument project" if project is not None else "the file's project"
            raise f.error(
                f"the points are 3-D (a z column or (T, Mo, 3) arrays), and {given} is "
                f"{_checks.show(project if project is not None else file_project)}: a projection is for "
                "2-D points only (give project=None, or drop z)."
            )
        P = None
    else:
        P = project if project is not None else file_project if file_project is not None else "xy"
    frame = frame if frame != "box" else meta.get("frame", "box")
    t0 = t0 if t0 != 0.0 else meta.get("t0", 0.0)
    try:
        return Observations(t, tuple(out) if several else out[0], project=P, frame=frame, t0=t0)
    except ValueError as e:  # t0 after the first frame, a bad stored projection: about this file
        raise f.error(str(e).removeprefix("Observations: ")) from None


def _resample(f: _File, x: np.ndarray, n: int, closed: bool, which: str, t: float) -> np.ndarray:
    """The `(n, d)` points at σ = k/n (closed) or k/(n − 1) (open) of the arclength along `x` `(m, d)`."""
    Y = np.concatenate([x, x[:1]]) if closed else x
    L = np.linalg.norm(np.diff(Y, axis=0), axis=-1)
    if np.any(L <= 1e-12 * np.mean(L)):
        k = int(np.flatnonzero(L <= 1e-12 * np.mean(L))[0])
        raise f.error(
            f"{which}the frame at t = {float(t)!r} has coincident consecutive points {k} and "
            f"{(k + 1) % len(x)}: resampling by arclength needs distinct consecutive points."
        )
    return resample_host(x, np.arange(n) / (n if closed else n - 1), closed)


def _read_csv(p: Path, f: _File):
    """(t `(T,)`, rod ids (`[None]` without a `rod` column), per rod a list of `(n, d)` frames, d, the
    `# key: value` values)."""
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise f.error("is not a CSV file (not UTF-8 text).") from None
    except OSError as e:
        raise f.error(f"cannot be read ({e.strerror or e}).") from None
    meta, header, rows, lines = {}, None, [], []
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if header is None:
                _meta(f, meta, s, n)
            continue
        try:
            fields = [c.strip() for c in next(csv.reader([line]))]
        except csv.Error as e:
            raise f.error(f"is not valid CSV ({e}).", n) from None
        if header is None:
            header, header_line = [c.lower() for c in fields], n
        else:
            rows.append(fields)
            lines.append(n)
    if header is None:
        raise f.error(f"holds no header row (the columns: required {', '.join(REQUIRED)}; optional z, rod).")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        hint = ""
        if len(header) == 1 and any(d in header[0] for d in ";\t "):
            hint = " (the columns must be separated by commas)"
        elif all(_number(c) for c in header):
            hint = " (the first row that is not a comment must be the header naming the columns)"
        raise f.error(
            f"lacks the column(s) {', '.join(missing)}{hint}; its header names {header}; required: "
            f"{', '.join(REQUIRED)} (optional: {', '.join(OPTIONAL)}).",
            header_line,
        )
    twice = sorted({c for c in header if header.count(c) > 1})
    if twice:
        raise f.error(f"the header names the column(s) {twice} more than once.", header_line)
    if not rows:
        raise f.error("holds a header but no rows of points.")
    width = len(header)
    for fields, n in zip(rows, lines):
        if len(fields) != width:
            raise f.error(f"the row has {len(fields)} cells; the header names {width} columns.", n)
    lines = np.asarray(lines)
    names = [c for c in (*REQUIRED, *OPTIONAL) if c in header]
    col = {c: _column(f, c, [r[header.index(c)] for r in rows], lines) for c in names}
    t = col["t"]
    down = np.flatnonzero(np.diff(t) < 0)
    if down.size:
        i = int(down[0])
        raise f.error(
            f"the times must not decrease (the rows of a frame come together, frames in increasing order "
            f"of t): t = {float(t[i])!r} at line {lines[i]} is followed by t = {float(t[i + 1])!r}.",
            int(lines[i + 1]),
        )
    point = _integers(f, "point", col["point"], lines)
    rod = _integers(f, "rod", col["rod"], lines) if "rod" in col else np.zeros(len(rows), np.int64)
    dim = 3 if "z" in col else 2
    XY = np.stack([col[c] for c in ("x", "y", "z")[:dim]], axis=-1)
    starts = np.concatenate([[0], np.flatnonzero(np.diff(t) > 0) + 1, [len(t)]])
    ids = sorted(int(r) for r in np.unique(rod))
    frames = [[] for _ in ids]
    for a, b in zip(starts[:-1], starts[1:]):
        for j, r in enumerate(ids):
            sel = np.flatnonzero(rod[a:b] == r) + a
            which = "" if "rod" not in col else f"rod {r}: "
            at = f"the frame at t = {float(t[a])!r} (lines {lines[a]}–{lines[b - 1]})"
            if sel.size == 0:
                raise f.error(f"{at} holds no points of rod {r} (every frame must hold every rod).")
            k = point[sel]
            order = np.argsort(k, kind="stable")
            k, sel = k[order], sel[order]
            dup = np.flatnonzero(np.diff(k) == 0)
            if dup.size:
                d = int(dup[0])
                raise f.error(
                    f"{which}point {k[d]} appears twice in {at}: at lines {lines[sel[d]]} and "
                    f"{lines[sel[d + 1]]}.",
                    int(lines[sel[d + 1]]),
                )
            if k[-1] != k.size - 1:
                gone = sorted(set(range(int(k[-1]) + 1)) - set(k.tolist()))
                shown = gone[:8] + (["..."] if len(gone) > 8 else [])
                raise f.error(
                    f"{which}{at} lacks the point indices {', '.join(map(str, shown))} (its {k.size} points "
                    f"must be numbered 0, 1, …, {k.size - 1})."
                )
            if k.size < 2:
                raise f.error(f"{which}{at} holds 1 point; a centerline needs at least 2.")
            frames[j].append(XY[sel])
    rod_ids = ids if "rod" in col else [None]
    return t[starts[:-1]], rod_ids, frames, dim, meta


def _number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _column(f: _File, name: str, cells: list, lines: np.ndarray) -> np.ndarray:
    """The cells of column `name` as float64; one-line errors at the first empty, non-numeric, NaN or
    infinite cell."""
    try:
        v = np.asarray(cells, dtype=np.float64)
    except ValueError:
        for c, n in zip(cells, lines):
            if c == "":
                raise f.error(f"the cell of column {name} is empty.", int(n)) from None
            if not _number(c):
                raise f.error(f"column {name} holds {c!r}, not a number.", int(n)) from None
        v = np.asarray([float(c) for c in cells], np.float64)  # pragma: no cover (float() reads, NumPy not)
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        i = int(bad[0])
        raise f.error(
            f"column {name} holds {cells[i]!r}: the cells must be finite numbers (no NaN or Inf).",
            int(lines[i]),
        )
    return v


def _integers(f: _File, name: str, v: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """`v` as int64; an error at the first cell that is not an integer ≥ 0."""
    bad = np.flatnonzero((v != np.round(v)) | (v < 0))
    if bad.size:
        i = int(bad[0])
        raise f.error(f"column {name} holds {float(v[i])!r}, not an integer index ≥ 0.", int(lines[i]))
    return v.astype(np.int64)


def _meta(f: _File, meta: dict, s: str, n: int):
    """Read a `# key: value` comment of the preamble into `meta` (other comments are skipped)."""
    m = re.match(r"#\s*(\w+)\s*:\s*(.*?)\s*$", s)
    if not m or m.group(1).lower() not in _META:
        return
    key, value = m.group(1).lower(), m.group(2)
    if key in meta:
        raise f.error(f"the comment '# {key}: ...' is given twice.", n)
    try:
        if key == "project":
            v = value if value == "xy" else np.asarray(json.loads(value), np.float64)
            projection_matrix(v, _LOAD)
            meta[key] = v
        elif key == "frame":
            meta[key] = _checks.choice(_LOAD, "frame", value, FRAMES)
        else:
            meta[key] = _checks.real(_LOAD, "t0", float(value))
    except (ValueError, TypeError):
        want = {
            "project": "'xy' or a (2, 3) matrix of rank 2 as JSON, [[a, b, c], [d, e, f]]",
            "frame": f"one of {', '.join(map(repr, FRAMES))}",
            "t0": "a finite number",
        }[key]
        raise f.error(f"the comment '# {key}: {value}' must give {want}.", n) from None


def _read_npz(p: Path, f: _File):
    """As `_read_csv`, from an NPZ file."""
    try:
        z = np.load(p, allow_pickle=False)
    except Exception as e:  # a zip of other members, a .npy, text: whatever NumPy says, in one line
        raise f.error(
            f"is not a readable NPZ file ({' '.join(str(e).split()) or type(e).__name__})."
        ) from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise f.error("is a single NumPy array (.npy), not an NPZ archive of the arrays t and X.")
    try:
        with z:
            data = {k: z[k] for k in z.files}
    except Exception as e:
        raise f.error(
            f"is not a readable NPZ file ({' '.join(str(e).split()) or type(e).__name__})."
        ) from None
    rods = sorted((int(m.group(1)), k) for k in data if (m := re.fullmatch(r"X(\d+)", k)))
    need = "required: t and X (or X0, X1, … for several rods)"
    if "t" not in data or ("X" not in data and not rods):
        lack = [k for k in ("t", "X") if k not in data or (k == "X" and rods)]
        raise f.error(f"lacks the array(s) {', '.join(lack)}; it holds {sorted(data)}; {need}.")
    if "X" in data and rods:
        raise f.error(f"holds both X and {rods[0][1]}: X for one rod, X0, X1, … for several.")
    if rods and [j for j, _ in rods] != list(range(len(rods))):
        raise f.error(f"holds the rods {[k for _, k in rods]}: they must be X0, X1, … without gaps.")
    t = _npz_array(f, data, "t")
    if t.ndim != 1 or t.size < 1:
        raise f.error(f"the array t must have shape (T,) with T ≥ 1; got {t.shape}.")
    up = np.flatnonzero(~(np.diff(t) > 0))
    if up.size:
        i = int(up[0])
        raise f.error(
            f"the times must increase: t[{i}] = {float(t[i])!r} and t[{i + 1}] = {float(t[i + 1])!r}."
        )
    keys = ["X"] if "X" in data else [k for _, k in rods]
    frames, dims = [], set()
    for k in keys:
        x = _npz_array(f, data, k)
        if x.ndim != 3 or x.shape[0] != t.size or x.shape[2] not in (2, 3) or x.shape[1] < 2:
            raise f.error(
                f"the array {k} must have shape (T, Mo, 2) or (T, Mo, 3) with T = {t.size} (the length of t) "
                f"and Mo ≥ 2; got {x.shape}."
            )
        dims.add(x.shape[2])
        frames.append(list(x))
    if len(dims) > 1:
        raise f.error(f"the arrays {', '.join(keys)} mix 2-D and 3-D points.")
    meta = {}
    if "project" in data:
        P = _npz_array(f, data, "project")
        try:
            meta["project"] = projection_matrix(P, _LOAD)
        except ValueError:
            raise f.error(
                "the array project must be a finite (2, 3) projection matrix of rank 2; got "
                f"{_checks.show(P)}."
            ) from None
    if "frame" in data:
        v = data["frame"]
        if v.shape != () or v.dtype.kind != "U" or str(v) not in FRAMES:
            raise f.error(
                f"the array frame must be one of {', '.join(map(repr, FRAMES))} (0-d); got {_checks.show(v)}."
            )
        meta["frame"] = str(v)
    if "t0" in data:
        v = data["t0"]
        if v.shape != () or v.dtype.kind not in "fiu" or not math.isfinite(float(v)):
            raise f.error(f"the array t0 must be one finite number (0-d); got {_checks.show(v)}.")
        meta["t0"] = float(v)
    return t, ([None] if "X" in data else list(range(len(rods)))), frames, dims.pop(), meta


def _npz_array(f: _File, data: dict, key: str) -> np.ndarray:
    """`data[key]` as float64; an error for another dtype or NaN/Inf (naming the first entry)."""
    v = data[key]
    if v.dtype.kind not in "fiu":
        raise f.error(f"the array {key} must hold real numbers; got dtype {v.dtype}.")
    v = v.astype(np.float64)
    bad = np.argwhere(~np.isfinite(v))
    if bad.size:
        raise f.error(
            f"the array {key} holds {float(v[tuple(bad[0])])!r} at index {tuple(int(i) for i in bad[0])}: "
            "its entries must be finite (no NaN or Inf)."
        )
    return v


# ------------------------------------------------------------------------------------------------------
# Saving


def save_observations(path, observations, *, overwrite: bool = False) -> Path:
    """Write tracked centerlines to a CSV or NPZ file that `load_observations` reads back to the same
    arrays (the layout: `jaxrod.inverse.tracks`' docstring).

    **Arguments:**

    - `path`: a `.csv` or `.npz` file.
    - `observations`: `jaxrod.Observations` (its `t`, `X`, `project`, `frame`, `t0`; not `D`, `step`
      or `t0_range`), or a `jaxrod.Trajectory` (its times and each rod's centerline points `X` as 3-D
      points in the box frame).
    - `overwrite`: replace an existing file (default: refuse).

    A CSV file gets the `# project: ...` (2-D points), `# frame: ...` and `# t0: ...` comments, the header
    `t,point,x,y[,z]` (`t,rod,point,...` for several rods: rod ids 0, 1, …) and one row per point, every
    number as Python's `repr` of the float64, exact. An NPZ file gets `t`, `X` (or `X0`, `X1`, …),
    `project` (2-D points), `frame` and `t0`.

    **Returns:** the path written. **Raises:** `TypeError` for something else than `Observations` or a
    `Trajectory`; `ValueError` for a path of another suffix; `FileExistsError` for an existing file
    without `overwrite=True`; `FileNotFoundError` when the folder does not exist.
    """
    p = _path(_SAVE, path)
    overwrite = _checks.boolean(_SAVE, "overwrite", overwrite)
    if isinstance(observations, Observations):
        t, rods = observations.t, observations.rods
        several = isinstance(observations.X, tuple)
        P, frame, t0 = observations.projection, observations.frame, observations.t0
    elif isinstance(observations, Trajectory):
        t = observations.t
        several = isinstance(observations.X, tuple)
        rods = observations.X if several else (observations.X,)
        P, frame, t0 = None, "box", 0.0
    else:
        raise TypeError(
            f"{_SAVE}: observations must be a jaxrod.Observations or a jaxrod.Trajectory; got "
            f"{type(observations).__name__} {_checks.show(observations)}."
        )
    t = np.asarray(t, np.float64)
    rods = [np.asarray(x, np.float64) for x in rods]
    if t.ndim != 1 or any(x.ndim != 3 or x.shape[0] != t.size for x in rods):
        raise ValueError(
            f"{_SAVE}: observations must hold (T,) times and (T, Mo, 2 or 3) points per rod (one run, not "
            f"an ensemble); got t of shape {t.shape} and points of shapes {[x.shape for x in rods]}."
        )
    if p.exists() and not overwrite:
        raise FileExistsError(f"{_SAVE}: a file exists at path {p}; pass overwrite=True to replace it.")
    if not p.parent.is_dir():
        raise FileNotFoundError(f"{_SAVE}: the folder of path {p} does not exist.")
    if p.suffix.lower() == ".npz":
        arrays = {"t": t, "frame": np.asarray(frame), "t0": np.asarray(float(t0))}
        arrays.update({f"X{j}": x for j, x in enumerate(rods)} if several else {"X": rods[0]})
        if P is not None:
            arrays["project"] = P
        with open(p, "wb") as fh:
            np.savez(fh, **arrays)
        return p
    dim = rods[0].shape[-1]
    with open(p, "w", newline="", encoding="utf-8") as fh:
        fh.write("# tracked centerlines (jaxrod.io.save_observations): one row per point\n")
        if P is not None:
            xy = np.array_equal(P, projection_matrix("xy"))
            fh.write(f"# project: {'xy' if xy else json.dumps(P.tolist())}\n")
        fh.write(f"# frame: {frame}\n# t0: {float(t0)!r}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["t", *(["rod"] if several else []), "point", *("x", "y", "z")[:dim]])
        for i, ti in enumerate(t.tolist()):
            for j, x in enumerate(rods):
                r = [j] if several else []
                for k, xyz in enumerate(x[i].tolist()):
                    w.writerow([repr(ti), *r, k, *map(repr, xyz)])
    return p
