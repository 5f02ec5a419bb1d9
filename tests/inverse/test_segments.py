"""Multiple shooting (`jaxrod.InitialState(segments=K)`): the movie cut into K segments, each simulated
from a rod built from its own first frame, side by side in one `vmap`. The segments' runs and losses
are checked against K separate one-segment fits of the same frames: an identity to round-off between
the batched path and the plain one (their data sliced by the test, not by the library)."""

import numpy as np
import optimistix as optx
import pytest

import jaxrod
from jaxrod.inverse import initial as _initial

LK, NODES = 1, 16
LM = optx.LevenbergMarquardt(rtol=1e-6, atol=1e-8)


def _scene():
    r0 = jaxrod.ring(NODES, 1.0, LK, perturbation=[(2, 0.05), (3, 0.03)])
    r = _initial.build_rod(_initial.smooth_frame(np.asarray(r0.X), True)[1], True, NODES, lk=float(LK))
    rod = jaxrod.Rod(np.asarray(r.X), np.asarray(r.D), float(r.ds))
    return jaxrod.Scene(rod, jaxrod.Moduli([1.0, 1.0, 0.8], 20.0), jaxrod.Dry(1.0, 1.0))


@pytest.fixture(scope="module")
def movie():
    tr = jaxrod.solve(_scene(), 0.06, 0.002, save_every=5)  # 7 frames, 0.01 apart
    return jaxrod.observe(tr, points=20, rotation=[0.3, 0.2, -0.1], noise=0.002, seed=3)


def _fit(obs, segments):
    return jaxrod.fit(
        _scene(),
        obs,
        ("a12",),
        optimizer=LM,
        steps=0,
        dt=0.002,
        uncertainty=False,
        initial=jaxrod.InitialState(lk=LK, segments=segments),
    )


def _scale(X):
    """The loss's length scale ℓ²: the mean squared distance of each frame's points from their centroid."""
    return np.mean(np.sum((X - X.mean(axis=1, keepdims=True)) ** 2, -1))


@pytest.mark.slow  # two fit programs compiled (K = 3 and K = 1): 139 s at a load of 4
def test_segments_run_and_loss_equal_separate_one_segment_fits(movie):
    K, m = 3, 2  # 6 frames after the first: segments from frames 0, 2, 4
    seg = _fit(movie, K)
    assert seg.trajectory.X.shape[:2] == (K, m)
    total, first = 0.0, None
    for k in range(K):
        part = jaxrod.Observations(movie.t[k * m : k * m + m + 1], movie.X[k * m : k * m + m + 1])
        one = _fit(part, 1)
        # The k-th segment's run is the one-segment fit's run from frame k·m: the same arithmetic,
        # batched or not (1e-12 of the ring's radius 1: round-off of a few hundred operations).
        np.testing.assert_allclose(np.asarray(seg.trajectory.X[k]), np.asarray(one.trajectory.X), atol=1e-12)
        total += float(one.loss[0]) * _scale(np.asarray(part.X[1:]))
        first = one if first is None else first
    # J = Σ|r|²/(N ℓ²) over all the points: K·J_seg·ℓ²_seg = Σ_k J_k ℓ²_k (segments of equally many points;
    # ℓ² of the segmented data over each row of the K segments' points side by side).
    side = np.concatenate([np.asarray(movie.X[1 + k * m : 1 + k * m + m]) for k in range(K)], axis=1)
    np.testing.assert_allclose(K * float(seg.loss[0]) * _scale(side), total, rtol=1e-10)
    # The fitted scene starts from the first segment's rod; each segment's writhe is reported, the first
    # that of that rod.
    np.testing.assert_allclose(np.asarray(seg.scene.rods[0].X), np.asarray(first.scene.rods[0].X), atol=1e-14)
    assert len(seg.initial["segment_writhe"]) == K
    assert seg.initial["segment_writhe"][0] == pytest.approx(first.initial["writhe"], abs=1e-12)
