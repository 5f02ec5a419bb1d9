"""The `jaxrod` command line (run, info, plot), presets, and the Michell demo at a small size."""

import json

import numpy as np
import pytest

import jaxrod
from jaxrod import cli, presets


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


def test_run_info_plot(tmp_path, capsys):
    out = tmp_path / "relax.h5"
    toml = tmp_path / "cfg.toml"
    toml.write_text('preset = "relax"\nt1 = 0.4\ndt = 0.001\nsave_every = 100\nnodes = 32\n')
    assert cli.main(["run", str(toml), "--set", "twist=1", "--out", str(out), "--no-progress"]) == 0
    attrs = jaxrod.io.attributes(out)
    assert "--set twist=1" in attrs["command"] and json.loads(attrs["config"])["twist"] == 1
    tr = jaxrod.load(out)
    assert len(tr) == 5 and np.all(np.diff(tr.energy) < 0)  # Dry relaxation: gradient flow
    assert cli.main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "scene.kind" in text and "/rod/X" in text and "(5, 32, 3)" in text
    assert cli.main(["plot", str(out), "--frames", "2", "--gif"]) == 0
    for suffix in ("_snapshots.png", "_series.png", ".gif"):
        assert (tmp_path / f"relax{suffix}").stat().st_size > 1000
    with pytest.raises(SystemExit):
        cli.main(["run", "no-such-preset", "--out", str(out)])


def test_michell_demo_small(tmp_path, capsys):
    from jaxrod.demo import main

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
