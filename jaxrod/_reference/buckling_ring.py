"""The set-up of validation 3 of issue 32 (`tests/validation/test_microscope_twist.py`,
`scripts/validation/twist_buckling.py`): a twisted ring buckling in local drag (`Dry`), observed as a
microscope would (30 tracked points a frame, 1% noise, in a lab frame of an unknown rigid motion, on a
clock of its own), and the fit of a₁₂, a₃ and the initial state with Lk unknown.

**The ring.** 64 nodes, radius 1, Lk = 5, a = 0.3, a₃ = 0.2, b = 54, Dry(1, 1); perturbed in modes 2 and
3 by 2% of R and built the way `fit` builds an initial rod (`jaxrod.inverse.initial.build_rod` through
the smoothed points: stress-free, evenly spaced, a uniform twist). Its writhe grows from 0.018 at t = 3
to 0.65 at t = 7, with Lk conserved; between t = 7 and 8 the ring passes through itself (`Dry` has no
contact) and Lk drops to 3, so the movie ends at t = 7.

**Why 64 nodes.** The discrete rod holds a twist of 2π·Lk/M per link only well below about 0.8 rad: the
same ring with 32 nodes (0.98 rad a link), or 24 nodes at Lk = 3 and 32 at Lk = 4 (0.79 rad), loses its
twist in a phase slip within a few time units (Lk 5 → −2 at 32 nodes by t = 3, the energy 11.8 → 1.6,
at dt = 0.05 and 0.01 alike), a motion that looks like buckling and is not one. At 64 nodes (0.49 rad)
Lk is conserved until the ring crosses itself. `scripts/validation/twist_buckling.py` records both.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import numpy as np
import optimistix as optx

import jaxrod
from jaxrod.inverse import initial as _initial

A, A3, B, LK, R = 0.3, 0.2, 54.0, 5, 1.0
NODES = 64
NOISE = 0.01 * R  # 1% of the ring's radius on every recorded coordinate
POINTS = 30  # tracked points a frame
TRUTH_DT, EVERY, T_END = 0.01, 25, 7.0  # the truth: RKC at 0.01, a frame every 0.25
DT = 0.125  # the fits' RKC step (0.25 lets late-buckling points move more than Δs = 0.098 in a step)
ROTATION, TRANSLATION, T0 = (0.6, -0.3, 0.4), (2.0, -1.0, 0.5), 7.0  # the lab frame and its clock
EARLY = slice(0, 13)  # t = 0, 0.25, … 3, writhe ≤ 0.018: the first half
EARLY_DEPTH = 6  # its depth coefficients: harmonics 1 (the tilt), 2 and 3 (the perturbation)
BUCKLING = slice(12, 29)  # t = 3, 3.25, … 7, writhe 0.018 → 0.65: the second half
SEGMENTS = 4  # shooting segments of the second half: 4 × 4 frames (1 time unit each)
CANDIDATES = (4, 5, 6)  # the Lk scan
TWIST = 4  # periodic twist coefficients of each segment's start (the twist is not uniform while it buckles)
OFF = 1.3  # the second half's start: 30% off in a and a₃
LM = optx.LevenbergMarquardt(rtol=1e-6, atol=1e-8)


def rod(nodes: int = NODES, lk: int = LK) -> jaxrod.Rod:
    """The perturbed ring, built as `fit` builds an initial rod."""
    r0 = jaxrod.ring(nodes, R, lk, perturbation=[(2, 0.02), (3, 0.02)])
    r = _initial.build_rod(_initial.smooth_frame(np.asarray(r0.X), True)[1], True, nodes, lk=float(lk))
    return jaxrod.Rod(np.asarray(r.X), np.asarray(r.D), float(r.ds))


def scene(a: float = A, a3: float = A3, nodes: int = NODES, lk: int = LK) -> jaxrod.Scene:
    return jaxrod.Scene(rod(nodes, lk), jaxrod.Moduli([a, a, a3], B), jaxrod.Dry(1.0, 1.0))


def truth(t1: float = T_END, nodes: int = NODES, lk: int = LK, dt: float = TRUTH_DT, every: int = EVERY):
    """The ring's motion, a frame every `every`·`dt`."""
    return jaxrod.solve(scene(nodes=nodes, lk=lk), t1, dt, save_every=every, stepper=jaxrod.RKC())


def movie(tr, frames, seed: int = 0, project=None):
    """The microscope's view of frames `frames` of `tr`."""
    return jaxrod.observe(
        tr,
        points=POINTS,
        project=project,
        rotation=list(ROTATION),
        translation=list(TRANSLATION),
        noise=NOISE,
        seed=seed,
        t0=T0,
        frames=frames,
    )


def fit_buckling(
    tr, seed: int = 0, project=None, depth: int = 8, twist: int = TWIST, steps: int = 30, scan_steps: int = 20
):
    """The second half's fit of one seed: a₁₂ and a₃ from 30% off, Lk scanned over `CANDIDATES`, the
    initial states of `SEGMENTS` shooting segments from their own frames."""
    initial = jaxrod.InitialState(
        depth=depth if project is not None else 0,
        twist=twist,
        lk="scan",
        lk_candidates=CANDIDATES,
        scan_steps=scan_steps,
        segments=SEGMENTS,
    )
    return jaxrod.fit(
        scene(OFF * A, OFF * A3),
        movie(tr, BUCKLING, seed, project),
        ("a12", "a3"),
        optimizer=LM,
        steps=steps,
        dt=DT,
        stepper=jaxrod.RKC(),
        initial=initial,
    )
