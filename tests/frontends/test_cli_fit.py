"""`jaxrod fit`: a fit from a config's scene and a file of tracked centerlines (issue 32, "For users").

The fits use a 16-node twisted Dry ring (`RING`: the `relax` preset at radius 1, as the ring of
`jaxrod._reference.fit_ring`), observed every 10 steps of Δt = 1e-3 to t = 0.3 by `jaxrod run`; its
frames after t = 0, with 0.1% noise, are the tracks (`jaxrod.io.save_observations`). Each fit compiles
its simulation and Jacobian (~30–50 s on the 2-CPU VM), so the fits are slow tests; the bad inputs are in
tests/test_bad_inputs.py (CLI_32).
"""

import contextlib
import io
import json

import numpy as np
import optimistix as optx
import pytest

import jaxrod
from jaxrod import presets
from jaxrod.frontends import cli

RING = """\
preset = "relax"
nodes = 16
radius = 1.0
amplitude = 0.15
dt = 0.001
t1 = 0.3
save_every = 10
"""
TRUTH = {"a12": 0.3, "a3": 0.2}  # the relax preset's a and a3
START = ["--set", "a=0.39", "--set", "a3=0.14"]  # 30% off
NOISE = 1e-3


def run(argv) -> tuple[int, str, str]:
    """`jaxrod ARGV` in this process: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


def strict_json(path):
    """The JSON file, refusing NaN and Infinity (not JSON)."""

    def refuse(name):
        raise ValueError(f"{path} holds {name}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


@pytest.fixture(scope="module")
def tracks(tmp_path_factory):
    """(config file, tracks file): the ring simulated by `jaxrod run`, its frames after t = 0 with noise
    written by `jaxrod.io.save_observations`."""
    tmp = tmp_path_factory.mktemp("fit")
    toml = tmp / "ring.toml"
    toml.write_text(RING)
    h5 = tmp / "ring.h5"
    rc, _, err = run(["run", str(toml), "--out", str(h5), "--no-progress", "--no-cache"])
    assert rc == 0, err
    tr = jaxrod.load(h5)
    assert len(tr) == 31
    csv = tmp / "tracks.csv"
    jaxrod.io.save_observations(csv, jaxrod.observe(tr, noise=NOISE, seed=0, frames=slice(1, None)))
    return toml, csv


@pytest.mark.slow
def test_fit_works_on_a_csv_written_by_a_simulation(tracks, tmp_path):
    toml, csv = tracks
    out = tmp_path / "fit.json"
    argv = ["fit", str(toml), *START, "--data", str(csv), "--out", str(out), "--no-progress", "--no-cache"]
    rc, printed, err = run(argv)
    assert rc == 0, err
    assert err == ""  # no warnings: both moduli are determined
    record = strict_json(out)

    # The same fit called directly: the same numbers (the CLI adds no computation of its own).
    cfg = cli.load_config(str(toml), START[1::2])
    scene = presets.build(cfg, "float64")
    observed = jaxrod.io.load_observations(csv, closed=True)
    res = jaxrod.fit(
        scene,
        observed,
        ("a12", "a3"),
        optimizer=optx.LevenbergMarquardt(rtol=1e-8, atol=1e-10),
        steps=300,
        dt=1e-3,
        stepper="midpoint",
    )
    assert printed.startswith(res.summary() + "\n"), printed
    assert f"30 frames of 16 points from {csv}" in printed.splitlines()[-1]
    # rtol 1e-12: the same compiled programs on the same data; only the order of host-side float64
    # operations may differ.
    for name in TRUTH:
        np.testing.assert_allclose(record["params"][name], float(res.params[name]), rtol=1e-12)
        np.testing.assert_allclose(record["stderr"][name], float(res.stderr[name]), rtol=1e-12)
    np.testing.assert_allclose(record["covariance"], np.asarray(res.covariance), rtol=1e-12)
    np.testing.assert_allclose(record["correlation"], np.asarray(res.correlation), rtol=1e-12)
    np.testing.assert_allclose(record["loss"], np.asarray(res.loss), rtol=1e-12)
    np.testing.assert_allclose(record["noise"], float(res.noise), rtol=1e-12)
    assert record["iterations"] == len(res.loss) - 1
    np.testing.assert_allclose(record["history"]["a12"], np.asarray(res.history["a12"]), rtol=1e-12)

    # The independent fact: the truth within the reported standard errors. 3σ: at this noise the
    # estimates' errors over 6 noise seeds were within ±1.8σ (a calibrated σ); this seed's are −1.25σ
    # for both.
    for name, truth in TRUTH.items():
        v, se = record["params"][name], record["stderr"][name]
        assert abs(v - truth) < 3 * se, (name, v, se)
        assert se < 0.01 * truth, (name, se)  # and σ is small: the fit determines them to < 1%
    # σ estimated from the residuals: N = 30 frames × 16 points × 3 = 1440 entries, so its relative
    # standard deviation is 1/√(2N) = 1.9%; 10% is over 5 of them.
    assert abs(record["noise"] - NOISE) < 0.1 * NOISE
    assert record["loss"][-1] < record["loss"][0]

    # The record: what gave the fit, and the shapes of the estimates.
    assert record["labels"] == ["a12", "a3"]
    assert record["config"]["a"] == 0.39 and record["config"]["nodes"] == 16
    assert record["source"] == str(toml) and record["data"] == str(csv)
    assert record["settings"]["params"] == ["a12", "a3"] and record["settings"]["dt"] == 1e-3
    assert record["settings"]["frames"] == 30 and record["settings"]["points"] == [16]
    assert record["settings"]["frame"] == "box" and record["settings"]["project"] is None
    assert record["initial"] is None
    assert record["command"].startswith("jaxrod fit ")
    C = np.asarray(record["covariance"])
    np.testing.assert_allclose(C, C.T, rtol=1e-12)
    np.testing.assert_allclose(np.diag(record["correlation"]), 1.0, rtol=1e-12)

    # Written once: a second run refuses to overwrite it without --force (before any computing).
    rc, _, err = run(argv)
    assert rc == 2 and err.strip() == f"jaxrod fit: --out {out} exists; --force overwrites it", err


@pytest.mark.slow
def test_fit_that_turns_non_finite_is_one_line_and_status_1(tracks, tmp_path):
    """At dt = 0.01, 7× the explicit step's limit 2Δs²ζ/(4b) = 1.4e-3, the first iterate blows up."""
    toml, csv = tracks
    out = tmp_path / "fit.json"
    argv = ["fit", str(toml), "--dt", "0.01", "--data", str(csv), "--out", str(out), "--no-progress"]
    rc, printed, err = run([*argv, "--no-cache"])
    assert rc == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("jaxrod fit: the simulation turned non-finite"), err
    assert "reduce dt" in lines[0]
    assert not out.exists() and printed == ""


def test_fit_record_is_strict_json():
    """`fit_record` of a result with a vector parameter, an undetermined value (stderr inf, covariance
    nan) and an initial-state report: strict JSON, non-finite numbers as null, labels in covariance
    order."""
    import jax.numpy as jnp

    from jaxrod.inverse.fit import FitResult

    rod = jaxrod.ring(8, 1.0, 1)
    cov = np.diag([1e-4, np.nan, 1e-6, 1e-6, 1e-6])
    cov[1, :] = cov[:, 1] = np.nan
    res = FitResult(
        params={
            "a12": jnp.asarray(0.3),
            "a3": jnp.asarray(0.2),
            "frame.rotation": jnp.asarray([0.1, 0.2, 0.3]),
        },
        scene=None,
        loss=jnp.asarray([1.0, 0.5]),
        history={"a12": jnp.asarray([0.4, 0.3])},
        trajectory=None,
        stderr={"a12": jnp.asarray(0.01), "a3": jnp.asarray(np.inf), "frame.rotation": jnp.full(3, 1e-3)},
        covariance=jnp.asarray(cov),
        noise=jnp.asarray(1e-3),
        initial={"rod": rod, "lk": 3, "lk_mode": "scan", "lk_scan": {2: 0.5, 3: 0.1}, "writhe": 0.25},
    )
    record = cli.fit_record(res, config={"nodes": 8}, source="relax", data="t.csv", settings={"dt": 0.1})
    text = json.dumps(record, allow_nan=False)  # raises on NaN or Infinity
    back = json.loads(text)
    assert back["labels"] == ["a12", "a3", "frame.rotation[0]", "frame.rotation[1]", "frame.rotation[2]"]
    assert back["params"]["frame.rotation"] == [0.1, 0.2, 0.3]
    assert back["stderr"]["a3"] is None  # inf: not determined
    assert back["covariance"][1] == [None] * 5 and back["correlation"][0][1] is None
    assert back["loss"] == [1.0, 0.5] and back["iterations"] == 1
    assert back["initial"]["lk"] == 3 and back["initial"]["lk_mode"] == "scan"
    assert back["initial"]["lk_scan"] == {"2": 0.5, "3": 0.1}
    np.testing.assert_array_equal(back["initial"]["rod"]["X"], np.asarray(rod.X))
    assert np.shape(back["initial"]["rod"]["D"]) == (8, 3, 3) and back["initial"]["rod"]["closed"] is True


def test_twist_unknown_options_make_the_initial_state():
    """`--twist-unknown --depth K --twist-modes K --lk N|scan|fit` is `jaxrod.InitialState(depth, twist,
    lk)`; without `--twist-unknown` there is none."""
    p = cli.parser()
    base = ["fit", "relax", "--data", "t.csv", "--out", "f.json"]
    assert cli._initial_state(p.parse_args(base)) is None
    init = cli._initial_state(p.parse_args([*base, "--twist-unknown"]))
    assert init == jaxrod.InitialState(depth=0, twist=0, lk="scan")
    args = p.parse_args([*base, "--twist-unknown", "--depth", "3", "--twist-modes", "2", "--lk", "5"])
    assert cli._initial_state(args) == jaxrod.InitialState(depth=3, twist=2, lk=5)
    assert cli._initial_state(p.parse_args([*base, "--twist-unknown", "--lk", "fit"])).lk == "fit"
    defaults = p.parse_args(base)
    assert defaults.params == "a12,a3" and defaults.optimizer == "lm" and defaults.loss == "squares"
    assert defaults.steps == 300 and defaults.dt is None and defaults.frame is None and defaults.t0 is None
    assert p.parse_args([*base, "--project", "[[1,0,0],[0,0,1]]"]).project == [[1, 0, 0], [0, 0, 1]]


@pytest.mark.slow
def test_fit_of_projected_tracks_in_a_lab_frame(tracks, tmp_path):
    """The ring seen as a microscope sees it: x, y only, in a lab frame rotated by exp([0.1, 0.2, 0.3]×) and
    moved by (1, 2, 3). The file says `# project: xy` and `# frame: rigid`, so `jaxrod fit` fits the
    frame's rotation and its in-plane translation with the moduli, and reports them."""
    toml, _ = tracks
    tr = jaxrod.load(toml.with_suffix(".h5"))
    rotation, translation = [0.1, 0.2, 0.3], [1.0, 2.0, 3.0]
    csv = tmp_path / "movie.csv"
    movie = jaxrod.observe(
        tr, project="xy", rotation=rotation, translation=translation, noise=NOISE, frames=slice(1, None)
    )
    jaxrod.io.save_observations(csv, movie)
    out = tmp_path / "fit.json"
    argv = ["fit", str(toml), *START, "--data", str(csv), "--out", str(out), "--no-progress", "--no-cache"]
    rc, printed, err = run(argv)
    assert rc == 0, err
    record = strict_json(out)
    assert record["settings"]["frame"] == "rigid" and record["settings"]["project"] == [[1, 0, 0], [0, 1, 0]]
    assert record["labels"] == [
        "a12",
        "a3",
        *(f"frame.rotation[{i}]" for i in range(3)),
        *(f"frame.translation[{i}]" for i in range(2)),
    ]
    assert "frame.rotation = (" in printed and "frame.translation = (" in printed
    # 3σ, as in the 3-D fit; the translation along the optical axis (3) is invisible in projection, so the
    # fitted translation is the in-plane (1, 2).
    truth = {**TRUTH, "frame.rotation": rotation, "frame.translation": translation[:2]}
    for name, value in truth.items():
        v, se = np.asarray(record["params"][name]), np.asarray(record["stderr"][name])
        assert np.all(np.abs(v - value) < 3 * se), (name, v, se)
