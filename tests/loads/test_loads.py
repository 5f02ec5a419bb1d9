"""The autodiff loads of `jaxrod.loads` against the hand-written eqs. (84)–(89) of
`jaxrod/_reference/hand_loads.py`, and against identities every correct set of loads satisfies: covariance
under rigid motions (zero net internal load), the virtual-work identity (eq. 83), finite differences of
the energy, and closed forms for a straight rod and a circular ring.

All in float64 (`tests/conftest.py`). Tolerances are *relative to the size of the reference*
(max |·| of the reference array, or Σ |term| for sums), each justified where it is used. With
eps = 2.2e-16 and O(10–100) flops per entry on O(1) numbers, round-off is O(1e-14) relative: the
1e-12 bounds leave a margin of ~100, while real bugs (a swapped index, a wrong D̃ⁱ, a wrong sign, a
wrong end condition) show up at O(1e-3) or more — `test_check_discriminates` makes sure of that.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod._reference.hand_loads import hand_internal_loads, hand_rod_loads
from jaxrod._reference.problems import random_moduli, random_rod, random_rotation

EPS = float(jnp.finfo(jnp.float64).eps)
# Round-off bound for O(10–100) flops on O(1) numbers: 100·eps ≈ 2e-14 at worst; 1e-12 leaves ×50.
RTOL = 1e-12

CASES = [
    pytest.param(closed, kappa, id=f"{'closed' if closed else 'open'}-{'kappa' if kappa else 'k0'}")
    for closed in (True, False)
    for kappa in (False, True)
]
SEEDS = (0, 1)
# Small odd sizes shared by most tests (the shapes repeat: fewer compilations).
M_CLOSED, M_OPEN = 23, 17

# Everything is called through `jax.jit`: one compilation per array shape instead of one per
# primitive and shape in eager mode (which would make this file several times slower). The functions
# compiled are exactly the library's (and the helpers').
rod_loads = jax.jit(jaxrod.rod_loads)
internal_loads = jax.jit(jaxrod.internal_loads)
energy = jax.jit(jaxrod.energy)
energy_gradient = jax.jit(jaxrod.energy_gradient)
curvatures = jax.jit(jaxrod.curvatures)
hand_rod_loads_jit = jax.jit(hand_rod_loads)
hand_internal_loads_jit = jax.jit(hand_internal_loads)


def problem(seed, closed, kappa, M=None, noise=0.1):
    """A random rod of the bank (`helpers.random_rod`) and random distinct moduli."""
    key_rod, key_mod = jax.random.split(jax.random.PRNGKey(1000 * seed + 10 * closed + kappa))
    M = M or (M_CLOSED if closed else M_OPEN)
    return random_rod(key_rod, M, closed, noise=noise), random_moduli(key_mod, kappa=kappa)


def relerr(x, ref):
    """max |x − ref| / max |ref|. The reference must be nonzero (asserted), so that a vanishing
    reference cannot make a comparison vacuous."""
    x, ref = np.asarray(x), np.asarray(ref)
    assert x.shape == ref.shape, (x.shape, ref.shape)
    scale = np.abs(ref).max()
    assert scale > 0
    return np.abs(x - ref).max() / scale


def rebuild(rod, X=None, D=None):
    return jaxrod.Rod(rod.X if X is None else X, rod.D if D is None else D, rod.ds, rod.closed)


# --------------------------------------------------------------------------------------------------
# Autodiff vs hand-written eqs. (84)–(89)
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("closed,kappa", CASES)
def test_internal_loads_match_hand(closed, kappa, seed):
    rod, mod = problem(seed, closed, kappa)
    F, N = internal_loads(rod, mod)
    Fh, Nh = hand_internal_loads_jit(rod, mod)
    M = rod.n_triads
    assert Fh.shape == (M, 3) and Nh.shape == (M if closed else M - 1, 3)
    # F: a dot product of a director with an edge (a difference of points, 5 flops) over Δs, times
    # bᵢ, summed over 3 directors; N: 2 dot and 2 cross products of unit vectors, ~20 flops.
    # Round-off O(1e-15) relative (measured ~5e-16); bound RTOL.
    assert relerr(F, Fh) < RTOL
    assert relerr(N, Nh) < RTOL


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("closed,kappa", CASES)
def test_rod_loads_match_hand(closed, kappa, seed):
    rod, mod = problem(seed, closed, kappa)
    f, n = rod_loads(rod, mod)
    fh, nh = hand_rod_loads_jit(rod, mod)
    assert fh.shape == rod.X.shape and nh.shape == (rod.n_triads, 3)
    # f and n are differences of neighbouring F, N over Δs: on a rough random configuration
    # neighbouring F differ by O(|F|), so there is no catastrophic cancellation and the relative
    # round-off stays O(10 eps) (measured ~5e-16). Bound RTOL.
    assert relerr(f, fh) < RTOL
    assert relerr(n, nh) < RTOL


@pytest.mark.parametrize(
    "closed,M", [(True, 3), (False, 1), (False, 2)], ids=["closed-3", "open-1", "open-2"]
)
def test_smallest_rods_match_hand(closed, M):
    """The smallest allowed rods: closed M = 3 (every triad neighbours every other), open M = 1 (no
    link at all: no moment, only the shear/stretch of the single edge), open M = 2 (one link)."""
    rod, mod = problem(2, closed, True, M=M)
    f, n = rod_loads(rod, mod)
    fh, nh = hand_rod_loads_jit(rod, mod)
    assert relerr(f, fh) < RTOL  # as in test_rod_loads_match_hand
    assert relerr(n, nh) < RTOL
    F, N = internal_loads(rod, mod)
    Fh, Nh = hand_internal_loads_jit(rod, mod)
    assert relerr(F, Fh) < RTOL
    assert N.shape == Nh.shape
    if Nh.size:
        assert relerr(N, Nh) < RTOL


@pytest.mark.parametrize("closed", [True, False], ids=["closed", "open"])
def test_check_discriminates(closed):
    """The comparisons above can fail: plausible wrong formulas differ from the right ones by far
    more than RTOL on the problem bank (guards against a bank too symmetric to reveal a bug)."""
    rod, mod = problem(0, closed, True)
    f, n = rod_loads(rod, mod)
    # (i) moduli with two indices swapped (a₁ ↔ a₂, b₁ ↔ b₂).
    perm = jnp.array([1, 0, 2])
    swapped = jaxrod.Moduli(mod.a[perm], mod.b[perm], mod.kappa)
    fs, ns = hand_rod_loads_jit(rod, swapped)
    assert relerr(fs, f) > 1e-3 and relerr(ns, n) > 1e-3
    # (ii) a naive moment N = Σ Nᵢ (Dⁱ(s) + Dⁱ(s+Δs))/2 in place of the D̃ⁱ of eq. (89).
    F, N = hand_internal_loads_jit(rod, mod)
    D0, D1 = rod.link_triads()
    K = curvatures(rod)
    N_naive = jnp.einsum("ki,kia->ka", mod.a * (K - mod.kappa), 0.5 * (D0 + D1))
    assert relerr(N_naive, N) > 1e-3
    # (iii) a sign error in the couple of the force: n = −ΔN/Δs + (e/Δs) × F.
    n_wrong = n + 2.0 * jnp.cross(rod.edges(), F) / rod.ds
    assert relerr(n_wrong, n) > 1e-3


# --------------------------------------------------------------------------------------------------
# Rigid motions
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("closed,kappa", CASES)
def test_rotation_covariance(closed, kappa):
    rod, mod = problem(3, closed, kappa)
    Q = random_rotation(jax.random.PRNGKey(77))
    rot = rebuild(rod, rod.X @ Q.T, rod.D @ Q.T)
    E0, E1 = float(energy(rod, mod)), float(energy(rot, mod))
    # E is a sum of squares of dot products; rotating X and D perturbs each entry by O(eps)·|X| with
    # |X| ≲ 3, i.e. the strains by O(eps·|X|/Δs) ≈ 1e-14 absolute against strain deviations ~0.1:
    # relative O(1e-13) at worst. Bound RTOL.
    assert abs(E1 - E0) < RTOL * E0
    f0, n0 = rod_loads(rod, mod)
    f1, n1 = rod_loads(rot, mod)
    # Same round-off argument, for the loads (vectors: f → f Qᵀ, n → n Qᵀ).
    assert relerr(f1, f0 @ Q.T) < RTOL
    assert relerr(n1, n0 @ Q.T) < RTOL
    # Non-vacuous: rotating the centerline alone (triads fixed) does change the energy.
    E2 = float(energy(rebuild(rod, X=rod.X @ Q.T), mod))
    assert abs(E2 - E0) > 1e-3 * E0


@pytest.mark.parametrize("closed,kappa", CASES)
def test_translation_invariance(closed, kappa):
    rod, mod = problem(4, closed, kappa)
    moved = rebuild(rod, X=rod.X + jnp.array([0.7, -1.3, 2.1]))
    E0, E1 = float(energy(rod, mod)), float(energy(moved, mod))
    # The edges of the moved rod carry an extra round-off O(eps·|c|) ≈ 5e-16 against
    # Δs·(strain deviation) ≈ 0.02: relative O(1e-13). Bound RTOL.
    assert abs(E1 - E0) < RTOL * E0
    f0, n0 = rod_loads(rod, mod)
    f1, n1 = rod_loads(moved, mod)
    assert relerr(f1, f0) < RTOL
    assert relerr(n1, n0) < RTOL


@pytest.mark.parametrize("which", ["autodiff", "hand"])
@pytest.mark.parametrize("closed,kappa", CASES)
def test_net_force_and_torque_vanish(closed, kappa, which):
    """Translation invariance of E gives Σ f Δs = 0; rotation invariance about the origin gives
    Σ (n + X × f) Δs = 0 (X the centerline points, where f acts). Both hold for open rods too: a
    free rod carries no net internal load."""
    rod, mod = problem(5, closed, kappa)
    loads = rod_loads if which == "autodiff" else hand_rod_loads_jit
    f, n = (np.asarray(v) for v in loads(rod, mod))
    X, ds = np.asarray(rod.X), float(rod.ds)
    # A sum of M ~ 20 terms: its cancellation error is ≲ M eps Σ|term| ≈ 5e-15 Σ|term|; bound RTOL.
    # (A missing end term of an open rod, or a shifted link, would leave O(1) relative.)
    scale_f = np.linalg.norm(f, axis=-1).sum() * ds
    assert np.abs(f.sum(0) * ds).max() < RTOL * scale_f
    torque = (n.sum(0) + np.cross(X, f).sum(0)) * ds
    scale_t = (
        np.linalg.norm(n, axis=-1).sum() + (np.linalg.norm(X, axis=-1) * np.linalg.norm(f, axis=-1)).sum()
    ) * ds
    assert np.abs(torque).max() < RTOL * scale_t
    # Non-vacuous: the individual loads are large, and the torque balance does depend on where the
    # forces act (the centerline points, not the triad points).
    assert np.abs(f).max() > 1.0 and np.abs(n).max() > 1.0
    if closed:
        P = np.asarray(rod.triad_points())
        wrong = (n.sum(0) + np.cross(P, f).sum(0)) * ds
        assert np.abs(wrong).max() > 1e-6 * scale_t


# --------------------------------------------------------------------------------------------------
# The loads are the gradient of the energy (eq. 83)
# --------------------------------------------------------------------------------------------------


@jax.jit
def _energy_at(rod, mod, U, W, t):
    """E(X + tU, exp(t W×) D): the energy along a motion of the points and a rotation of the triads
    (the finite form of eqs. 71–72, through `jaxrod.rotate_triads`)."""
    moved = jaxrod.Rod(rod.X + t * U, jaxrod.rotate_triads(rod.D, t * W), rod.ds, rod.closed)
    return jaxrod.energy(moved, mod)


@jax.jit
def _power(rod, mod, U, W):
    """dE/dt at t = 0 along (U, W), by forward-mode differentiation of `jaxrod.energy`."""
    t0 = jnp.zeros((), rod.X.dtype)
    return jax.jvp(lambda t: _energy_at(rod, mod, U, W, t), (t0,), (jnp.ones_like(t0),))[1]


def _motion(seed, rod):
    """Random point velocities U of size Δs and angular velocities W of size 1 rad: both change the
    strains by O(1) per unit t."""
    rng = np.random.default_rng(seed)
    U = float(rod.ds) * rng.standard_normal(rod.X.shape)
    W = rng.standard_normal((rod.n_triads, 3))
    return jnp.asarray(U), jnp.asarray(W)


def _power_terms(f, n, U, W, ds):
    """The per-node terms of Σ (f·U + n·Ω) Δs (eq. 83)."""
    ds = float(ds)
    return np.concatenate([np.sum(f * U, -1) * ds, np.sum(n * W, -1) * ds])


@pytest.mark.parametrize("closed,kappa", CASES)
def test_power_identity(closed, kappa):
    """dE/dt at t = 0 along (U, Ω) equals Σ (f·U + n·Ω) Δs (eq. 83 with Ẇ = dE/dt), for the hand
    loads of eqs. (84)–(85), with dE/dt by forward-mode differentiation of `jaxrod.energy`."""
    rod, mod = problem(6, closed, kappa)
    U, W = _motion(60, rod)
    dE = float(_power(rod, mod, U, W))
    fh, nh = hand_rod_loads_jit(rod, mod)
    terms = _power_terms(np.asarray(fh), np.asarray(nh), np.asarray(U), np.asarray(W), rod.ds)
    # Both sides are sums of ~2M products, each exact to O(10 eps): error ≲ 1e-14 Σ|terms|; bound
    # RTOL.
    assert abs(dE - terms.sum()) < RTOL * np.abs(terms).sum()
    # Non-vacuous: the power is not small compared with its terms.
    assert abs(terms.sum()) > 1e-3 * np.abs(terms).sum()


@pytest.mark.parametrize("closed,kappa", CASES)
def test_gradient_matches_finite_differences(closed, kappa):
    """Central differences of `jaxrod.energy` along random (δX, δΩ) against
    Σ (∂E/∂X·δX + (Σᵢ Dⁱ × ∂E/∂Dⁱ)·δΩ) from `jaxrod.energy_gradient` and from the hand loads, for
    the point part, the triad part and both together (no cancellation between them hides a bug)."""
    rod, mod = problem(7, closed, kappa)
    U, W = _motion(70, rod)
    # In these units the strains move by O(1) per unit t and deviate from their rest values by ~0.1
    # (the noise of the bank), so the scale of t is at least 0.1: h = eps^(1/3)·0.1 ≈ 6e-7. Errors
    # of (E(h) − E(−h))/2h relative to Σ|terms|: truncation (h²/6)|E'''| ≲ (h/0.1)² ≈ 4e-11
    # (measured 1.4·h², i.e. 5e-13); round-off ~ eps·E/(h·Σ|terms|) ≈ 6e-11 (E ~ 15, Σ|terms| ~ 70).
    # Measured ≤ 5e-11. Tolerance 1e-7 (×1000 margin), while a wrong sign or factor gives O(1).
    h = EPS ** (1 / 3) * 0.1
    gX, gO = energy_gradient(rod, mod)
    fh, nh = hand_rod_loads_jit(rod, mod)
    ds = float(rod.ds)
    for U_, W_ in ((U, W), (U, 0 * W), (0 * U, W)):
        fd = (float(_energy_at(rod, mod, U_, W_, h)) - float(_energy_at(rod, mod, U_, W_, -h))) / (2 * h)
        for f_, n_ in (
            (np.asarray(gX) / ds, np.asarray(gO) / ds),
            (np.asarray(fh), np.asarray(nh)),
        ):
            terms = _power_terms(f_, n_, np.asarray(U_), np.asarray(W_), ds)
            assert abs(fd - terms.sum()) < 1e-7 * np.abs(terms).sum()


# --------------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------------

A_FIXED, B_FIXED = (0.7, 1.3, 1.9), (11.0, 23.0, 37.0)


def _moduli_fixed(kappa=(0.0, 0.0, 0.0)):
    return jaxrod.Moduli(jnp.array(A_FIXED), jnp.array(B_FIXED), jnp.array(kappa))


def test_straight_unstressed_rod_has_zero_loads():
    rod = jaxrod.straight(M_OPEN, 3.0, twist=0.0, dtype=jnp.float64)
    mod = _moduli_fixed()
    f, n = rod_loads(rod, mod)
    # Exact in exact arithmetic. In floats the edges X[j+1] − X[j] = Δs(1 + O(eps·j)), so the
    # stretch strain is O(M eps), F ~ b M eps and f ~ F/Δs. Bound 100·eps·max(b)·M/Δs ≈ 8e-10
    # (loose on purpose: any genuine load of this rod would be O(b) or O(a/Δs²) ≳ 1).
    ds = float(rod.ds)
    bound = 100 * EPS * max(B_FIXED) * M_OPEN / ds
    assert np.abs(np.asarray(f)).max() < bound
    assert np.abs(np.asarray(n)).max() < bound
    assert float(energy(rod, mod)) < bound * ds
    F, N = internal_loads(rod, mod)
    assert np.abs(np.asarray(F)).max() < bound * ds and np.abs(np.asarray(N)).max() < bound * ds


@pytest.mark.parametrize("twist", [0.5, -1.25])
def test_straight_twisted_rod_end_couples(twist):
    """A straight open rod whose triads turn by α = 2π·twist/M about e_z from one triad to the next:
    on every link K = (0, 0, sin α/Δs) and D̃³ = cos α e_z (eqs. 88–89), so N = a₃ sin α cos α/Δs e_z
    is constant, and F = 0. Interior couples vanish; the free ends (N = 0 beyond them, eq. 56) need
    n[0] = −N/Δs and n[M−1] = +N/Δs. With the intrinsic twist κ₃ = sin α/Δs all loads vanish."""
    M, L = M_OPEN, 2.0
    rod = jaxrod.straight(M, L, twist=twist, dtype=jnp.float64)
    mod = _moduli_fixed()
    ds, alpha, a3 = L / M, 2 * math.pi * twist / M, A_FIXED[2]
    Nz = a3 * math.sin(alpha) * math.cos(alpha) / ds
    n_exact = np.zeros((M, 3))
    n_exact[0, 2], n_exact[-1, 2] = -Nz / ds, Nz / ds
    f, n = rod_loads(rod, mod)
    # The closed form is exact for the discrete rod; the only errors are the round-off of building
    # the triads from cos/sin (O(eps)) and of the differences of X (O(M eps)): RTOL relative to
    # |n|max, and the same absolute bound for f (whose exact value is 0).
    assert relerr(n, n_exact) < RTOL
    assert np.abs(np.asarray(f)).max() < RTOL * abs(Nz / ds)
    E_exact = 0.5 * a3 * (math.sin(alpha) / ds) ** 2 * (M - 1) * ds
    assert abs(float(energy(rod, mod)) - E_exact) < RTOL * E_exact
    # Matching intrinsic twist: unstressed (same bound, relative to the mismatched case's loads).
    f0, n0 = rod_loads(rod, _moduli_fixed((0.0, 0.0, math.sin(alpha) / ds)))
    assert np.abs(np.asarray(f0)).max() < RTOL * abs(Nz / ds)
    assert np.abs(np.asarray(n0)).max() < RTOL * abs(Nz / ds)


@pytest.mark.parametrize("M", [8, M_CLOSED])
def test_untwisted_ring_closed_form(M):
    """`jaxrod.ring(M, R, twist=0)`: D¹ = r (radial), D² = t × r = −e_z, D³ = t, neighbouring triads
    turned by α = 2π/M about e_z = −D². Then (eqs. 84–89):

    * edges e_k = 2R sin(α/2) t_k, so Γ = (0, 0, sinc), sinc = sin(α/2)/(α/2) < 1, and
      F = b₃ (sinc − 1) t_k: the discrete ring is slightly compressed;
    * K = (0, −sin α/Δs, 0) and D̃² = −cos α e_z, so N = a₂ sin α cos α/Δs e_z on every link (a₂,
      not a₁);
    * f[k] = −(F[k+1] − F[k])/Δs = 2 b₃ (sinc − 1) sin(α/2)/Δs r̂(θ_{k+½}) (inward: it holds the ring
      against re-expanding), and n = 0 (N is constant and e_k ∥ F).
    """
    R = 1.3
    rod = jaxrod.ring(M, R, 0, dtype=jnp.float64)
    mod = _moduli_fixed()
    a2, b3 = A_FIXED[1], B_FIXED[2]
    ds, alpha = 2 * math.pi * R / M, 2 * math.pi / M
    sinc = math.sin(alpha / 2) / (alpha / 2)
    th = (np.arange(M) + 0.5) * alpha
    rhat = np.stack([np.cos(th), np.sin(th), np.zeros(M)], -1)
    f_exact = 2 * b3 * (sinc - 1) * math.sin(alpha / 2) / ds * rhat
    f, n = rod_loads(rod, mod)
    # Exact for the discrete ring, but ill-conditioned in floats: the stretch strain Γ₃ − 1 ≈ −α²/24
    # comes from edges with O(eps·R) round-off, and f is a difference of neighbouring F,
    # |ΔF| ≈ α|F|. So the relative error of f is ~ c·eps·24/α⁴ with c ~ 10 roundings (measured
    # 2.5e-11 at M = 31, c ≈ 8). Bound with c = 100: 1.4e-12 at M = 8, 1.3e-10 at M = 23 — far below
    # what a wrong load gives (a₁ ↔ a₂, a missing factor: O(1)).
    assert relerr(f, f_exact) < 100 * EPS * 24 / alpha**4
    F, N = internal_loads(rod, mod)
    N_exact = np.tile([0.0, 0.0, a2 * math.sin(alpha) * math.cos(alpha) / ds], (M, 1))
    assert relerr(N, N_exact) < RTOL  # O(10 eps) from cos/sin and 4 products
    # n = 0: compared with the size of its two (cancelling) contributions, |N|/Δs.
    assert np.abs(np.asarray(n)).max() < RTOL * np.abs(N_exact).max() / ds
    E_exact = 0.5 * M * ds * (a2 * (math.sin(alpha) / ds) ** 2 + b3 * (sinc - 1) ** 2)
    # The bending term dominates (a₂/Δs² ≫ b₃ α⁴): O(10 eps) relative; bound RTOL.
    assert abs(float(energy(rod, mod)) - E_exact) < RTOL * E_exact


@pytest.mark.parametrize("closed", [True, False])
def test_both_arrangements_of_the_energy_gradient_agree(closed):
    """`energy_gradient` differentiates the gather on whole arrays below `ROWS_FROM` triads and on
    component rows from it: the same chain rule of the same energy, so the two agree to round-off (on
    a bent, twisted rod with intrinsic curvature, closed and open; measured: bit for bit), and the
    switch sits where it says."""
    from jaxrod.loads import loads

    m = jaxrod.Moduli([0.3, 0.25, 0.2], [54.0, 50.0, 40.0], [0.1, -0.2, 0.3])
    rod = jaxrod.ring(64, 2.5, 5, perturbation=(2, 0.1)) if closed else jaxrod.straight(64, 6.0)
    k = jax.random.split(jax.random.PRNGKey(3), 2)
    X = rod.X + 0.01 * jax.random.normal(k[0], rod.X.shape)
    rod = eqx.tree_at(
        lambda r: (r.X, r.D), rod, (X, jaxrod.rotate_triads(rod.D, 0.1 * jax.random.normal(k[1], (64, 3))))
    )
    a, b = loads._gradient_rows(rod, m), loads._gradient_gathered(rod, m)
    for x, y in zip(a, b):
        assert jnp.max(jnp.abs(x - y)) <= 1e-14 * jnp.max(jnp.abs(y))  # a reordering of O(1) sums
    small = loads.energy_gradient(rod, m)
    assert all(jnp.array_equal(x, y) for x, y in zip(small, b))  # 64 < ROWS_FROM: the gathered form
    big = (
        jaxrod.ring(loads.ROWS_FROM, 2.5, 5, perturbation=(2, 0.1))
        if closed
        else jaxrod.straight(loads.ROWS_FROM, 6.0)
    )
    assert all(
        jnp.array_equal(x, y) for x, y in zip(loads.energy_gradient(big, m), loads._gradient_rows(big, m))
    )
