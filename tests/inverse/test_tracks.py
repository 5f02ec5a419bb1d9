# ruff: noqa: E501  (one bad file per row: the tables read best unwrapped)
"""`jaxrod.io.load_observations` and `save_observations`: tracked centerlines in CSV and NPZ files (issue
32, validation 4): round trips of files written from a simulation, several rods, resampling by
arclength, and a one-line error for every bad file."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jaxrod.io import load_observations, save_observations

import jaxrod
from jaxrod._reference.fit_ring import A3, DT, EVERY, T1, A, B, dry_scene
from jaxrod.inverse.observations import resample


@pytest.fixture(scope="module")
def trajectory():
    """The Dry ring of the fitting tests (tests/inverse/test_fit.py's run, whose program this one reuses
    from the suite's compilation cache): 31 frames of 16 points."""
    return jaxrod.solve(dry_scene(A, A3, B), T1, DT, save_every=EVERY)


@pytest.fixture(scope="module")
def movie(trajectory):
    """Its synthetic microscope movie: 30 points per frame, projected on x, y, 1% noise."""
    return jaxrod.observe(trajectory, points=30, project="xy", noise=0.01)


def _same(a, b):
    """Identical observations: the same arrays bit for bit, projection, frame and t0."""
    assert a.t.dtype == b.t.dtype == np.float64
    np.testing.assert_array_equal(a.t, b.t)
    assert len(a.rods) == len(b.rods) and isinstance(a.X, tuple) == isinstance(b.X, tuple)
    for x, y in zip(a.rods, b.rods):
        assert x.shape == y.shape
        np.testing.assert_array_equal(x, y)
    assert (a.project is None) == (b.project is None)
    if a.project is not None:
        np.testing.assert_array_equal(a.projection, b.projection)
    assert (a.frame, a.t0) == (b.frame, b.t0)


# Exact: a CSV file holds each float64 as its repr, the shortest text that reads back to the same float.
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip_of_a_synthetic_movie(trajectory, movie, tmp_path, suffix):
    path = save_observations(tmp_path / f"tracks{suffix}", movie)
    back = load_observations(path)
    _same(back, movie)
    assert back.X.shape == (31, 30, 2) and back.project == movie.project
    # A lab frame, a projection matrix of its own and a clock offset come back too.
    P = np.array([[0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    lab = jaxrod.observe(
        trajectory, points=30, project=P, rotation=[0.1, -0.2, 0.3], translation=[1.0, 2.0, 3.0], t0=0.5
    )
    back = load_observations(save_observations(tmp_path / f"lab{suffix}", lab))
    _same(back, lab)
    assert back.frame == "rigid" and back.t0 == 0.5 and not np.allclose(back.t, trajectory.t)
    # Arguments other than their defaults replace the file's values.
    other = load_observations(tmp_path / f"lab{suffix}", project="xy", frame="rigid", t0=0.25)
    assert other.project == jaxrod.Observations([0.0], np.zeros((1, 2, 2)), project="xy").project
    assert other.t0 == 0.25
    # An existing file is kept unless asked.
    with pytest.raises(FileExistsError, match=r"^save_observations: a file exists at path .*lab"):
        save_observations(tmp_path / f"lab{suffix}", lab)
    save_observations(tmp_path / f"lab{suffix}", movie, overwrite=True)
    _same(load_observations(tmp_path / f"lab{suffix}"), movie)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip_of_a_trajectory_as_3d_points(trajectory, tmp_path, suffix):
    back = load_observations(save_observations(tmp_path / f"tr{suffix}", trajectory))
    np.testing.assert_array_equal(back.t, np.asarray(trajectory.t))
    np.testing.assert_array_equal(back.X, np.asarray(trajectory.X))
    assert back.X.shape == (31, 16, 3) and back.project is None and back.frame == "box"
    if suffix == ".csv":
        header = [s for s in (tmp_path / "tr.csv").read_text().splitlines() if not s.startswith("#")][0]
        assert header == "t,point,x,y,z"


def _two_rods(trajectory):
    """A trajectory of two rods: the ring, and an open rod of 5 points moving with it."""
    X = np.asarray(trajectory.X)
    X1 = X[:, :5] + 3.0
    return jaxrod.Trajectory(
        t=trajectory.t, X=(X, X1), D=(trajectory.D, trajectory.D[:, :4]), energy=trajectory.energy,
        kinetic_energy=trajectory.kinetic_energy, step=trajectory.step, ds=(trajectory.ds, 0.1),
        closed=(True, False),
    )  # fmt: skip


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_several_rods(trajectory, tmp_path, suffix):
    two = _two_rods(trajectory)
    path = save_observations(tmp_path / f"two{suffix}", two)
    back = load_observations(path)
    assert isinstance(back.X, tuple) and [x.shape for x in back.X] == [(31, 16, 3), (31, 5, 3)]
    for x, y in zip(back.X, two.X):
        np.testing.assert_array_equal(x, np.asarray(y))
    one = load_observations(path, rod=1)
    np.testing.assert_array_equal(one.X, np.asarray(two.X[1]))
    with pytest.raises(
        ValueError,
        match=r"^load_observations: path \S+two\S+: rod 2 is not in the file \(its rods: \[0, 1\]\)\.$",
    ):
        load_observations(path, rod=2)


def test_csv_as_tracking_software_writes_it(tmp_path):
    """Comments, extra columns, any case, rows of a frame in any order, rod ids from 1: read as stated."""
    path = tmp_path / "tracked.csv"
    path.write_text(
        "# exported by a tracker\n"
        "Frame, T ,Rod,Point,X,Y,intensity\n"
        "0,0.0,2,1,5.0,6.0,99\n"
        "0,0.0,1,1,1.5,0.0,99\n"
        "0,0.0,1,0,1.0,0.0,99\n"
        "\n"
        "0,0.0,2,0,5.0,5.0,99\n"
        "# a note between frames\n"
        "1,0.5,1,0,1.25,0.5,7\n"
        "1,0.5,2,1,5.5,6.5,7\n"
        "1,0.5,2,0,5.5,5.5,7\n"
        "1,0.5,1,1,1.75,0.5,7\n"
    )
    obs = load_observations(path)
    np.testing.assert_array_equal(obs.t, [0.0, 0.5])
    np.testing.assert_array_equal(obs.X[0], [[[1.0, 0.0], [1.5, 0.0]], [[1.25, 0.5], [1.75, 0.5]]])
    np.testing.assert_array_equal(obs.X[1], [[[5.0, 5.0], [5.0, 6.0]], [[5.5, 5.5], [5.5, 6.5]]])
    assert obs.project == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)) and obs.frame == "box" and obs.t0 == 0.0


@pytest.mark.parametrize("closed", [False, True])
def test_mixed_counts_resampled_by_arclength(trajectory, movie, tmp_path, closed):
    """Frames of 30, 16 and 30 points: with match='arclength' each is `resample`d (jaxrod.inverse's
    interpolation) at the points evenly spaced in its own arclength."""
    few = jaxrod.observe(trajectory, project="xy", noise=0.01, seed=1)  # the rod's own 16 points
    frames = [movie.X[0], few.X[1], movie.X[2]]
    t = movie.t.tolist()
    rows = ["t,point,x,y"] + [
        f"{t[i]!r},{k},{x!r},{y!r}" for i, f in enumerate(frames) for k, (x, y) in enumerate(f.tolist())
    ]
    path = tmp_path / "mixed.csv"
    path.write_text("\n".join(rows) + "\n")
    msg = (
        r"^load_observations: path \S+mixed\.csv: frames of different point counts: frame 0 \(t = 0\.0\) has "
        r"30 points, frame 1 \(t = 0\.01\) has 16; give match='arclength' to resample every frame to one "
        r"count \(points=, default the largest\)\.$"
    )
    with pytest.raises(ValueError, match=msg):
        load_observations(path)
    # The frame of 16 points, resampled at the 30 of the largest count, against jaxrod.inverse's `resample`.
    obs = load_observations(path, match="arclength", closed=closed)
    assert obs.X.shape == (3, 30, 2)
    want = jax.jit(resample, static_argnums=2)(
        jnp.asarray(frames[1]), jnp.arange(30) / (30 if closed else 29), closed
    )
    # Both interpolate linearly on the same cumulative lengths (NumPy against JAX): ~1e-16 apart.
    np.testing.assert_allclose(obs.X[1], want, rtol=0, atol=1e-13)
    # Any count: every frame starts at its point 0; an open rod's ends at its last point.
    obs = load_observations(path, match="arclength", points=40, closed=closed)
    assert obs.X.shape == (3, 40, 2)
    np.testing.assert_array_equal(obs.X[:, 0], np.stack([f[0] for f in frames]))
    if not closed:
        np.testing.assert_allclose(obs.X[:, -1], np.stack([f[-1] for f in frames]), rtol=0, atol=1e-13)


HEAD = "t,point,x,y\n"
OK = "0.0,0,0.0,0.0\n0.0,1,1.0,0.0\n"
# (id, the file's name, its text, the pattern of the message after "load_observations: path <file>")
BAD_CSV = [
    ("missing column", "a.csv", "t,point,x\n0.0,0,1.0\n", r", line 1: lacks the column\(s\) y; its header names \['t', 'point', 'x'\]; required: t, point, x, y \(optional: z, rod\)\.$"),
    ("no header", "a.csv", OK, r", line 1: lacks the column\(s\) t, point, x, y \(the first row that is not a comment must be the header naming the columns\)"),
    ("semicolons", "a.csv", "t;point;x;y\n0;0;0;0\n", r", line 1: lacks the column\(s\) t, point, x, y \(the columns must be separated by commas\)"),
    ("column twice", "a.csv", "t,point,x,y,X\n", r", line 1: the header names the column\(s\) \['x'\] more than once\.$"),
    ("empty", "a.csv", "# nothing\n", r": holds no header row"),
    ("header only", "a.csv", HEAD, r": holds a header but no rows of points\.$"),
    ("short row", "a.csv", HEAD + "0.0,0,1.0\n", r", line 2: the row has 3 cells; the header names 4 columns\.$"),
    ("non-numeric", "a.csv", HEAD + OK + "0.1,0,abc,0.0\n", r", line 4: column x holds 'abc', not a number\.$"),
    ("empty cell", "a.csv", HEAD + "0.0,0,,0.0\n", r", line 2: the cell of column x is empty\.$"),
    ("nan", "a.csv", HEAD + OK + "0.1,0,0.0,nan\n0.1,1,1.0,0.0\n", r", line 4: column y holds 'nan': the cells must be finite numbers \(no NaN or Inf\)\.$"),
    ("inf time", "a.csv", HEAD + "inf,0,0.0,0.0\n", r", line 2: column t holds 'inf': the cells must be finite"),
    ("times decrease", "a.csv", HEAD + "0.2,0,0.0,0.0\n0.2,1,1.0,0.0\n0.1,0,0.0,0.0\n", r", line 4: the times must not decrease .*: t = 0\.2 at line 3 is followed by t = 0\.1\.$"),
    ("fractional point", "a.csv", HEAD + "0.0,0.5,0.0,0.0\n", r", line 2: column point holds 0\.5, not an integer index ≥ 0\.$"),
    ("negative point", "a.csv", HEAD + "0.0,-1,0.0,0.0\n", r", line 2: column point holds -1\.0, not an integer index ≥ 0\.$"),
    ("duplicate point", "a.csv", HEAD + OK + "0.0,1,2.0,0.0\n", r", line 4: point 1 appears twice in the frame at t = 0\.0 \(lines 2–4\): at lines 3 and 4\.$"),
    ("missing point", "a.csv", HEAD + "0.0,0,0.0,0.0\n0.0,2,1.0,0.0\n0.0,4,2.0,0.0\n", r": the frame at t = 0\.0 \(lines 2–4\) lacks the point indices 1, 3 \(its 3 points must be numbered 0, 1, …, 2\)\.$"),
    ("points from 1", "a.csv", HEAD + "0.0,1,0.0,0.0\n0.0,2,1.0,0.0\n", r": the frame at t = 0\.0 \(lines 2–3\) lacks the point indices 0 "),
    ("one point", "a.csv", HEAD + "0.0,0,0.0,0.0\n", r": the frame at t = 0\.0 \(lines 2–2\) holds 1 point; a centerline needs at least 2\.$"),
    ("rod missing in a frame", "a.csv", "t,rod,point,x,y\n0.0,0,0,0,0\n0.0,0,1,1,0\n0.0,1,0,0,0\n0.0,1,1,1,0\n0.1,0,0,0,0\n0.1,0,1,1,0\n", r": the frame at t = 0\.1 \(lines 6–7\) holds no points of rod 1 \(every frame must hold every rod\)\.$"),
    ("rod counts differ", "a.csv", "t,rod,point,x,y\n0.0,0,0,0,0\n0.0,0,1,1,0\n0.0,1,0,0,0\n0.0,1,1,1,0\n0.1,0,0,0,0\n0.1,0,1,1,0\n0.1,1,0,0,0\n0.1,1,1,1,0\n0.1,1,2,2,0\n", r": rod 1: frames of different point counts: frame 0 \(t = 0\.0\) has 2 points, frame 1 \(t = 0\.1\) has 3; give match='arclength'"),
    ("bad project comment", "a.csv", "# project: xz\n" + HEAD + OK, r", line 1: the comment '# project: xz' must give 'xy' or a \(2, 3\) matrix of rank 2 as JSON"),
    ("bad t0 comment", "a.csv", "# t0: soon\n" + HEAD + OK, r", line 1: the comment '# t0: soon' must give a finite number\.$"),
    ("t0 after the first frame", "a.csv", "# t0: 1.0\n" + HEAD + OK, r": t0 \(the lab time of the simulation's t = 0\) must be ≤ the first observation t\[0\] = 0; got t0 = 1\.$"),
    ("coincident points", "a.csv", HEAD + OK + "0.0,2,1.0,0.0\n", r": the frame at t = 0\.0 has coincident consecutive points 1 and 2: resampling by arclength needs distinct consecutive points\.$"),
    ("not text", "a.csv", b"\x89PNG\r\n\x1a\n\xff\xfe", r": is not a CSV file \(not UTF-8 text\)\.$"),
]  # fmt: skip


@pytest.mark.parametrize("name, text, pattern", [r[1:] for r in BAD_CSV], ids=[r[0] for r in BAD_CSV])
def test_bad_csv_files(tmp_path, name, text, pattern):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    match = "arclength" if "coincident" in pattern else None
    with pytest.raises(ValueError) as info:
        load_observations(path, match=match)
    msg = str(info.value)
    assert type(info.value) is ValueError and "\n" not in msg, msg
    assert re.match(re.escape(f"load_observations: path {path}") + pattern, msg), msg


def test_projection_with_3d_points(tmp_path):
    path = tmp_path / "z.csv"
    path.write_text("t,point,x,y,z\n0.0,0,0,0,0\n0.0,1,1,0,0\n")
    with pytest.raises(
        ValueError,
        match=r"^load_observations: path \S+z\.csv: the points are 3-D \(a z column or \(T, Mo, 3\) arrays\), and the argument project is 'xy': a projection is for 2-D points only",
    ):
        load_observations(path, project="xy")
    path.write_text("# project: xy\nt,point,x,y,z\n0.0,0,0,0,0\n0.0,1,1,0,0\n")
    with pytest.raises(ValueError, match=r": the points are 3-D .* and the file's project is "):
        load_observations(path)


NPZ_X = np.zeros((2, 3, 2)) + np.arange(3.0)[:, None]
BAD_NPZ = [
    ("no t", {"X": NPZ_X}, r": lacks the array\(s\) t; it holds \['X'\]; required: t and X \(or X0, X1, … for several rods\)\.$"),
    ("no X", {"t": [0.0, 1.0]}, r": lacks the array\(s\) X; it holds \['t'\]"),
    ("X and X0", {"t": [0.0, 1.0], "X": NPZ_X, "X0": NPZ_X}, r": holds both X and X0"),
    ("rods with a gap", {"t": [0.0, 1.0], "X0": NPZ_X, "X2": NPZ_X}, r": holds the rods \['X0', 'X2'\]: they must be X0, X1, … without gaps\.$"),
    ("t shape", {"t": [[0.0, 1.0]], "X": NPZ_X}, r": the array t must have shape \(T,\) with T ≥ 1; got \(1, 2\)\.$"),
    ("t not increasing", {"t": [1.0, 1.0], "X": NPZ_X}, r": the times must increase: t\[0\] = 1\.0 and t\[1\] = 1\.0\.$"),
    ("X shape", {"t": [0.0, 1.0], "X": np.zeros((2, 3, 4))}, r": the array X must have shape \(T, Mo, 2\) or \(T, Mo, 3\) with T = 2 \(the length of t\) and Mo ≥ 2; got \(2, 3, 4\)\.$"),
    ("X frames", {"t": [0.0, 1.0, 2.0], "X": NPZ_X}, r": the array X must have shape .* with T = 3 .*; got \(2, 3, 2\)\.$"),
    ("X nan", {"t": [0.0, 1.0], "X": np.where(NPZ_X == 2.0, np.nan, NPZ_X)}, r": the array X holds nan at index \(0, 2, 0\): its entries must be finite \(no NaN or Inf\)\.$"),
    ("X strings", {"t": [0.0, 1.0], "X": np.full((2, 3, 2), "a")}, r": the array X must hold real numbers; got dtype <U1\.$"),
    ("mixed dimensions", {"t": [0.0, 1.0], "X0": NPZ_X, "X1": np.zeros((2, 3, 3))}, r": the arrays X0, X1 mix 2-D and 3-D points\.$"),
    ("project shape", {"t": [0.0, 1.0], "X": NPZ_X, "project": np.eye(3)}, r": the array project must be a finite \(2, 3\) projection matrix of rank 2; got "),
    ("frame unknown", {"t": [0.0, 1.0], "X": NPZ_X, "frame": "lab"}, r": the array frame must be one of 'box', 'rigid' \(0-d\); got "),
    ("t0 vector", {"t": [0.0, 1.0], "X": NPZ_X, "t0": [0.0, 1.0]}, r": the array t0 must be one finite number \(0-d\); got \[0\.0, 1\.0\]\.$"),
]  # fmt: skip


@pytest.mark.parametrize("arrays, pattern", [r[1:] for r in BAD_NPZ], ids=[r[0] for r in BAD_NPZ])
def test_bad_npz_files(tmp_path, arrays, pattern):
    path = tmp_path / "bad.npz"
    np.savez(path, **{k: np.asarray(v) for k, v in arrays.items()})
    with pytest.raises(ValueError) as info:
        load_observations(path)
    msg = str(info.value)
    assert type(info.value) is ValueError and "\n" not in msg, msg
    assert re.match(re.escape(f"load_observations: path {path}") + pattern, msg), msg


def test_save_refuses_an_ensemble(trajectory, tmp_path):
    ens = jax.tree.map(lambda x: np.stack([np.asarray(x)] * 2), trajectory)  # two members
    with pytest.raises(
        ValueError,
        match=r"^save_observations: observations must hold \(T,\) times .* got t of shape \(2, 31\) and points of shapes \[\(2, 31, 16, 3\)\]\.$",
    ):
        save_observations(tmp_path / "ens.csv", ens)


def test_files_of_other_kinds(tmp_path):
    with pytest.raises(
        FileNotFoundError, match=r"^load_observations: no such file at path \S+nowhere\.csv\.$"
    ):
        load_observations(tmp_path / "nowhere.csv")
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(
        IsADirectoryError,
        match=r"^load_observations: path \S+dir\.csv is a directory, not a CSV or NPZ file\.$",
    ):
        load_observations(tmp_path / "dir.csv")
    (tmp_path / "text.npz").write_text("t,point,x,y\n")
    with pytest.raises(
        ValueError, match=r"^load_observations: path \S+text\.npz: is not a readable NPZ file \(.*\)\.$"
    ):
        load_observations(tmp_path / "text.npz")
    np.save(tmp_path / "one.npy", np.zeros(3))
    (tmp_path / "one.npy").rename(tmp_path / "one.npz")
    with pytest.raises(
        ValueError, match=r"^load_observations: path \S+one\.npz: is a single NumPy array \(\.npy\)"
    ):
        load_observations(tmp_path / "one.npz")
