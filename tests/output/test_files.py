"""Files of `jaxrod.io` (issue 28): nothing is overwritten without `overwrite=True`, files of another kind
are named, user attributes cannot replace jaxrod's own, and `attributes` gives plain Python values.

The files are written with jaxrod's own writers from frames made by hand (no run), so each test is
about the file alone; `simulate` is called only where the test is about its refusal before any
computing.
"""

import h5py
import jax
import numpy as np
import pytest
from jaxrod.io import FileFormatError

import jaxrod

ROD = jaxrod.ring(12, 1.0, 2, perturbation=(2, 0.05))
M = jaxrod.Moduli([1.0, 1.5, 0.8], [2.0, 2.0, 3.0])
TETHER = jaxrod.Tether((3,), [[0.5, 0.0, 0.2]], stiffness=4.0)
DRY = jaxrod.Scene(ROD, M, jaxrod.Dry(0.7), terms=(TETHER,))


def _frames(rod, T=2):
    return {
        "t": np.arange(T) * 0.1,
        "step": np.arange(T, dtype=np.int64),
        "X": (np.repeat(np.asarray(rod.X)[None], T, 0),),
        "D": (np.repeat(np.asarray(rod.D)[None], T, 0),),
        "energy": np.ones(T),
        "kinetic_energy": np.zeros(T),
    }


def _run_file(path, scene=DRY, attrs=None):
    with jaxrod.io.Writer(path, scene, attrs) as w:
        w.append(_frames(scene.rod))
    return path


def _ensemble(B=2, T=3):
    tr = jaxrod.Trajectory(
        t=np.arange(T) * 0.1, X=np.asarray(ROD.X)[None].repeat(T, 0), D=np.asarray(ROD.D)[None].repeat(T, 0),
        energy=np.arange(T) + 1.0, kinetic_energy=np.zeros(T), step=np.arange(T), ds=ROD.ds, closed=True,
    )  # fmt: skip
    return jax.tree.map(lambda x: np.stack([np.asarray(x) * (1 + b) for b in range(B)]), tr)


def test_save_ensemble_never_overwrites_without_overwrite(tmp_path):
    ens = _ensemble()
    path = jaxrod.io.save_ensemble(tmp_path / "ens.h5", ens, {"a1": [1.0, 2.0]})
    before = path.read_bytes()
    other = jax.tree.map(lambda x: 3 * x, ens)
    with pytest.raises(FileExistsError, match=r"save_ensemble: path = .*ens\.h5 exists; pass overwrite=True"):
        jaxrod.io.save_ensemble(path, other, {"a1": [5.0, 6.0]})
    assert path.read_bytes() == before  # untouched, byte for byte
    # Any existing file, not only an ensemble: a notes file is not replaced either.
    notes = tmp_path / "notes.h5"
    notes.write_text("my notes")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        jaxrod.io.save_ensemble(notes, ens, {})
    assert notes.read_text() == "my notes"
    # With overwrite=True the new ensemble replaces it: read back exactly (float64 stored as float64).
    jaxrod.io.save_ensemble(path, other, {"a1": [5.0, 6.0]}, overwrite=True)
    back, values = jaxrod.io.load_ensemble(path)
    np.testing.assert_array_equal(back.X, other.X)
    np.testing.assert_array_equal(values["a1"], [5.0, 6.0])


def test_refused_inputs_leave_no_file(tmp_path):
    """Every check runs before the file is made: a refused call leaves nothing on disk."""
    ens = _ensemble()
    calls = [
        lambda p: jaxrod.io.save_ensemble(p, ens, {"a1": [1.0, 2.0, 3.0]}),  # one value too many
        lambda p: jaxrod.io.save_ensemble(p, ens, {}, {"rod.ds": 1.0}),  # a reserved attribute
        lambda p: jaxrod.io.save_ensemble(p, ens.member(0), {}),  # one run, not an ensemble
        lambda p: jaxrod.simulate(DRY, 0.01, 0.001, out=p, attrs={"run.dt": 0.5}, progress=False),
        lambda p: jaxrod.simulate(DRY, 0.01, 0.001, out=p, attrs={"huge": np.zeros(20_000)}, progress=False),
        lambda p: jaxrod.io.Writer(p, DRY, {"fluid.drag": 2.0}),  # the writer checks again
    ]
    for k, call in enumerate(calls):
        p = tmp_path / f"f{k}.h5"
        with pytest.raises((ValueError, TypeError)):
            call(p)
        assert not p.exists(), k


def test_files_of_the_other_kind_are_named(tmp_path):
    run = _run_file(tmp_path / "run.h5")
    ens = jaxrod.io.save_ensemble(tmp_path / "ens.h5", _ensemble(), {})
    with pytest.raises(
        FileFormatError, match=r"is an ensemble file \(jaxrod\.io\.save_ensemble\); read it with"
    ):
        jaxrod.load(ens)
    with pytest.raises(FileFormatError, match=r"is the file of one run \(jaxrod\.simulate\)"):
        jaxrod.io.load_ensemble(run)
    # Each reader of a run's file names the ensemble file: none fails inside NumPy or h5py.
    for call in (jaxrod.io.read_restart, jaxrod.io.write_xdmf, jaxrod.io.velocity):
        with pytest.raises(FileFormatError, match="is an ensemble file"):
            call(ens)
    # The readers of any HDF5 file read both.
    assert jaxrod.io.datasets(ens)["rod/X"][0] == (2, 3, 12, 3)
    assert jaxrod.io.attributes(run)["rod.M"] == 12


def test_a_foreign_file_from_another_version_says_so(tmp_path):
    path = tmp_path / "old.h5"
    with h5py.File(path, "w") as f:
        f["positions"] = np.zeros((2, 3))
        f.attrs["jaxrod.version"] = "0.0.1"
    with pytest.raises(FileFormatError) as e:
        jaxrod.load(path)
    msg = str(e.value)
    assert "not one written by jaxrod.simulate" in msg and "jaxrod 0.0.1 wrote it" in msg, msg
    assert f"this is jaxrod {jaxrod.__version__}" in msg and "\n" not in msg


def _plain(v) -> bool:
    """Whether `v` is built of plain Python values only (no NumPy scalar or array)."""
    if isinstance(v, list):
        return all(_plain(x) for x in v)
    return type(v) in (bool, int, float, complex, str) or v is None


def test_attributes_are_plain_python(tmp_path):
    run = _run_file(tmp_path / "run.h5", attrs={"note": "hello", "weights": np.array([1, 2]), "flag": True})
    a = jaxrod.io.attributes(run)
    bad = {k: type(v).__name__ for k, v in a.items() if not _plain(v)}
    assert not bad, bad
    # The values as written, of the Python type of their kind.
    assert a["rod.M"] == 12 and type(a["rod.M"]) is int
    assert a["rod.closed"] is True and a["scene.couples"] is True and a["flag"] is True
    assert type(a["rod.ds"]) is float and a["rod.ds"] == float(ROD.ds)
    assert a["moduli.a"] == [1.0, 1.5, 0.8] and a["moduli.b"] == [2.0, 2.0, 3.0]
    assert a["fluid.drag"] == 0.7 and a["dtype"] == "float64" and a["note"] == "hello"
    assert a["weights"] == [1, 2] and a["terms.count"] == 1 and a["terms.0.kind"] == "Tether"
    # An array of one entry stays a list (its shape kept): the points of a one-point tether.
    assert a["terms.0.points"] == [3] and a["terms.0.targets"] == [[0.5, 0.0, 0.2]]
    # A file of several rods: the groups' attributes too.
    two = jaxrod.Scene((ROD, jaxrod.straight(6, 1.0)), M, jaxrod.Dry())
    with jaxrod.io.Writer(tmp_path / "two.h5", two) as w:
        f = _frames(ROD)
        w.append(
            {**f, "X": (f["X"][0], np.zeros((2, 7, 3))), "D": (f["D"][0], np.tile(np.eye(3), (2, 6, 1, 1)))}
        )
    b = jaxrod.io.attributes(tmp_path / "two.h5")
    assert all(_plain(v) for v in b.values())
    assert b["scene.rods"] == 2 and b["rods/1/M"] == 6 and b["rods/1/closed"] is False


def test_user_attributes_cannot_replace_jaxrods(tmp_path):
    """`simulate(attrs=...)` once replaced `run.dt` and the file then loaded as damaged (t ≠ step·dt):
    now every name jaxrod writes, and its namespaces, are refused, naming the key; others are kept."""
    for key in ("run.dt", "run.t1", "rod.ds", "moduli.a", "fluid.mu", "scene.kind", "terms.count", "dtype",
                "jaxrod.version", "jax.version", "rods/0/ds"):  # fmt: skip
        with pytest.raises(ValueError, match=rf"simulate: attrs\['{key}'\] would replace an attribute"):
            jaxrod.io.check_attrs({key: 1.0})
    ok = {"run_note": "x", "config": "{}", "command": "jaxrod run relax", "my.rod.length": 2.0}
    assert jaxrod.io.check_attrs(ok) == ok
    # What HDF5 cannot store is refused before the file exists, naming the key.
    for value, exc in ((["a", "b"], TypeError), (2**70, ValueError), (np.zeros(20_000), ValueError)):
        with pytest.raises(exc, match=r"simulate: attrs\['x'\]"):
            jaxrod.io.check_attrs({"x": value})


def test_output_paths(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("a file")
    with pytest.raises(NotADirectoryError, match=r"afile is a file, not a folder"):
        jaxrod.io.check_output(afile / "x.h5", False)
    with pytest.raises(NotADirectoryError, match=r"afile is a file, not a folder"):
        jaxrod.io.check_output(afile / "deeper" / "x.h5", False)
    with pytest.raises(FileNotFoundError, match=r"does not exist: .*/missing$"):
        jaxrod.io.check_output(tmp_path / "missing" / "x.h5", False)
    with pytest.raises(IsADirectoryError, match="is a directory"):
        jaxrod.io.check_output(tmp_path, False)
    for name, got in (("run.xdmf", "the suffix '.xdmf'"), ("run", "no suffix")):
        with pytest.raises(ValueError, match=rf"must end in \.h5 or \.hdf5 .*; got {got}"):
            jaxrod.io.check_output(tmp_path / name, False)
    for name in ("run.h5", "run.hdf5", "RUN.H5"):
        assert jaxrod.io.check_output(tmp_path / name, False) == tmp_path / name


def test_write_xdmf_replaces_only_an_xdmf_file(tmp_path):
    run = _run_file(tmp_path / "run.h5")
    before = run.read_bytes()
    side = jaxrod.io.write_xdmf(run)
    assert side == tmp_path / "run.xdmf" and side.read_text().startswith("<?xml")
    assert jaxrod.io.write_xdmf(run) == side  # its own sidecar is written anew
    notes = tmp_path / "notes.xdmf"
    notes.write_text("my notes")
    with pytest.raises(FileExistsError, match=r"xdmf_path = .*notes\.xdmf exists and is not an XDMF file"):
        jaxrod.io.write_xdmf(run, notes)
    with pytest.raises(ValueError, match=r"xdmf_path = .*run\.h5 must end in \.xdmf or \.xmf"):
        jaxrod.io.write_xdmf(run, run)
    assert notes.read_text() == "my notes" and run.read_bytes() == before
    # The sidecar, given where a run's file belongs, is named as such.
    with pytest.raises(
        FileFormatError, match=r"is an XDMF file .*; read the HDF5 file it points to, .*run\.h5"
    ):
        jaxrod.load(side)
