"""Stress tests of the explicit step (issue 6 §3), run with the slow studies: a strongly over-twisted ring,
a stiff shear/stretch penalty, a rod close to self-contact, and float32 against float64 over a long run.
(The 10⁵-step test is `tests/integrate/test_simulate.py::test_triads_stay_orthonormal_over_1e5_steps`.)

All in Stokes flow, n = 16, L = 10, μ = 0.01, 48 nodes, ex4's moduli unless stated, at a fraction of
`jaxrod.stable_dt`. The Stokes scheme is a gradient flow of the elastic energy, so E must not rise
between frames (a rise above round-off, 1e-13 E₀, fails)."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.rod.rod import Rod
from jaxrod.scene import centered

pytestmark = pytest.mark.slow

L = 10.0
EX4 = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)


def stokes(dtype=jnp.float64):
    return jaxrod.Stokes(jaxrod.Grid(16, L, dtype=dtype), 0.01)


def rod_of(tr, k, ds):
    return Rod(jnp.asarray(tr.X[k]), jnp.asarray(tr.D[k]), ds, closed=True)


def min_distance(X, skip):
    """The smallest distance between centerline points more than `skip` nodes apart along the rod."""
    M = len(X)
    d = np.linalg.norm(X[:, None] - X[None], axis=-1)
    k = np.arange(M)
    gap = np.abs(k[:, None] - k[None])
    return d[np.minimum(gap, M - gap) > skip].min()


def assert_monotone(tr):
    E = np.asarray(tr.energy)
    assert np.all(np.diff(E) <= 1e-13 * E[0]), np.max(np.diff(E))


def test_ten_turn_ring_keeps_its_linking_number():
    """A ring with 10 turns of twist (Michell's mode-2 threshold is √3·a/a₃ = 2.6 turns) buckles: by
    t = 20 its writhe has grown past 0.1 while Lk = Tw + Wr stays 10 to 1e-6 at every frame (Lk is a
    topological invariant while the rod does not pass through itself; the exact polygon formulas of
    `jaxrod.topology` make it an integer to round-off), E falls monotonically and the triads stay
    orthonormal.

    Measured: |Wr| 0.147 at t = 20. Continued to t = 60, Lk drops from 10 to 2 near t = 30, with or
    without `jaxrod.Contact`, and no strands meet: the rotation between neighbouring triads (75° at 48
    nodes) grows past 90°, where the discrete twist energy ½a₃(sin ψ/Δs)² peaks, to 180°, and the
    triads slip by whole turns — a resolution limit. At 144 nodes Lk stays 10 through t = 60, and
    contact keeps the strands apart (tests/loads/test_contact_dynamics.py)."""
    rod = centered(jaxrod.ring(48, 2.5, 10, perturbation=(2, 0.01)), L)
    scene = jaxrod.Scene(rod, EX4, stokes())
    dt = 0.5 * jaxrod.stable_dt(scene)
    steps = round(20.0 / dt / 20) * 20
    tr = jaxrod.simulate(scene, steps * dt, dt, save_every=steps // 20, progress=False)
    lk = [float(jaxrod.topology.rod_linking_number(rod_of(tr, k, rod.ds))) for k in range(len(tr))]
    wr = float(jaxrod.topology.writhe(jnp.asarray(tr.X[-1])))
    print(f"twist 10: Lk from {lk[0]:.8f} to {lk[-1]:.8f}, writhe at t = {tr.t[-1]:.1f}: {wr:.3f}")
    assert np.max(np.abs(np.array(lk) - 10.0)) < 1e-6
    assert abs(wr) > 0.1  # it did buckle
    assert_monotone(tr)
    D = np.asarray(tr.D[-1])
    assert np.max(np.abs(np.einsum("kij,klj->kil", D, D) - np.eye(3))) < 1e-12  # 4000 exact rotations


def test_stiff_shear_stretch_penalty():
    """b = 5 400 (100× ex4's) at 0.8× its stability limit (Δt = 6.4e-5), 10⁴ steps: finite, E monotone,
    and the rod is nearly inextensible and unsheared, |Γ − e₃| ≤ 1e-4 (the strain is the internal force
    over b: here ~ a/R² / b ≈ 1e-5; measured 2.2e-5)."""
    rod = centered(jaxrod.ring(48, 2.5, 5, perturbation=(2, 0.01)), L)
    scene = jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 5400.0), stokes())
    dt = 0.8 * jaxrod.stable_dt(scene)
    tr = jaxrod.simulate(scene, 10000 * dt, dt, save_every=1000, progress=False)
    assert np.all(np.isfinite(tr.X))
    assert_monotone(tr)
    strain = float(jnp.max(jnp.abs(jaxrod.shear_strains(rod_of(tr, -1, rod.ds)) - jnp.array([0, 0, 1.0]))))
    print(f"b = 5400: max |Gamma - e3| = {strain:.2e}")
    assert strain <= 1e-4


def peanut(n, R=2.5, p=0.93):
    """A planar closed rod, r(θ) = R(1 − p cos 2θ), sampled at equal arclength, untwisted (D¹ = ẑ): its
    two sides come within ~1.4h of each other at the waist (n = 16, L = 10)."""
    th = np.linspace(0, 2 * np.pi, 20001)
    r = R * (1 - p * np.cos(2 * th))
    P = np.stack([r * np.cos(th), r * np.sin(th)], -1)
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    ds = s[-1] / n
    at = lambda q, c: np.interp(q % s[-1], s, P[:, c])
    sx, sd = (np.arange(n) + 0.5) * ds, np.arange(n) * ds
    X = np.stack([at(sx, 0), at(sx, 1), np.zeros(n)], -1)
    t = np.stack([at(sd + 1e-4, 0) - at(sd - 1e-4, 0), at(sd + 1e-4, 1) - at(sd - 1e-4, 1), np.zeros(n)], -1)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    z = np.broadcast_to([0.0, 0.0, 1.0], t.shape)
    return Rod(jnp.asarray(X), jnp.asarray(np.stack([z, np.cross(t, z), t], 1)), jnp.asarray(ds), closed=True)


def test_rod_close_to_self_contact():
    """The pinched ring relaxes with its two sides about one mesh width apart, inside each other's
    delta support: the run stays finite, E falls monotonically, and the sides never meet (the minimum
    distance between points 6+ nodes apart stays above half its initial value; measured from 0.85 down
    to 0.71, h = 0.625, then opening up)."""
    rod = centered(peanut(48), L)
    scene = jaxrod.Scene(rod, EX4, stokes())
    dt = 0.5 * jaxrod.stable_dt(scene)
    tr = jaxrod.simulate(scene, 2000 * dt, dt, save_every=100, progress=False)
    dist = [min_distance(np.asarray(x), 6) for x in tr.X]
    print(f"near contact: min distance {dist[0]:.3f} -> {min(dist):.3f} (h = 0.625)")
    assert np.all(np.isfinite(tr.X))
    assert_monotone(tr)
    assert min(dist) > 0.5 * dist[0]
    assert dist[-1] > dist[0]  # and it opens up as the ring relaxes


def test_float32_drift_against_float64():
    """The same relaxing ring (twist 2, mode-2 amplitude 0.1) in float32 and float64 for 5 000 steps:
    the float32 centerline stays within N·ε₃₂·max|X| of the float64 one (one rounding of X per step,
    accumulating linearly in the worst case: 5000 · 6e-8 · 7.6 = 2.3e-3). Measured: 8.7e-4 (shape, after
    removing the centroid) and 3.6e-4 of centroid drift, while the ring moved 0.094 (README)."""
    out = {}
    for dtype in (jnp.float32, jnp.float64):
        rod = centered(jaxrod.ring(48, 2.5, 2, perturbation=(2, 0.1), dtype=dtype), L)
        m = jaxrod.Moduli(jnp.asarray([0.3, 0.3, 0.2], dtype), jnp.asarray([54.0] * 3, dtype))
        scene = jaxrod.Scene(rod, m, stokes(dtype))
        out[dtype] = jaxrod.simulate(scene, 20.0, 0.004, save_every=500, progress=False)
    X32, X64 = np.asarray(out[jnp.float32].X, np.float64), np.asarray(out[jnp.float64].X)
    err = np.max(np.abs(X32 - X64), axis=(1, 2))
    c32, c64 = X32.mean(1), X64.mean(1)
    shape = np.max(np.abs((X32 - c32[:, None]) - (X64 - c64[:, None])), axis=(1, 2))
    print(
        f"float32 - float64 after 5000 steps: {err[-1]:.2e} (shape {shape[-1]:.2e}, centroid "
        f"{np.max(np.abs(c32 - c64)[-1]):.2e}); ring moved {np.max(np.abs(X64[-1] - X64[0])):.3f}"
    )
    bound = 5000 * np.finfo(np.float32).eps * np.max(np.abs(X64))
    assert err[-1] <= bound, (err[-1], bound)
    assert out[jnp.float32].X.dtype == jnp.float32  # the library kept the dtype it was given
