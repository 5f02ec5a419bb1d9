"""Output files that are never lost and runs that resume only what they can continue exactly
(`jaxrod.simulate(out=..., resume=...)`, `jaxrod.io`).

The facts asserted: a mismatching file raises `ResumeError` naming the attribute and both values; a
resumed run reaches the uninterrupted run's final state to round-off (the same deterministic steps); a
damaged file gives its complete frames and never frames of zeros, and a file cut short is refused as a
whole; an existing output is never overwritten unless asked; the frames reach the file in calls of
about `FLUSH_SECONDS` without changing the result.
"""

import shutil
import warnings

import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jaxrod.io import DamagedFileWarning, FileFormatError, ResumeError

import jaxrod
from jaxrod.integrate import simulation as integrate
from jaxrod.scene import centered

L, N = 4.0, 8
MODULI = jaxrod.Moduli([1.0, 1.0, 0.8], 10.0)
DT, T1, EVERY = 0.002, 0.2, 10  # 100 steps, 11 frames; Dry: stable_dt = 4.6e-3 for these moduli


def rod(nodes=16, radius=1.0, amp=0.1, dtype=None):
    return jaxrod.ring(nodes, radius, 1, perturbation=(2, amp), dtype=dtype)


def dry(**kw):
    return jaxrod.Scene(rod(**kw), MODULI, jaxrod.Dry(1.0, 1.0))


def stokes(mu=1.0, n=N, width=None, kind="peskin4", couples=True):
    g = jaxrod.Grid(n, L)
    delta = jaxrod.Delta(width or g.h, kind)
    return jaxrod.Scene(centered(rod(), L), MODULI, jaxrod.Stokes(g, mu, delta), couples=couples)


@pytest.fixture(scope="module")
def dry_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("resume") / "dry.h5"
    jaxrod.simulate(dry(), T1, DT, save_every=EVERY, out=path, progress=False)
    return path


@pytest.fixture(scope="module")
def stokes_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("resume") / "stokes.h5"
    jaxrod.simulate(stokes(), 0.02, 0.002, save_every=5, out=path, progress=False)
    return path


def _copy(path, tmp_path, name="copy.h5"):
    dst = tmp_path / name
    shutil.copy(path, dst)
    return dst


# Each case changes one thing of the run or the scene; the error must name the attribute and show both
# values as the file and this run hold them.
DRY_MISMATCHES = [
    ("run.dt", lambda: (dry(), T1, 0.001, {}), "0.002", "0.001"),
    ("run.save_every", lambda: (dry(), T1, DT, {"save_every": 5}), "10", "5"),
    ("run.method", lambda: (dry(), T1, DT, {"method": "rkc"}), "'midpoint'", "'rkc'"),
    ("rod.M", lambda: (dry(nodes=20), T1, DT, {}), "16", "20"),
    ("rod.ds", lambda: (dry(radius=1.1), T1, DT, {}), "0.39269908", "0.43196898"),
    ("moduli.a", lambda: (jaxrod.set_parameter(dry(), "a3", 0.9), T1, DT, {}), "0.8", "0.9"),
    ("moduli.b", lambda: (jaxrod.set_parameter(dry(), "b", 12.0), T1, DT, {}), "10.0", "12.0"),
    ("moduli.kappa", lambda: (jaxrod.set_parameter(dry(), "kappa3", 0.1), T1, DT, {}), "0.0", "0.1"),
    ("fluid.drag", lambda: (jaxrod.set_parameter(dry(), "drag", 2.0), T1, DT, {}), "1", "2"),
    (
        "dtype",
        lambda: (jaxrod.Scene(rod(dtype=jnp.float32), MODULI, jaxrod.Dry()), T1, DT, {}),
        "float64",
        "float32",
    ),
    # the initial rods differ: the message gives the largest |ΔX| between the two, computed here apart
    (
        "initial rod.X",
        lambda: (dry(amp=0.12), T1, DT, {}),
        "the file's frame 0",
        f"max difference {np.abs(np.asarray(rod(amp=0.12).X) - np.asarray(rod().X)).max():.3g}",
    ),
    ("scene.kind", lambda: (stokes(), T1, DT, {}), "'dry'", "'stokes'"),
]


@pytest.mark.parametrize(
    "attr, make, file_value, run_value", DRY_MISMATCHES, ids=[c[0] for c in DRY_MISMATCHES]
)
def test_resume_mismatch_names_attribute_and_values(dry_file, tmp_path, attr, make, file_value, run_value):
    path = _copy(dry_file, tmp_path)
    before = path.read_bytes()
    scene, t1, dt, kw = make()
    with pytest.raises(ResumeError) as info:
        jaxrod.simulate(
            scene, t1, dt, resume=path, progress=False, check_dt="off", **{"save_every": EVERY, **kw}
        )
    msg = str(info.value)
    assert attr.split()[-1] in msg and file_value in msg and run_value in msg, msg
    assert path.read_bytes() == before  # a refused resume leaves the file as it was


STOKES_MISMATCHES = [
    ("fluid.mu", lambda: stokes(mu=2.0), "1", "2"),
    ("fluid.n", lambda: stokes(n=12), "8", "12"),
    ("fluid.delta.width", lambda: stokes(width=2 * L / N), "0.5", "1"),
    ("fluid.delta.kind", lambda: stokes(kind="cosine"), "'peskin4'", "'cosine'"),
    ("scene.couples", lambda: stokes(couples=False), "True", "False"),
]


@pytest.mark.parametrize(
    "attr, make, file_value, run_value", STOKES_MISMATCHES, ids=[c[0] for c in STOKES_MISMATCHES]
)
def test_resume_mismatch_of_the_fluid(stokes_file, tmp_path, attr, make, file_value, run_value):
    path = _copy(stokes_file, tmp_path)
    with pytest.raises(ResumeError) as info:
        jaxrod.simulate(make(), 0.02, 0.002, save_every=5, resume=path, progress=False, check_dt="off")
    msg = str(info.value)
    assert attr in msg and f"file {file_value}" in msg and f"this run {run_value}" in msg, msg


def test_resume_t1_before_the_last_frame(dry_file, tmp_path):
    path = _copy(dry_file, tmp_path)
    with pytest.raises(ResumeError, match=r"t1 = 0.1 is before the last frame .* \(t = 0.2\)"):
        jaxrod.simulate(dry(), 0.1, DT, save_every=EVERY, resume=path, progress=False)


def test_resume_extends_a_finished_run_exactly(dry_file, tmp_path):
    """Resuming a finished run with a later t1 appends the frames of the uninterrupted longer run (the
    same deterministic steps: equal to round-off, 1e-13 of |X| ~ 1) and records the new t1."""
    path = _copy(dry_file, tmp_path)
    resumed = jaxrod.simulate(dry(), 2 * T1, DT, save_every=EVERY, resume=path, progress=False)
    full = jaxrod.simulate(dry(), 2 * T1, DT, save_every=EVERY, progress=False)
    assert len(resumed) == len(full) == 21
    np.testing.assert_array_equal(resumed.step, full.step)
    np.testing.assert_allclose(resumed.X, full.X, rtol=0, atol=1e-13)
    np.testing.assert_allclose(resumed.D, full.D, rtol=0, atol=1e-13)
    assert jaxrod.io.attributes(path)["run.t1"] == 2 * T1


def _zero_tail(path, frames):
    """Damage the last `frames` frames as a lost chunk does: they read back as the fill value (here
    written explicitly as NaN, the fill value of the frame datasets)."""
    with h5py.File(path, "r+", libver="latest") as f:
        assert f["rod/X"].fillvalue != f["rod/X"].fillvalue  # NaN: lost chunks never read as zeros
        f["rod/X"][-frames:] = np.nan


def test_damaged_file_loads_only_complete_frames(dry_file, tmp_path):
    path = _copy(dry_file, tmp_path)
    _zero_tail(path, 3)
    with pytest.warns(DamagedFileWarning, match=r"damaged: frame 8 of 11 .*using the 8 complete frames"):
        tr = jaxrod.load(path)
    assert len(tr) == 8 and np.all(np.isfinite(tr.X))
    good = jaxrod.load(dry_file)
    np.testing.assert_array_equal(tr.X, good.X[:8])


def test_damaged_file_resumes_from_the_last_complete_frame(dry_file, tmp_path):
    """The resumed run continues from the last complete frame before the damage and ends where the
    uninterrupted run ends (round-off, 1e-13); the file is whole again afterwards."""
    path = _copy(dry_file, tmp_path)
    _zero_tail(path, 4)
    with pytest.warns(DamagedFileWarning, match=r"damaged: frame 7 of 11 .*using the 7 complete frames"):
        assert len(jaxrod.load(path)) == 7  # the damage is there: frames 7 to 10 are lost
    with pytest.warns(DamagedFileWarning):
        resumed = jaxrod.simulate(dry(), T1, DT, save_every=EVERY, resume=path, progress=False)
    full = jaxrod.load(dry_file)
    assert len(resumed) == len(full)
    np.testing.assert_allclose(resumed.X, full.X, rtol=0, atol=1e-13)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DamagedFileWarning)  # no frame of the resumed file is damaged
        repaired = jaxrod.load(path)
    np.testing.assert_allclose(repaired.X, full.X, rtol=0, atol=1e-13)


def test_file_cut_short_is_refused_as_a_whole(dry_file, tmp_path):
    """A file truncated on disk (a copy cut short) is refused by `load` and by `simulate(resume=...)`,
    never read as frames of zeros: the superblock records where the file ends, so the one-line error
    names the file, the bytes that are there and the bytes it had. A refused resume leaves the file as
    it was."""
    size = dry_file.stat().st_size
    resume = lambda p: jaxrod.simulate(dry(), T1, DT, save_every=EVERY, resume=p, progress=False)
    for frac in (0.9, 0.6, 0.3):
        path = _copy(dry_file, tmp_path, f"cut{frac}.h5")
        with open(path, "r+b") as f:
            f.truncate(int(frac * size))
        cut = path.stat().st_size
        assert cut == int(frac * size) < size  # the copy really is cut short
        before = path.read_bytes()
        for call in (jaxrod.load, resume):
            with pytest.raises(FileFormatError) as info:
                call(path)
            msg = str(info.value)
            assert str(path) in msg and f"cut short ({cut} of its {size} bytes are there)" in msg, msg
            assert "\n" not in msg
        assert path.read_bytes() == before


def test_foreign_files_give_one_clear_line(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not hdf5")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.zeros(3)
    for path, kind in ((text, "not a readable HDF5 file"), (other, "not one written by jaxrod.simulate")):
        for call in (jaxrod.load, lambda p: jaxrod.simulate(dry(), T1, DT, resume=p, progress=False)):
            with pytest.raises(FileFormatError) as info:
                call(path)
            assert kind in str(info.value) and str(path) in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(FileNotFoundError, match="no such file"):
        jaxrod.load(tmp_path / "missing.h5")


def test_existing_output_is_not_overwritten(dry_file, tmp_path):
    path = _copy(dry_file, tmp_path)
    text = tmp_path / "notes.txt"
    text.write_text("my notes")
    for p in (path, text):
        before = p.read_bytes()
        with pytest.raises(FileExistsError, match="overwrite=True"):
            jaxrod.simulate(dry(), T1, DT, save_every=EVERY, out=p, progress=False)
        assert p.read_bytes() == before
    tr = jaxrod.simulate(
        jaxrod.set_parameter(dry(), "a3", 0.9),
        T1,
        DT,
        save_every=EVERY,
        out=path,
        overwrite=True,
        progress=False,
    )
    assert len(tr) == 11 and jaxrod.io.attributes(path)["moduli.a"][2] == 0.9


def test_missing_output_folder_is_reported_before_computing(tmp_path, monkeypatch):
    def fail(*a, **k):  # the chunk must not run
        raise AssertionError("computed before checking the output path")

    monkeypatch.setattr(integrate, "_chunk", fail)
    with pytest.raises(FileNotFoundError, match="folder of out"):
        jaxrod.simulate(dry(), T1, DT, out=tmp_path / "no" / "run.h5", progress=False)
    with pytest.raises(IsADirectoryError):
        jaxrod.simulate(dry(), T1, DT, out=tmp_path, progress=False)


@pytest.mark.parametrize("method", ["midpoint", "rkc"])
def test_flush_chunks_do_not_change_the_result(tmp_path, monkeypatch, method):
    """With `FLUSH_SECONDS = 0` every call of the chunk holds one frame, flushed to the file at once
    (one append per frame); the frames equal those of one call for the whole run bit for bit (the
    steps are the same; RKC's power-iteration vector is carried across calls)."""
    appends = []
    original = jaxrod.io.Writer.append
    monkeypatch.setattr(
        jaxrod.io.Writer, "append", lambda self, c: (appends.append(len(c["t"])), original(self, c))
    )
    monkeypatch.setattr(integrate, "FLUSH_SECONDS", 0.0)
    scene = dry()
    small = jaxrod.simulate(
        scene, T1, DT, save_every=EVERY, out=tmp_path / "a.h5", method=method, progress=False
    )
    assert appends == [1] * 11  # frame 0, then one frame per call
    whole = jaxrod.simulate(
        scene, T1, DT, save_every=EVERY, frames_per_chunk=10, method=method, progress=False
    )
    np.testing.assert_array_equal(small.X, whole.X)
    np.testing.assert_array_equal(small.D, whole.D)


def test_grad_through_simulate_points_to_solve():
    scene = dry()
    f = lambda a3: jaxrod.simulate(jaxrod.set_parameter(scene, "a3", a3), T1, DT, progress=False).energy[-1]
    with pytest.raises(TypeError, match="jaxrod.solve"):
        jax.grad(f)(0.8)


def test_ensemble_member_that_blows_up_is_named():
    """Member 1 has b ten times larger, so the explicit Dry step at dt = 2.7× its limit blows up; the
    error names the member, its parameter value, the first non-finite frame's step and the quantity."""
    scene = dry()
    with pytest.raises(jaxrod.NonFiniteError) as info:
        jaxrod.ensemble(scene, {"b": jnp.asarray([10.0, 100.0])}, 0.2, 0.002, save_every=10)
    msg = str(info.value)
    assert "member 1 of 2" in msg and "b = 100.0" in msg and "step" in msg and "rod." in msg, msg
    tr = info.value.trajectory
    assert np.all(np.isfinite(tr.member(0).X))  # the other member is kept, finite


def test_solve_names_the_step_of_blow_up():
    with pytest.raises(
        jaxrod.NonFiniteError, match=r"first non-finite saved frame at step \d+ .*quantity rod\."
    ):
        jaxrod.solve(jaxrod.set_parameter(dry(), "b", 100.0), 0.2, 0.002, save_every=10)


def test_one_dtype_per_scene():
    """A float32 rod with moduli and drags from Python floats is a float32 scene (every leaf); a grid of
    another dtype is refused naming both dtypes."""
    scene = jaxrod.Scene(rod(dtype=jnp.float32), jaxrod.Moduli([1.0, 1.0, 0.8], 10.0), jaxrod.Dry(1.0, 1.0))
    dtypes = {x.dtype for x in jax.tree.leaves(scene) if hasattr(x, "dtype")}
    assert dtypes == {jnp.dtype(jnp.float32)}
    tr = jaxrod.solve(scene, 0.02, 0.002)
    assert tr.X.dtype == tr.energy.dtype == jnp.float32
    g = jaxrod.Grid(N, L)  # float64 under jax_enable_x64
    with pytest.raises(TypeError, match="float32.*float64"):
        jaxrod.Scene(centered(rod(dtype=jnp.float32), L), MODULI, jaxrod.Stokes(g, 1.0))
