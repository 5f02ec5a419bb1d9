"""Validation 3 of issue 32: the twist unknown. A twisted ring buckling in local drag (`Dry`: the same
identifiability question as in Stokes flow at a fraction of the cost), observed as a microscope would:
30 tracked points a frame, 1% noise, in a lab frame of an unknown rigid motion, on a clock of its own
(`jaxrod._reference.buckling_ring`, whose docstring gives the ring and why it has 64 nodes). The fit
builds the initial rod from the observed frames (`jaxrod.InitialState`): its linking number is unknown.

- While the writhe is small (t ≤ 3, Wr ≤ 0.018), projected on the imaging plane: the centerlines see
  the twisting moment only, and `fit` says so.
- Through buckling (t = 3 … 7, writhe 0.018 → 0.65), in 3-D: from 30% off, Lk scanned over (4, 5, 6),
  four shooting segments (`InitialState(segments=4, twist=4)`): a₁₂ and a₃ are recovered within their
  standard errors, which match the spread over seeds (`scripts/validation/twist_buckling.py`,
  `scripts/results/twist_buckling.json`, checked below). Lk is not: issue 32's second half asks for it,
  and these data do not determine it (docs/fitting-data.md). From projected data the same fit does not
  converge reliably.
"""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import jaxrod
from jaxrod._reference import buckling_ring as br

RESULTS = Path(__file__).resolve().parents[2] / "scripts/results/twist_buckling.json"


@pytest.fixture(scope="module")
def truth():
    """The ring's motion to t = 7, a frame every 0.5."""
    return br.truth()


@pytest.mark.slow  # the 64-node truth and a fit of 10 numbers through RKC: ~90 s
def test_while_the_writhe_is_small_the_centerlines_see_only_the_twisting_moment(truth):
    # The first 13 frames (t ≤ 3, writhe ≤ 0.018; the first is the initial rod), projected on xy, lifted
    # by 6 depth coefficients. Lk's continuous relaxation is fitted with a₃: their columns are collinear
    # (the motion feels a₃τ only), so fit warns, with the correlation, and reports the moment, which the
    # data do determine: the truth's a₃·2π(Lk − Wr)/L within 2 of its standard errors (a 5% two-sided
    # chance to fail for a Gaussian estimate; seed 0; measured 0.879 ± 0.26 against 1.00, σ̂ 1.01 times
    # the true noise, Lk ± 8.7).
    movie = br.movie(truth, br.EARLY, seed=0, project="xy")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = jaxrod.fit(
            br.scene(),
            movie,
            ("a12", "a3"),
            optimizer=br.LM,
            steps=30,
            dt=0.25,
            stepper=jaxrod.RKC(),
            initial=jaxrod.InitialState(depth=br.EARLY_DEPTH, lk="fit", lk_start=float(br.LK)),
        )
    info = res.initial
    print(res)
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert any("not separately identifiable" in m for m in messages), messages
    assert abs(info["correlation_a3_lk"]) >= 0.9 and info["lk_stderr"] >= 0.5
    rod = info["rod"]
    tau = 2 * np.pi * (br.LK - float(jaxrod.topology.writhe(rod.X))) / float(rod.length)
    assert abs(info["moment"] - br.A3 * tau) <= 2 * info["moment_stderr"], (info["moment"], br.A3 * tau)


@pytest.mark.slow  # the truth and a scan of 3 Lk values with 4 shooting segments: 300 s at a load of 2
def test_through_buckling_the_moduli_are_recovered_and_lk_is_reported_as_the_data_allow(truth):
    # From 30% off in a₁₂ and a₃, Lk scanned over (4, 5, 6), four shooting segments with 4 twist
    # coefficients each: a₁₂ and a₃ lie within 2 of their standard errors of the truth (a 5% two-sided
    # chance each for a Gaussian estimate; seed 0). Their errors include Lk's continuous relaxation, and
    # the true Lk lies within 3 of its standard errors of the scanned one: these data (writhe up to
    # 0.65, 1% noise) do not pin the integer (docs/fitting-data.md), and the fit must not claim they do.
    res = br.fit_buckling(truth, seed=0)
    info = res.initial
    print(res)
    for name, true in (("a12", br.A), ("a3", br.A3)):
        assert abs(float(res.params[name]) - true) <= 2 * float(res.stderr[name]), (name, res.params[name])
    assert info["lk"] in br.CANDIDATES and abs(info["lk"] - br.LK) <= 3 * info["lk_stderr"], info
    # The segments start at the frames' writhes at t = 3, 4, 5, 6 (truth 0.018, 0.043, 0.106, 0.267),
    # rebuilt from 30 points with 1% noise each: within 0.02 (the smoothing's error of a frame's writhe,
    # measured ≤ 0.01).
    true_wr = [float(jaxrod.topology.writhe(truth.X[i])) for i in (12, 16, 20, 24)]
    np.testing.assert_allclose(info["segment_writhe"], true_wr, atol=0.02)


def test_the_recorded_study_s_standard_errors_match_the_spread_over_seeds():
    # The seeds' study (`scripts/validation/twist_buckling.py`, 3-D, ≥ 5 seeds, the fit above): the mean
    # standard error of a₁₂ and of a₃ is within 1.5× of the spread of the estimates over the seeds
    # (issue 32's criterion), every estimate within 3 standard errors of the truth, and the true Lk
    # within 3 of the relaxed Lk's standard errors of the scanned one.
    study = json.loads(RESULTS.read_text())
    summary = study["summary"]
    assert study["settings"]["project"] is None and summary["seeds"] >= 5
    for name in ("a12", "a3"):
        assert 1 / 1.5 <= summary[name]["stderr_over_spread"] <= 1.5, (name, summary[name])
        assert max(abs(z) for z in summary[name]["z"]) <= 3, (name, summary[name]["z"])
    for row in study["seeds"]:
        assert abs(row["lk"] - br.LK) <= 3 * row["lk_stderr"], row
    # The truth keeps Lk = 5 over the movie (t ≤ 7); the same ring at 32 nodes loses it in a phase slip.
    lk64 = [row["lk"] for row in study["truth"]["nodes_64"] if row["t"] <= br.T_END + 1e-9]
    assert all(abs(lk - br.LK) < 1e-6 for lk in lk64), lk64
    assert study["truth"]["nodes_32"][-1]["lk"] != br.LK
