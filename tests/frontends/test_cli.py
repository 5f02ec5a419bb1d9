"""The `jaxrod` command line (run, resume, info, plot, presets), the config schema of `jaxrod.presets`,
and the Michell demo at a small size.

Every real run uses the `relax` preset with 32 nodes, dt = 0.001 and a frame every 1000 steps, so that
they all share one compiled chunk."""

import json
import os
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest

import jaxrod
from jaxrod import presets
from jaxrod.frontends import cli

RELAX = ["relax", "--set", "nodes=32", "--set", "dt=0.001", "--set", "save_every=1000"]


def error_line(capsys, rc, *names) -> str:
    """The one line on stderr of a failed command; checks the status and that it names `names`."""
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert rc == 2, cap.err
    assert len(lines) == 1 and "Traceback" not in cap.err, cap.err
    for name in names:
        assert name in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """An uninterrupted run to t = 4 (5 frames)."""
    out = tmp_path_factory.mktemp("full") / "full.h5"
    assert cli.main(["run", *RELAX, "--set", "t1=4", "--out", str(out), "--no-progress"]) == 0
    return out


def assert_same_run(a, b):
    ta, tb = jaxrod.load(a), jaxrod.load(b)
    assert len(ta) == len(tb) == 5
    np.testing.assert_allclose(tb.t, ta.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tb.X, ta.X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tb.D, ta.D, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tb.energy, ta.energy, rtol=1e-12)


def test_presets_build_the_issue_scenes():
    """`michell` is IBAMR ex4's twisted ring in Navier–Stokes (every number of the issue)."""
    cfg = presets.config("michell")
    want = dict(length=10.0, rho=1.0, mu=0.01, n=64, nodes=200, radius=2.5, a=0.3, a3=0.2, b=54.0, twist=5)
    assert {k: cfg[k] for k in want} == want and cfg["dt"] == 0.01 and cfg["t1"] == 100.0
    scene = presets.build(presets.config("michell", n=16, nodes=48))
    assert scene.kind == "navier-stokes" and scene.fluid.grid.n == 16 and scene.rod.n_triads == 48
    assert presets.build(presets.config("michell-stokes", n=16, nodes=48)).kind == "stokes"
    assert presets.build(presets.config("relax")).kind == "dry"
    helix = presets.build(presets.config("helix"))
    assert not helix.rod.closed and float(helix.moduli.kappa[0]) == 1.0
    with pytest.raises(ValueError, match="unknown config key"):
        presets.config("michell", nope=1)
    with pytest.raises(ValueError, match="unknown preset"):
        presets.config("nope")


def test_schema_covers_the_presets():
    """Every key has a type, a default (b3: none, it follows b) and a meaning; each preset holds only
    keys that apply to it; a model or shape override drops the preset's keys that no longer apply and
    fills in the new ones."""
    assert set(presets.KEYS) >= set(presets.EX4) | {"drag", "rotational_drag", "rod_length", "b3"}
    for key in presets.KEYS.values():
        assert key.type in (int, float, bool, str) and key.meaning
        if key.default is not None:
            assert key.check(key.default) == key.default
    for name, cfg in presets.PRESETS.items():
        assert presets.config(name) == cfg, name
        assert all(presets.KEYS[k].applies(cfg["model"], cfg["shape"]) for k in cfg), name
    assert "rho" not in presets.config("michell-stokes") and "n" not in presets.config("relax")
    stokes = presets.config("michell", model="stokes")
    assert "rho" not in stokes and stokes["mu"] == 0.01
    dry = presets.config("michell", model="dry")
    assert dry["drag"] == 1.0 and "mu" not in dry and "couples" not in dry
    open_rod = presets.config("relax", shape="straight")
    assert open_rod["rod_length"] == 8.0 and "radius" not in open_rod
    cfg = presets.config("relax", b=20, nodes=np.int64(16))
    assert type(cfg["b"]) is float and type(cfg["nodes"]) is int


@pytest.mark.parametrize(
    "preset, key, value",
    [
        ("relax", "nodes", 16.5),
        ("relax", "nodes", "16"),
        ("relax", "nodes", "abc"),
        ("relax", "nodes", True),
        ("relax", "nodes", 2),
        ("relax", "twist", 1.5),
        ("michell", "n", 30.0),
        ("michell", "n", 15),
        ("michell", "mu", 0.0),
        ("michell", "mu", -1.0),
        ("michell", "mu", "abc"),
        ("michell", "mu", float("nan")),
        ("michell", "mu", float("inf")),
        ("michell", "kappa1", float("inf")),
        ("relax", "dt", 0.0),
        ("relax", "t1", -1.0),
        ("relax", "save_every", 0),
        ("michell", "couples", "maybe"),
        ("michell", "couples", 2),
        ("michell", "kernel", "gauss"),
        ("relax", "method", "euler"),
        ("michell-stokes", "rho", 1.0),  # a key that does not apply to the model
        ("michell", "drag", 1.0),
        ("relax", "mu", 0.1),
        ("relax", "rod_length", 4.0),  # nor to the shape
        ("helix", "radius", 1.0),
        ("helix", "twist", 1),
        ("michell", "radius", 5.0),  # outside the box
    ],
)
def test_config_rejects(preset, key, value):
    with pytest.raises(presets.ConfigError, match=key) as e:
        presets.config(preset, **{key: value})
    assert e.value.key == key and "\n" not in str(e.value)


def test_check_run():
    """The run keys against each other (`run` and the CLI check them; `config` and `build` do not, as a
    scene built from a config need not be run to its t1)."""
    assert presets.check_run(presets.config("relax")) == 50000
    for cfg, key in [
        (presets.config("michell", method="rkc"), "method"),  # the explicit step only, for NS
        (presets.config("relax", dt=0.3), "dt"),  # t1/dt = 66.67 steps
    ]:
        with pytest.raises(presets.ConfigError, match=key) as e:
            presets.check_run(cfg, given=(key,))
        assert e.value.key == key


def test_set_parses_with_the_key_type():
    keys = presets.KEYS
    assert keys["nodes"].parse("16") == 16 and keys["mu"].parse("1e-3") == 1e-3
    assert keys["mu"].parse("2") == 2.0 and type(keys["mu"].parse("2")) is float
    assert [keys["couples"].parse(t) for t in ("true", "FALSE", "yes", "No", "1", "0")] == [
        True,
        False,
        True,
        False,
        True,
        False,
    ]
    for key, text in [("twist", "1.5"), ("nodes", "1e2"), ("mu", "nan"), ("mu", "inf"), ("couples", "maybe")]:
        with pytest.raises(presets.ConfigError, match=f"{key} must be .*got {text}"):
            keys[key].parse(text)
    with pytest.raises(presets.ConfigError, match="nodes"):
        presets.build({**presets.config("relax"), "nodes": 16.5})  # no int() truncation


@pytest.mark.parametrize(
    "source, item, names",
    [
        ("relax", "twist=1.5", ["--set twist=1.5", "twist must be an integer", "got 1.5"]),
        ("relax", "nodes=16.5", ["--set nodes=16.5", "nodes must be an integer ≥ 3", "got 16.5"]),
        ("michell", "couples=maybe", ["--set couples=maybe", "true", "got maybe"]),
        ("michell-stokes", "rho=1", ["--set rho=1", "rho", "'stokes'"]),
        ("relax", "nodez=16", ["--set nodez=16", "unknown config key 'nodez'", "nodes"]),
        ("relax", "dt=abc", ["--set dt=abc", "dt must be a finite number > 0"]),
        ("relax", "t1=nan", ["--set t1=nan", "t1"]),
        ("relax", "dt=0.3", ["--set dt=0.3", "t1/dt"]),
        ("relax", "nodes", ["--set nodes", "KEY=VALUE"]),
        ("nope", "nodes=3", ["'nope'", "relax"]),
    ],
)
def test_run_set_errors_are_one_line(tmp_path, capsys, source, item, names):
    out = tmp_path / "x.h5"
    rc = cli.main(["run", source, "--set", item, "--out", str(out)])
    assert error_line(capsys, rc, *names).startswith("jaxrod run: ")
    assert not out.exists()


@pytest.mark.parametrize(
    "name, content, names",
    [
        ("missing.toml", None, ["missing.toml", "does not exist"]),
        ("folder.toml", "dir", ["folder.toml", "directory"]),
        ("bad.toml", "nodes = \n", ["bad.toml", "not valid TOML"]),
        ("table.toml", 'preset = "relax"\n[fluid]\nmu = 1\n', ["table.toml", "[fluid]", "flat table"]),
        ("preset.toml", 'preset = "nope"\n', ["preset.toml", "preset must be one of", "'nope'"]),
        ("latin1.toml", b"nodes = 3 # \xe9\n", ["latin1.toml", "UTF-8"]),
        (
            "float.toml",
            'preset = "relax"\nnodes = 16.0\n',
            ["float.toml", "nodes must be an integer", "16.0"],
        ),
        ("stokes.toml", 'preset = "michell-stokes"\nrho = 1.0\n', ["stokes.toml", "rho"]),
    ],
)
def test_toml_errors_name_the_file(tmp_path, capsys, name, content, names):
    path = tmp_path / name
    if content == "dir":
        path.mkdir()
    elif isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    rc = cli.main(["run", str(path), "--out", str(tmp_path / "x.h5")])
    error_line(capsys, rc, *names)


def test_version_presets_and_help_list_every_key(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"jaxrod {jaxrod.__version__}"
    assert cli.main(["presets"]) == 0
    listing = capsys.readouterr().out
    assert cli.main(["run", "--help"]) == 0
    helptext = capsys.readouterr().out
    for text in (listing, helptext):
        rows = {line.split()[0]: line for line in text.splitlines() if line.split()}
        for key in presets.KEYS.values():
            row = rows[key.name]
            assert key.type.__name__ in row or (key.type is str and "choice" in row), row
            assert key.meaning in row, row
            default = "= b" if key.default is None else str(key.default).lower()
            assert default in row.lower(), row
    for name in presets.PRESETS:
        assert name in listing
    assert cli.main(["presets", "helix"]) == 0
    text = capsys.readouterr().out
    assert tomllib.loads(text) == presets.config("helix")


def test_run_info_plot(tmp_path, capsys):
    out = tmp_path / "relax.h5"
    toml = tmp_path / "cfg.toml"
    toml.write_text('preset = "relax"\nt1 = 4\ndt = 0.001\nsave_every = 1000\nnodes = 32\n')
    assert cli.main(["run", str(toml), "--set", "twist=1", "--out", str(out), "--no-progress"]) == 0
    attrs = jaxrod.io.attributes(out)
    assert "--set twist=1" in attrs["command"]
    stored = json.loads(attrs["config"])
    assert stored == presets.config("relax", t1=4.0, dt=0.001, save_every=1000, nodes=32, twist=1)
    assert type(stored["t1"]) is float and type(stored["nodes"]) is int and "rho" not in stored
    tr = jaxrod.load(out)
    assert len(tr) == 5 and np.all(np.diff(tr.energy) < 0)  # Dry relaxation: gradient flow
    assert cli.main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "scene.kind" in text and "/rod/X" in text and "(5, 32, 3)" in text
    assert cli.main(["plot", str(out), "--frames", "2", "--gif"]) == 0
    for suffix in ("_snapshots.png", "_series.png", ".gif"):
        assert (tmp_path / f"relax{suffix}").stat().st_size > 1000


def test_force_and_output_checks(tmp_path, capsys, full):
    out = tmp_path / "run.h5"
    out.write_bytes(b"an earlier file")
    before = out.stat().st_mtime_ns
    rc = cli.main(["run", *RELAX, "--set", "t1=2", "--out", str(out), "--no-progress"])
    error_line(capsys, rc, "--out", str(out), "exists", "--force")
    assert out.read_bytes() == b"an earlier file" and out.stat().st_mtime_ns == before
    rc = cli.main(["run", *RELAX, "--out", str(tmp_path / "no" / "run.h5")])
    error_line(capsys, rc, "--out", str(tmp_path / "no"), "does not exist")
    rc = cli.main(["run", *RELAX, "--out", str(tmp_path)])
    error_line(capsys, rc, "--out", "directory")
    # --force overwrites; the run to t = 2 is then extended to the full run's t = 4
    assert cli.main(["run", *RELAX, "--set", "t1=2", "--out", str(out), "--force", "--no-progress"]) == 0
    assert len(jaxrod.load(out)) == 3
    rc = cli.main(["resume", str(out), "--t1", "1"])
    error_line(capsys, rc, "--t1", "t = 2")
    assert cli.main(["resume", str(out), "--t1", "4", "--no-progress"]) == 0
    assert_same_run(full, out)
    attrs = jaxrod.io.attributes(out)
    assert float(attrs["run.t1"]) == 4.0 and json.loads(attrs["config"])["t1"] == 4.0


def test_resume_after_interrupt(tmp_path, capsys, monkeypatch, full):
    """Ctrl-C during a run: one line naming the file, status 130; `jaxrod resume` then ends in the state of
    the uninterrupted run."""
    out = tmp_path / "cut.h5"
    append = jaxrod.io.Writer.append
    calls = []

    def interrupted(self, chunk):
        append(self, chunk)
        calls.append(1)
        if len(calls) == 2:  # the initial frame and the first chunk are written
            raise KeyboardInterrupt

    monkeypatch.setattr(jaxrod.io.Writer, "append", interrupted)
    rc = cli.main(["run", *RELAX, "--set", "t1=4", "--out", str(out), "--no-progress"])
    monkeypatch.undo()
    err = capsys.readouterr().err.strip()
    assert rc == 130 and err == (
        f"jaxrod run: interrupted; the frames written so far are in {out} (jaxrod resume {out} continues)"
    )
    assert 2 <= len(jaxrod.load(out)) < 5
    assert cli.main(["resume", str(out), "--no-progress"]) == 0
    assert_same_run(full, out)
    assert cli.main(["resume", str(out)]) == 0
    assert "complete" in capsys.readouterr().out


def test_resume_and_read_errors(tmp_path, capsys):
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f.attrs["dtype"] = "float64"
    rc = cli.main(["resume", str(plain)])
    error_line(capsys, rc, str(plain), "'config'", "jaxrod run", "jaxrod.simulate", "resume=path")
    text = tmp_path / "notes.h5"
    text.write_text("not HDF5")
    for command in ("resume", "info", "plot"):
        for path, what in ((text, "not a readable HDF5 file"), (tmp_path / "missing.h5", "does not exist")):
            rc = cli.main([command, str(path)])
            assert error_line(capsys, rc, str(path), what).startswith(f"jaxrod {command}: ")
    for frames in ("0", "-1", "two"):
        rc = cli.main(["plot", str(text), "--frames", frames])
        err = capsys.readouterr().err
        assert rc == 2 and "--frames" in err and "Traceback" not in err
    rc = cli.main(["resume", str(plain), "--t1", "inf"])
    assert rc == 2 and "--t1" in capsys.readouterr().err


def test_error_statuses(monkeypatch, capsys):
    """A non-finite run: status 1, one line; a bug: one line `internal error`, status 1, or the traceback
    with JAXROD_DEBUG=1."""

    def blow_up(args):
        raise jaxrod.NonFiniteError("simulate: the state turned non-finite at step 45 (t = 0.9)")

    def bug(args):
        raise RuntimeError("something\nbroke")

    monkeypatch.setattr(cli, "info", blow_up)
    assert cli.main(["info", "x.h5"]) == 1
    assert (
        capsys.readouterr().err == "jaxrod info: simulate: the state turned non-finite at step 45 (t = 0.9)\n"
    )
    monkeypatch.setattr(cli, "info", bug)
    monkeypatch.delenv("JAXROD_DEBUG", raising=False)
    assert cli.main(["info", "x.h5"]) == 1
    err = capsys.readouterr().err
    assert (
        err.startswith("jaxrod info: internal error: RuntimeError: something broke") and err.count("\n") == 1
    )
    monkeypatch.setenv("JAXROD_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["info", "x.h5"])


def test_exit_status_of_the_process(tmp_path):
    out = tmp_path / "x.h5"
    cmd = [sys.executable, "-m", "jaxrod", "run", "relax", "--set", "twist=1.5", "--out", str(out)]
    p = subprocess.run(
        cmd, capture_output=True, text=True, env={**os.environ, "JAXROD_DEBUG": ""}, timeout=300
    )
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr == "jaxrod run: --set twist=1.5: twist must be an integer (got 1.5)\n"
    assert not out.exists()


def test_michell_demo_small(tmp_path, capsys):
    from jaxrod.frontends.demo import main

    s = main(
        [
            "--out",
            str(tmp_path),
            "--n",
            "16",
            "--nodes",
            "48",
            "--t1",
            "1",
            "--save-every",
            "20",
            "--no-progress",
        ]
    )
    assert s["frames"] == 6 and s["excess_twist_turns"] == 5.0
    assert abs(s["michell_threshold_turns"] - 3**0.5 * 1.5) < 1e-12
    assert s["energy_final"] < s["energy_initial"]
    assert (tmp_path / "michell.h5").exists() and (tmp_path / "michell.xdmf").exists()
    assert "growth rate" in capsys.readouterr().out


def test_help_presets_and_version_import_no_jax():
    """`jaxrod --help`, `run --help`, `presets`, `presets NAME` and `--version` answer without importing JAX
    or NumPy (issue 28: they must answer at once; scripts/bench/bench_startup.py times them). A fact of
    the process's `sys.modules`, in a fresh interpreter with this tree's jaxrod."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    code = (
        "import contextlib, io, json, sys\n"
        "from jaxrod.frontends import cli\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    rcs = [cli.main(a) for a in (['--help'], ['run', '--help'], ['presets'], ['presets', 'helix'],"
        " ['--version'])]\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('jax', 'jaxlib', 'numpy', 'equinox'))\n"
        "print(json.dumps([rcs, heavy, 'Config keys' in out.getvalue(), cli.__file__]))"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (root, os.environ.get("PYTHONPATH"))))}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    rcs, heavy, listed, where = json.loads(p.stdout.strip().splitlines()[-1])
    assert where.startswith(root)  # this tree's command line, not an installed one
    assert rcs == [0, 0, 0, 0, 0] and listed
    assert heavy == [], f"--help/presets/--version imported {heavy[:5]}"


def test_schema_names_the_library_choices():
    """The CLI's method strings and kernels, spelt out in `schema` so that it needs no JAX, are the
    library's: the stepper aliases and the delta kinds."""
    from jaxrod.coupling.delta import KINDS
    from jaxrod.frontends import schema
    from jaxrod.integrate.engine import ALIASES

    assert schema.METHODS == tuple(ALIASES)
    assert schema.KINDS == KINDS


def test_presets_name_prints_the_resolved_config(capsys):
    """`jaxrod presets NAME` prints each preset's config without building a rod: the same TOML as the full
    check `presets.config(NAME)`, which `tomllib` reads back to the same config."""
    for name in presets.PRESETS:
        assert cli.main(["presets", name]) == 0
        text = capsys.readouterr().out
        assert text.split("\n", 1)[1] == presets.as_toml(presets.config(name))
        assert tomllib.loads(text) == presets.config(name)


@pytest.mark.parametrize("error", ["StabilityError", "NonFiniteError"])
def test_a_failed_run_is_one_line_with_status_1(tmp_path, monkeypatch, capsys, error):
    """A run stopped as unstable (`jaxrod.StabilityError`) or non-finite: one line on stderr naming the
    file that keeps the frames before it, status 1 (EXIT_FAILED). The run is replaced by one that writes
    the file and raises, as `simulate` does."""
    out = tmp_path / "x.h5"
    kept = f"; the frames before it are in {out}" if error == "NonFiniteError" else ""

    def stopped(cfg, path, **kwargs):
        path.write_bytes(b"")
        raise getattr(jaxrod, error)(f"simulate: unstable at step 12 (t = 0.12){kept}.")

    monkeypatch.setattr(presets, "run", stopped)
    rc = cli.main(["run", *RELAX, "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == cli.EXIT_FAILED == 1 and err.count("\n") == 1 and "Traceback" not in err
    # the file named once: added to a message that lacks it, else the message as it is
    tail = f"; the frames before it are in {out}" + ("." if kept else "")
    assert err == f"jaxrod run: simulate: unstable at step 12 (t = 0.12){tail}\n"
