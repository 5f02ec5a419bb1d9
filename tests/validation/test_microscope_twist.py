"""Validation 3 of issue 32, its first half: the twist unknown. A twisted ring buckling in local drag
(`Dry`: the same identifiability question as in Stokes flow at a fraction of the cost; the Stokes case is
measured by `scripts/validation/identifiability_table.py`), observed as a microscope would: 30 tracked
points a frame projected on the imaging plane, 1% noise, in a lab frame of an unknown rigid motion, from
a clock of its own. The fit builds the initial rod from the first frame (`jaxrod.InitialState`): its
depth and its linking number are unknowns.

The true initial rod is built the way the fit builds one (`jaxrod.inverse.initial.build_rod` through the
smoothed points of a perturbed ring, Lk = 5): a stress-free rod, evenly spaced, whose triads are the
parallel-transport frame with a uniform twist. (A `jaxrod.ring` with a perturbation is pre-stretched and
unevenly spaced, which no frame of centerline points shows.)

The second half, a₃ and Lk recovered from a movie through buckling, is not met: a buckling motion
amplifies the initial rod's errors (a rod rebuilt from 30 noise-free points of the first frame, 0.005
from the truth, is 0.22 away at t = 4), and neither the Lk scan nor a given Lk with fitted shape
corrections (`InitialState(shape=3)`) brought the fit to the truth from 30% off (docs/fitting-data.md)."""

import warnings

import numpy as np
import optimistix as optx
import pytest

import jaxrod
from jaxrod.inverse import initial as _initial

A, A3, B, LK, R = 0.3, 0.2, 54.0, 5, 1.0
NOISE = 0.01 * R  # 1% of the ring's radius on every recorded coordinate
DT = 0.25  # RKC's step in the fits (the truth: RKC at 0.05)
LM = optx.LevenbergMarquardt(rtol=1e-6, atol=1e-8)


def _rod():
    r0 = jaxrod.ring(32, R, LK, perturbation=[(2, 0.02), (3, 0.02)])
    r = _initial.build_rod(_initial.smooth_frame(np.asarray(r0.X), True)[1], True, 32, lk=float(LK))
    return jaxrod.Rod(np.asarray(r.X), np.asarray(r.D), float(r.ds))


def _scene(a=A, a3=A3):
    return jaxrod.Scene(_rod(), jaxrod.Moduli([a, a, a3], B), jaxrod.Dry(1.0, 1.0))


@pytest.fixture(scope="module")
def truth():
    """The ring's motion: its writhe grows from 0 (0.008 at t = 2) to about 0.66 by t = 10."""
    return jaxrod.solve(_scene(), 10.0, 0.05, save_every=20, stepper=jaxrod.RKC())


def _movie(tr, frames, seed=0):
    return jaxrod.observe(
        tr,
        points=30,
        project="xy",
        rotation=[0.6, -0.3, 0.4],
        translation=[2.0, -1.0, 0.5],
        noise=NOISE,
        seed=seed,
        t0=7.0,
        frames=frames,
    )


@pytest.mark.slow  # the truth's run and a fit of 7 numbers through RKC: 72 s at a load of 10
def test_while_the_writhe_is_small_the_centerlines_see_only_the_twisting_moment(truth):
    # The first 3 frames (t ≤ 2, writhe ≤ 0.008; the first is the initial rod). Lk's continuous
    # relaxation is fitted with a₃: their columns are nearly collinear (the motion feels a₃τ only), so
    # fit warns, with the correlation, and reports the moment, which the data do determine: the truth's
    # a₃·2π(Lk − Wr)/L within 2 of its standard errors (a 5% two-sided chance to fail for a Gaussian
    # estimate; a fixed seed; measured: 0.993 ± 0.11 against 0.999, ρ(a₃, Lk) = −0.94).
    movie = _movie(truth, slice(0, 3))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = jaxrod.fit(
            _scene(),
            movie,
            ("a12", "a3"),
            optimizer=LM,
            steps=15,
            dt=DT,
            stepper=jaxrod.RKC(),
            initial=jaxrod.InitialState(depth=4, lk="fit", lk_start=float(LK)),
        )
    info = res.initial
    print(res)
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert any("not separately identifiable" in m for m in messages), messages
    assert abs(info["correlation_a3_lk"]) >= 0.9
    rod = info["rod"]
    tau = 2 * np.pi * (LK - float(jaxrod.topology.writhe(rod.X))) / float(rod.length)
    assert abs(info["moment"] - A3 * tau) <= 2 * info["moment_stderr"], (info["moment"], A3 * tau)
