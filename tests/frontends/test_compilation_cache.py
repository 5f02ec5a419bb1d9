"""Compile once (issue 19): a second `simulate` of the same structure compiles nothing; a second process
loads its programs from JAX's persistent compilation cache (`jaxrod.enable_compilation_cache`, on by
default in `jaxrod run` and `jaxrod resume`); `--cache-dir`, `JAXROD_CACHE_DIR` and `--no-cache` choose
the folder or switch it off.

Compilations are counted with `jax.monitoring`: every XLA compilation, whether it compiles or loads the
executable from the persistent cache, records one `/jax/core/compile/backend_compile_duration` event with
its duration, and a load from the cache also records `/jax/compilation_cache/cache_hits`
(`jax/_src/interpreters/pxla.py`, `jax/_src/compiler.py`, JAX 0.10). Programs already in a process's
in-memory cache record neither.

tests/conftest.py sets `JAXROD_CACHE_DIR=off` for the whole suite; these tests set it themselves.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.frontends import cli, presets
from jaxrod.integrate import compilation
from jaxrod.scene import centered

COMPILE = "/jax/core/compile/backend_compile_duration"
HITS = "/jax/compilation_cache/cache_hits"
ROOT = Path(__file__).resolve().parents[2]


@contextmanager
def compilations():
    """The XLA compilations in the block: a list of (function name, seconds), filled as they happen."""
    seen = []

    def listener(event, duration, **kw):
        if event == COMPILE:
            seen.append((kw.get("fun_name"), duration))

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        yield seen
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)


@pytest.fixture
def restore_jax_cache():
    """Put JAX's cache options back after a test that enables the cache in this process."""
    saved = compilation._settings()
    yield
    compilation._restore(saved)


def _ring():
    return jaxrod.ring(16, 1.0, 1, perturbation=(2, 0.1))


def _dry(b):
    return jaxrod.Scene(_ring(), jaxrod.Moduli([1.0, 1.0, 0.8], b), jaxrod.Dry())


def _stokes(b, mu):
    fluid = jaxrod.Stokes(jaxrod.Grid(8, 4.0), mu)
    return jaxrod.Scene(centered(_ring(), 4.0), jaxrod.Moduli([1.0, 1.0, 0.8], b), fluid)


# (id, the scene of the first call, of the second (same structure, other parameter values), t1, dt,
# save_every): dt below stable_dt of both (Dry 0.0062 at b = 12, Stokes 2.1), so that simulate's default
# check_dt="warn" runs its stability estimate as in a user's run, and stays quiet.
CASES = [
    ("dry", lambda: _dry(10.0), lambda: _dry(12.0), 0.02, 0.001, 10),
    ("stokes", lambda: _stokes(10.0, 1.0), lambda: _stokes(12.0, 2.0), 0.1, 0.01, 5),
]


@pytest.mark.parametrize(
    "first, second, t1, dt, save_every", [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_second_simulate_of_the_same_structure_compiles_nothing(first, second, t1, dt, save_every, tmp_path):
    """The whole `simulate` path (checks, stability estimate, initial frame, `_init`, the chunk, the HDF5
    writer) compiles nothing when called again with other parameter values: every program is in the
    in-memory caches after the first call. The count is exact (0), not a time."""
    with compilations() as probe:  # the listener sees compilations (a program no test compiles)
        jax.jit(lambda x: x * 3.0625 + 0.5)(jnp.ones(7))
    assert len(probe) >= 1

    run = dict(save_every=save_every, progress=False)
    tr1 = jaxrod.simulate(
        first(), t1, dt, out=tmp_path / "1.h5", **run
    )  # compiles (unless an earlier test did)
    with compilations() as seen:
        tr2 = jaxrod.simulate(second(), t1, dt, out=tmp_path / "2.h5", **run)
    assert seen == [], f"the second simulate compiled {[name for name, _ in seen]}"
    assert len(tr2) == len(tr1) == round(t1 / dt) // save_every + 1
    assert not np.allclose(tr2.X[-1], tr1.X[-1], rtol=0, atol=1e-12)  # the parameters did change the run


# The child process of test_second_process_loads_its_programs_from_the_cache: the command line in-process,
# with listeners that count the compilations and the cache hits and misses; the counts are the last line
# of stdout, as JSON.
CHILD = """
import json, sys
from jax import monitoring
stats = {"compiles": 0, "hits": 0, "misses": 0}
def duration(event, seconds, **kw):
    if event == "/jax/core/compile/backend_compile_duration":
        stats["compiles"] += 1
def count(event, **kw):
    if event == "/jax/compilation_cache/cache_hits":
        stats["hits"] += 1
    elif event == "/jax/compilation_cache/cache_misses":
        stats["misses"] += 1
monitoring.register_event_duration_secs_listener(duration)
monitoring.register_event_listener(count)
from jaxrod.frontends.cli import main
stats["rc"] = main(sys.argv[1:])
print(json.dumps(stats))
"""


def _child(argv, env):
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, *argv], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


# (preset, its settings for a short run): the explicit midpoint step of `relax` (t1 = 0.4: 1000 steps, 3
# frames) and RKC with its start-up in `michell-stokes` (at n = 16 with 48 nodes, 4 steps).
SECOND = [
    ("relax", ["--set", "t1=0.4", "--set", "save_every=500"]),
    pytest.param(
        "michell-stokes",
        ["--set", "n=16", "--set", "nodes=48", "--set", "t1=0.4", "--set", "save_every=2"],
        marks=pytest.mark.slow,  # two processes compiling RKC: ~45 s on 2 cores
    ),
]


@pytest.mark.parametrize("preset, settings", SECOND, ids=["relax", "michell-stokes"])
def test_second_process_loads_its_programs_from_the_cache(preset, settings, tmp_path):
    """Two `jaxrod run` processes of a preset with `JAXROD_CACHE_DIR` in tmp_path. The first finds an
    empty cache: every compilation is a miss, and each compiled program is written to the folder (`jaxrod
    run` caches every program, `min_compile_time_secs = 0`; RKC's step holds no host callback, which JAX
    would not cache), one entry per compilation, the chunk's among them. The second compiles the same
    programs and loads each of them: as many hits as compilations, no miss, nothing new written. Counts,
    not times: what a load saves is measured by scripts/bench/bench_compile.py."""
    cache = tmp_path / "cache"
    env = {**os.environ, "JAXROD_CACHE_DIR": str(cache)}
    argv = ["run", preset, *settings, "--no-progress"]
    first = _child([*argv, "--out", str(tmp_path / "1.h5")], env)
    entries = sorted(p.name for p in cache.iterdir())
    assert first["rc"] == 0 and first["hits"] == 0, first
    assert first["misses"] == first["compiles"] == len(entries) >= 1, (first, entries)
    assert any(name.startswith("jit_chunk-") for name in entries), entries  # the chunk is there
    second = _child([*argv, "--out", str(tmp_path / "2.h5")], env)
    assert second["rc"] == 0 and second["misses"] == 0, second
    assert second["hits"] == second["compiles"] == first["compiles"], (first, second)  # each one loaded
    assert sorted(p.name for p in cache.iterdir()) == entries  # nothing new written


class _Trajectory:
    """What `jaxrod run` prints of a trajectory (its length and last time)."""

    t = np.zeros(1)

    def __len__(self):
        return 1


@pytest.fixture
def cache_seen(monkeypatch, tmp_path):
    """Replace the run of `jaxrod run` by one that records JAX's cache folder and threshold while it
    runs (nothing is compiled); `XDG_CACHE_HOME` and `JAXROD_CACHE_DIR` cleared, `HOME` in tmp_path."""
    seen = []

    def fake_run(cfg, out=None, **kw):
        seen.append(
            (jax.config.jax_compilation_cache_dir, jax.config.jax_persistent_cache_min_compile_time_secs)
        )
        return _Trajectory()

    monkeypatch.setattr(presets, "run", fake_run)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.delenv("JAXROD_CACHE_DIR", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    return seen


# (id, environment, command-line options, the folder the run uses (relative to tmp_path; None: no cache))
CHOICES = [
    ("default: ~/.cache", {}, [], "home/.cache/jaxrod/jax"),
    ("default: XDG_CACHE_HOME", {"XDG_CACHE_HOME": "{tmp}/xdg"}, [], "xdg/jaxrod/jax"),
    ("XDG_CACHE_HOME relative: ignored", {"XDG_CACHE_HOME": "xdg"}, [], "home/.cache/jaxrod/jax"),
    ("JAXROD_CACHE_DIR", {"JAXROD_CACHE_DIR": "{tmp}/env"}, [], "env"),
    ("JAXROD_CACHE_DIR empty: unset", {"JAXROD_CACHE_DIR": ""}, [], "home/.cache/jaxrod/jax"),
    ("JAXROD_CACHE_DIR=off", {"JAXROD_CACHE_DIR": "off"}, [], None),
    ("JAXROD_CACHE_DIR=OFF", {"JAXROD_CACHE_DIR": "OFF"}, [], None),
    ("--cache-dir over the variable", {"JAXROD_CACHE_DIR": "{tmp}/env"}, ["--cache-dir", "{tmp}/opt"], "opt"),
    ("--cache-dir over off", {"JAXROD_CACHE_DIR": "off"}, ["--cache-dir", "{tmp}/opt"], "opt"),
    ("--no-cache", {"JAXROD_CACHE_DIR": "{tmp}/env"}, ["--no-cache"], None),
]


@pytest.mark.parametrize("env, options, folder", [c[1:] for c in CHOICES], ids=[c[0] for c in CHOICES])
def test_run_chooses_the_cache_folder(env, options, folder, cache_seen, monkeypatch, tmp_path):
    """Where `jaxrod run` puts the cache, by option and variable; all of JAX's options are as before the
    command once it returns (main restores them, as it restores x64)."""
    for k, v in env.items():
        monkeypatch.setenv(k, v.format(tmp=tmp_path))
    before = compilation._settings()
    options = [o.format(tmp=tmp_path) for o in options]
    assert cli.main(["run", "relax", "--out", str(tmp_path / "a.h5"), "--no-progress", *options]) == 0
    if folder is None:
        assert cache_seen == [(before[0], before[2])]  # JAX's cache left as it was (off in the suite)
        assert not any(p.name in ("jaxrod", "env") for p in tmp_path.rglob("*")), list(tmp_path.rglob("*"))
    else:
        assert cache_seen == [(str(tmp_path / folder), 0.0)]
        assert (tmp_path / folder).is_dir()
    assert compilation._settings() == before


def test_resume_enables_the_cache_too(monkeypatch, tmp_path):
    """`jaxrod resume --cache-dir DIR` runs with the cache in DIR, `--no-cache` without (the file is a
    real run to t = 0; the resumed simulate is replaced by a recorder)."""
    from jaxrod.integrate import drivers

    path, seen = tmp_path / "r.h5", []
    relax = ["relax", "--set", "nodes=32", "--set", "dt=0.001", "--set", "save_every=1000"]
    assert cli.main(["run", *relax, "--set", "t1=0", "--out", str(path), "--no-progress"]) == 0  # frame 0

    def fake_simulate(scene, t1, dt, **kw):
        seen.append(jax.config.jax_compilation_cache_dir)
        return _Trajectory()

    monkeypatch.setattr(drivers, "simulate", fake_simulate)
    before = compilation._settings()
    args = ["resume", str(path), "--t1", "1", "--no-progress"]
    assert cli.main([*args, "--cache-dir", str(tmp_path / "c")]) == 0
    assert cli.main([*args, "--no-cache"]) == 0
    assert seen == [str(tmp_path / "c"), before[0]]
    assert compilation._settings() == before


def test_no_cache_writes_nothing_and_cache_dir_writes(monkeypatch, tmp_path, restore_jax_cache):
    """Real runs to t = 0 (the initial frame, the stability estimate, the file) of rods no other test
    uses, so that their programs compile here: with `--no-cache` the folder of `JAXROD_CACHE_DIR` is not
    even made; with `--cache-dir` the programs are written there. (The chunk's entry is checked by the
    two-process test.)"""
    off, on = tmp_path / "off", tmp_path / "on"
    monkeypatch.setenv("JAXROD_CACHE_DIR", str(off))
    relax = ["run", "relax", "--set", "t1=0", "--no-progress"]
    with compilations() as seen:
        assert cli.main([*relax, "--set", "nodes=27", "--out", str(tmp_path / "a.h5"), "--no-cache"]) == 0
    assert seen and not off.exists()
    with compilations() as seen:
        assert (
            cli.main([*relax, "--set", "nodes=29", "--out", str(tmp_path / "b.h5"), "--cache-dir", str(on)])
            == 0
        )
    assert seen and len([p for p in on.iterdir() if p.name.startswith("jit_")]) >= 1, sorted(on.iterdir())


def test_enable_compilation_cache(tmp_path, monkeypatch, restore_jax_cache):
    """The library function: it returns the absolute folder, sets JAX's options, and the next compilation
    is written there; another folder takes over for later compilations; a relative path and `~` are
    resolved."""
    first = jaxrod.enable_compilation_cache(tmp_path / "a" / "b", min_compile_time_secs=0)
    assert first == tmp_path / "a" / "b" and first.is_dir()
    assert jax.config.jax_compilation_cache_dir == str(first)
    assert jax.config.jax_persistent_cache_min_compile_time_secs == 0.0
    assert jax.config.jax_persistent_cache_min_entry_size_bytes == -1
    jax.jit(lambda x: x * 5.03125)(jnp.ones(9))
    assert any(p.name.startswith("jit__lambda") for p in first.iterdir())
    second = jaxrod.enable_compilation_cache(str(tmp_path / "c"), min_compile_time_secs=2.5)
    assert jax.config.jax_persistent_cache_min_compile_time_secs == 2.5
    jaxrod.enable_compilation_cache(second)  # back to the default threshold, everything written
    jax.jit(lambda x: x * 7.03125)(jnp.ones(9))
    assert any(p.name.startswith("jit__lambda") for p in second.iterdir())
    monkeypatch.chdir(tmp_path)
    assert jaxrod.enable_compilation_cache("rel") == tmp_path / "rel"
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert jaxrod.enable_compilation_cache("~/c") == tmp_path / "home" / "c"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jaxrod.enable_compilation_cache() == tmp_path / "xdg" / "jaxrod" / "jax"
    assert jax.config.jax_compilation_cache_dir == str(tmp_path / "xdg" / "jaxrod" / "jax")


# (id, arguments, the exception): each refused before any of JAX's options changes (the messages are
# checked in tests/test_bad_inputs.py)
BAD = [
    ("path int", dict(path=3), TypeError),
    ("path bytes", dict(path=b"/tmp/x"), TypeError),
    ("path empty", dict(path=""), ValueError),
    ("path a file", dict(path=__file__), NotADirectoryError),
    ("path under a file", dict(path=Path(__file__) / "x"), NotADirectoryError),
    ("time str", dict(min_compile_time_secs="1"), TypeError),
    ("time bool", dict(min_compile_time_secs=True), TypeError),
    ("time negative", dict(min_compile_time_secs=-1), ValueError),
    ("time nan", dict(min_compile_time_secs=float("nan")), ValueError),
    ("time inf", dict(min_compile_time_secs=float("inf")), ValueError),
]


@pytest.mark.parametrize("kwargs, exc", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_enable_compilation_cache_bad_input(kwargs, exc):
    before = compilation._settings()
    with pytest.raises(exc, match=r"^enable_compilation_cache: (path|min_compile_time_secs)"):
        jaxrod.enable_compilation_cache(**kwargs)
    assert compilation._settings() == before


@pytest.mark.parametrize("value", ["{file}", "{file}/x", " "], ids=["a file", "under a file", "blank"])
def test_bad_cache_variable_is_one_line(value, monkeypatch, tmp_path, capsys):
    """A bad `JAXROD_CACHE_DIR` is a usage error naming the variable and the off switch; nothing runs."""
    monkeypatch.setenv("JAXROD_CACHE_DIR", value.format(file=__file__))
    assert cli.main(["run", "relax", "--out", str(tmp_path / "a.h5"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("jaxrod run: JAXROD_CACHE_DIR") and "JAXROD_CACHE_DIR=off runs without" in err, err
    assert not (tmp_path / "a.h5").exists()
