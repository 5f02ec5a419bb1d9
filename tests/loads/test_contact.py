"""`jaxrod.loads.contact`: the segment–segment distance against an independent exact evaluation, the
contact energy against an independent NumPy sum (`jaxrod._reference.contact`), its gradient against
finite differences, the invariances a correct pair potential has (zero net force and torque), the two
search methods against each other, the overflow error, and the exclusion of neighbours.

All in float64 (`tests/conftest.py`); every tolerance is justified where it is used.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod._reference.contact import gauss_nodes, numpy_contact_energy
from jaxrod.loads import contact
from jaxrod.loads.contact import QUADRATURE, SHARPNESS, Contact, segment_distance

EPS = float(np.finfo(np.float64).eps)
D_CONTACT = 0.1  # d of most tests


# --------------------------------------------------------------------------------------------------
# Independent references (NumPy)
# --------------------------------------------------------------------------------------------------


def brute_distance(P0, P1, Q0, Q1):
    """The minimum of the convex quadratic |P(s) − Q(t)|² over [0, 1]² by enumeration: the interior
    stationary point if it lies inside, else the best of the four edges, each a clamped 1-D minimum (no
    branch logic shared with the library's Ericson algorithm)."""
    d1, d2 = P1 - P0, Q1 - Q0

    def dist(s, t):
        return np.linalg.norm(P0 + s * d1 - Q0 - t * d2)

    cands = []
    A = np.array([[d1 @ d1, -d1 @ d2], [-d1 @ d2, d2 @ d2]])
    rhs = np.array([-(d1 @ (P0 - Q0)), d2 @ (P0 - Q0)])
    if abs(np.linalg.det(A)) > 1e-12 * (d1 @ d1) * (d2 @ d2):
        s, t = np.linalg.solve(A, rhs)
        if 0 <= s <= 1 and 0 <= t <= 1:
            cands.append(dist(s, t))
    for s in (0.0, 1.0):  # edges s fixed: t minimizes |P(s) − Q0 − t d2|
        t = np.clip((P0 + s * d1 - Q0) @ d2 / (d2 @ d2), 0, 1) if d2 @ d2 > 0 else 0.0
        cands.append(dist(s, t))
    for t in (0.0, 1.0):
        s = np.clip((Q0 + t * d2 - P0) @ d1 / (d1 @ d1), 0, 1) if d1 @ d1 > 0 else 0.0
        cands.append(dist(s, t))
    return min(cands)


# --------------------------------------------------------------------------------------------------
# Configurations
# --------------------------------------------------------------------------------------------------


def open_rod(X):
    """An open `jaxrod.Rod` through the points `X` (identity triads: the contact energy does not see D);
    Δs the mean segment length."""
    X = np.asarray(X, np.float64)
    ds = np.linalg.norm(np.diff(X, axis=0), axis=1).mean()
    return jaxrod.Rod(X, np.tile(np.eye(3), (len(X) - 1, 1, 1)), ds, closed=False)


def tangle(seed=0, n_helix=40, n_cross=15, cross_y=0.53):
    """A tight helix (2 turns, pitch 0.08 < d: its turns touch) and a straight rod grazing its surface,
    both jittered by 0.01: several pairs in contact at various distances, within a rod and across."""
    rng = np.random.default_rng(seed)
    th = np.linspace(0, 4 * np.pi, n_helix + 1)
    H = np.stack([0.5 * np.cos(th), 0.5 * np.sin(th), 0.08 * th / (2 * np.pi)], 1)
    x = np.linspace(-1, 1, n_cross + 1)
    L = np.stack([x, np.full_like(x, cross_y), np.full_like(x, 0.05)], 1)
    H += 0.01 * rng.standard_normal(H.shape)
    L += 0.01 * rng.standard_normal(L.shape)
    return open_rod(H), open_rod(L)


def squashed_ring(n=300, seed=0):
    """A closed ring flattened into a long loop whose two sides are 0.07 < d apart (self-contact along
    its length), and a straight rod across it: enough segments for the cell list."""
    ring = jaxrod.ring(n, 1.0, 0)
    X = np.array(ring.X)
    X[:, 1] *= 0.035
    X += 0.005 * np.random.default_rng(seed).standard_normal(X.shape)
    x = np.linspace(-0.2, 0.2, 21)
    L = np.stack([np.full_like(x, 0.3), x, np.full_like(x, 0.06)], 1)
    return jaxrod.Rod(X, ring.D, ring.ds, closed=True), open_rod(L)


def points_of(rods):
    return tuple(r.X for r in rods)


def with_points(rods, Xs):
    return tuple(eqx.tree_at(lambda r: r.X, r, X) for r, X in zip(rods, Xs))


def energy_fn(term, rods):
    """A jitted E(X of each rod) for fixed triads."""
    return jax.jit(lambda Xs: term.energy(with_points(rods, Xs), 0.0))


# --------------------------------------------------------------------------------------------------
# Segment distance
# --------------------------------------------------------------------------------------------------

seg_dist = jax.jit(segment_distance)


def test_segment_distance_against_enumeration():
    rng = np.random.default_rng(1)
    cases = [rng.standard_normal((4, 3)) for _ in range(300)]  # generic skew pairs
    # Exactly parallel: overlapping, end to end with a gap, collinear; antiparallel; nearly parallel.
    e = np.array([1.0, 0, 0])
    cases += [
        np.array([[0, 0, 0], e, [0.3, 0.2, 0], [1.5, 0.2, 0]]),
        np.array([[0, 0, 0], e, [2, 0.1, 0], [3, 0.1, 0]]),
        np.array([[0, 0, 0], e, [2, 0, 0], [3, 0, 0]]),
        np.array([[0, 0, 0], e, [1.5, 0.2, 0], [0.3, 0.2, 0]]),
        np.array([[0, 0, 0], e, [0.3, 0.2, 0], [1.5, 0.2 + 1e-9, 0]]),
        np.array([[0, 0, 0], [0, 0, 0], [0.3, 0.2, 0], [1.5, 0.2, 0]]),  # a point and a segment
    ]
    P = np.stack(cases)
    got = np.asarray(seg_dist(*[P[:, i] for i in range(4)]))
    want = np.array([brute_distance(*c) for c in cases])
    # Both are exact minimizations in a few dozen flops on O(1) numbers: agreement to ~10 eps; 1e-13
    # absolute leaves a margin of ~50 (a wrong branch errs by O(0.1)).
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    # Closed forms: parallel segments 0.2 apart that overlap; skew perpendicular segments whose
    # projections cross, 0.7 apart in z; collinear with a gap of 1.
    np.testing.assert_allclose(got[300:303], [0.2, math.hypot(1, 0.1), 1.0], atol=1e-15)
    skew = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0.7], [0, 1, 0.7]])
    assert float(seg_dist(*skew)) == pytest.approx(0.7, abs=1e-15)


def test_segment_distance_dense_sampling():
    """Against a brute force of another kind: the minimum over a 401 × 401 grid of (s, t). The grid
    minimum is ≥ the true one and exceeds it by at most |∇|·h/2 ≤ (|d1| + |d2|)/800 (h = 1/400), the
    bound asserted."""
    rng = np.random.default_rng(2)
    s = np.linspace(0, 1, 401)
    for _ in range(20):
        P0, P1, Q0, Q1 = rng.standard_normal((4, 3))
        pts_p = P0 + s[:, None] * (P1 - P0)
        pts_q = Q0 + s[:, None] * (Q1 - Q0)
        grid = np.sqrt(((pts_p[:, None] - pts_q[None]) ** 2).sum(-1)).min()
        got = float(seg_dist(P0, P1, Q0, Q1))
        assert got <= grid + 1e-14
        assert grid - got <= (np.linalg.norm(P1 - P0) + np.linalg.norm(Q1 - Q0)) / 800


grad_dist = jax.jit(jax.grad(lambda P: segment_distance(P[0], P[1], P[2], P[3])))
hess_dist = jax.jit(jax.hessian(lambda P: segment_distance(P[0], P[1], P[2], P[3])))


def central_difference(f, x, h):
    """(f(x + h e_i) - f(x - h e_i))/2h for every component i of x: shape x.shape + f's shape."""
    out = []
    for idx in np.ndindex(x.shape):
        xp, xm = x.copy(), x.copy()
        xp[idx] += h
        xm[idx] -= h
        out.append((np.asarray(f(xp)) - np.asarray(f(xm))) / (2 * h))
    return np.stack(out).reshape(x.shape + np.shape(out[0]))


@pytest.mark.parametrize(
    "P",
    [
        pytest.param([[0, 0, 0], [1, 0.2, 0.1], [0.3, -0.8, 0.4], [0.6, 0.9, 0.3]], id="skew-interior"),
        pytest.param([[0, 0, 0], [1, 0, 0], [1.4, 0.5, 0.3], [2, 1, 0.1]], id="end-to-segment"),
        pytest.param([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], id="collinear-end-to-end"),
        pytest.param([[0, 0, 0], [1, 0, 0], [1.5, 0.3, 0.2], [2.5, 0.3, 0.2]], id="parallel-disjoint"),
    ],
)
def test_segment_distance_gradient_where_smooth(P):
    """Where the closest points are unique the distance is smooth: its gradient (the envelope rule)
    equals central differences. Step h = ε^(1/3) ≈ 6e-6 balances truncation h²|Δ'''| ~ 4e-11 and
    round-off ε/h ~ 4e-11 on O(1) numbers; 1e-8 leaves a margin of ~100."""
    P = np.asarray(P, np.float64)
    g = np.asarray(grad_dist(P))
    fd = central_difference(lambda x: float(seg_dist(*x)), P, EPS ** (1 / 3))
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-8)
    # Second derivatives (of the envelope rule, differentiated again) against differences of it: same
    # step; the entries are O(1/Δ) ~ 1 and each difference carries truncation and round-off ~4e-11:
    # 1e-7 leaves a margin of ~100.
    H = np.asarray(hess_dist(P)).reshape(12, 12)
    fdH = central_difference(grad_dist, P, EPS ** (1 / 3)).reshape(12, 12)
    np.testing.assert_allclose(H, fdH.T, rtol=0, atol=1e-7)


@pytest.mark.parametrize(
    "P",
    [
        pytest.param([[0, 0, 0], [1, 0, 0], [0.3, 0.2, 0], [1.5, 0.2, 0]], id="parallel-overlapping"),
        pytest.param([[0, 0, 0], [1, 0, 0], [1.5, 0.2, 0], [0.3, 0.2, 0]], id="antiparallel"),
        pytest.param([[0, 0, 0], [1, 0, 0], [0.5, -1, 0], [0.5, 1, 0]], id="crossing"),
        pytest.param([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 1, 0]], id="touching-ends"),
        pytest.param([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0]], id="identical"),
        pytest.param([[0.2, 0.3, 0], [0.2, 0.3, 0], [0, 0, 0], [1, 0, 0]], id="zero-length"),
        pytest.param([[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]], id="all-coincident"),
    ],
)
def test_segment_distance_derivatives_finite_at_degenerate(P):
    """At kinks (parallel overlap, Δ = 0) the gradient is a subgradient: finite, and so is the Hessian.
    Translating both segments together leaves Δ unchanged: the gradient's components sum to zero."""
    P = np.asarray(P, np.float64)
    g, H = np.asarray(grad_dist(P)), np.asarray(hess_dist(P))
    assert np.all(np.isfinite(g)) and np.all(np.isfinite(H))
    np.testing.assert_allclose(g.sum(0), 0, atol=1e-15)
    # A translation perpendicular to everything is a smooth direction: derivative = difference quotient.
    if float(seg_dist(*P)) > 0:
        n = np.zeros_like(P)
        n[:2] = [0, 1, 0] if P[2, 1] > 0 else [0, -1, 0]  # move P away from Q along y
        h = 1e-6
        fd = (float(seg_dist(*(P - h * n))) - float(seg_dist(*(P + h * n)))) / (2 * h)
        assert float(np.sum(g * (-n))) == pytest.approx(fd, abs=1e-9)


# --------------------------------------------------------------------------------------------------
# Energy
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "method, quadrature", [("all_pairs", QUADRATURE), ("cells", QUADRATURE), ("all_pairs", 3)]
)
def test_energy_against_numpy(method, quadrature):
    rods = tangle()
    term = Contact(D_CONTACT, 2.5, method=method, quadrature=quadrature).prepare(rods)
    E = float(jax.jit(lambda r: term.energy(r, 0.0))(rods))
    beta = SHARPNESS / D_CONTACT
    want = numpy_contact_energy(rods, D_CONTACT, 2.5, beta, term.exclude, quadrature)
    # The configuration is not trivial: point pairs overlap by a good fraction of d.
    assert want > 2.5 * (0.02**2) * 5
    # Same sum of O(1000) terms of O(1e-4), each with ~30 flops, the nodes computed two ways (to ~1e-16):
    # round-off ~1e-14 relative; 1e-12.
    assert E == pytest.approx(want, rel=1e-12)


def test_quadrature_rule():
    """The library's Gauss–Legendre rule (NumPy's `leggauss`) against Golub–Welsch (the reference), and
    its defining property: exact for the monomials of degree ≤ 2n − 1 (∫₀¹ sᵐ ds = 1/(m + 1)), not 2n."""
    for n in (1, 2, 3, 5):
        s, w = contact.gauss_legendre(n)
        s_ref, w_ref = gauss_nodes(n)
        # Both to a few ε (eigenvalues of an O(1) symmetric matrix, or Newton on the polynomial).
        np.testing.assert_allclose(s, s_ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose(w, w_ref, rtol=0, atol=1e-14)
        for m in range(2 * n):
            assert float(w @ s**m) == pytest.approx(1 / (m + 1), abs=1e-14)
        assert abs(float(w @ s ** (2 * n)) - 1 / (2 * n + 1)) > 1e-6


def test_energy_drops_pairs_beyond_cutoff_only_below_round_off():
    """Two parallel segments: just inside the cutoff r the pair's energy is ≤ ε k d² (what is dropped
    beyond r is below the round-off of one pair in full contact), beyond r it is exactly 0, and at
    Δ = d/2 it is the quadrature of the spring value k(d/2)² to within the softplus correction
    (ln(1+e^(−βd/2))/β)."""
    k = 3.0
    term = Contact(D_CONTACT, k, exclude=1)
    r = float(term.cutoff())
    beta = SHARPNESS / D_CONTACT
    assert r == pytest.approx(D_CONTACT + math.log(1 / (math.sqrt(EPS) * SHARPNESS)) / beta, rel=1e-14)

    def pair(gap):
        return (open_rod([[0, 0, 0], [1, 0, 0]]), open_rod([[0, gap, 0], [1, gap, 0]]))

    E = jax.jit(lambda rods: term.energy(rods, 0.0))
    assert 0 < float(E(pair(r * (1 - 1e-9)))) <= k * EPS * D_CONTACT**2
    assert float(E(pair(r * (1 + 1e-9)))) == 0.0
    # The segments (length 1 ≫ r) are 1/√3 apart between their different Gauss points (QUADRATURE = 2):
    # only the point pairs facing each other count, Σ_p w_p² φ(d/2) = φ(d/2)/2.
    assert QUADRATURE == 2
    exact = k * (np.logaddexp(0, beta * D_CONTACT / 2) / beta) ** 2 / 2
    assert float(E(pair(D_CONTACT / 2))) == pytest.approx(exact, rel=1e-14)
    assert exact == pytest.approx(k * (D_CONTACT / 2) ** 2 / 2, rel=1e-3)  # e^(−10)/10·2 ≈ 1e-5


def tangle_gradient(method="all_pairs"):
    rods = tangle()
    term = Contact(D_CONTACT, 2.5, method=method).prepare(rods)
    f = energy_fn(term, rods)
    return rods, term, f, jax.jit(jax.grad(f))


def test_gradient_matches_finite_differences():
    rods, _, f, g = tangle_gradient()
    Xs = points_of(rods)
    G = g(Xs)
    # Central differences in every component. h = ε^(1/3)·d ≈ 6e-7: truncation h²·|E'''| with
    # |E'''| ~ k β (β = 200) gives ~2e-10, round-off ε|E|/h ~ 1e-12, against max|∇E| ~ 0.1: ≤ 1e-8
    # relative. The bound 1e-6 of the brief holds with a margin of ~100.
    h = EPS ** (1 / 3) * D_CONTACT
    for ir in range(len(Xs)):
        X = np.asarray(Xs[ir])

        def fi(x, ir=ir):
            return float(f(tuple(jnp.asarray(x) if j == ir else Xs[j] for j in range(len(Xs)))))

        fd = central_difference(fi, X, h)
        scale = max(float(jnp.abs(Gi).max()) for Gi in G)
        np.testing.assert_allclose(np.asarray(G[ir]), fd, rtol=0, atol=1e-6 * scale)
    assert max(float(jnp.abs(Gi).max()) for Gi in G) > 1e-3  # there are forces to compare


def test_forces_are_internal():
    """A pair potential of distances is invariant under translations and rotations: Σ f = 0 and
    Σ X × f = 0. Round-off: each of the N ~ 100 forces carries ~1e-16 relative error; relative to Σ|f|
    (and Σ|X||f|) the sums are ≤ ~1e-15; 1e-13 is a margin of ~100. A wrong sign on one end of a pair
    breaks both at O(1)."""
    rods, _, _, g = tangle_gradient()
    F = -np.concatenate([np.asarray(x) for x in g(points_of(rods))])
    X = np.concatenate([np.asarray(r.X) for r in rods])
    assert np.abs(F.sum(0)).max() <= 1e-13 * np.abs(F).sum()
    torque = np.cross(X, F).sum(0)
    assert np.abs(torque).max() <= 1e-13 * (np.linalg.norm(X, axis=1) * np.linalg.norm(F, axis=1)).sum()


def test_triads_feel_no_contact():
    rods, term, _, _ = tangle_gradient()
    gD = jax.jit(jax.grad(lambda rs: term.energy(rs, 0.0)))(rods)
    assert all(float(jnp.abs(r.D).max()) == 0.0 for r in gD)


@pytest.fixture(params=["dense", "cell_list"])
def search_stage(request, monkeypatch):
    """The first stage of the candidate search: the bounding spheres of all pairs (below `CELLS_FROM`
    segments, as for the rods here) or a cell list (forced by lowering `CELLS_FROM`, read at trace time)."""
    if request.param == "cell_list":
        monkeypatch.setattr(contact, "CELLS_FROM", 1)
    return request.param


def test_cells_equal_all_pairs(search_stage):
    rods = squashed_ring()
    S = sum(r.D.shape[0] for r in rods)
    assert S < contact.CELLS_FROM or search_stage == "cell_list"  # the dense first stage
    terms = {m: Contact(D_CONTACT, 1.0, method=m).prepare(rods) for m in ("all_pairs", "cells")}
    vg = {m: jax.jit(jax.value_and_grad(energy_fn(t, rods))) for m, t in terms.items()}
    (Ea, Ga), (Ec, Gc) = (vg[m](points_of(rods)) for m in ("all_pairs", "cells"))
    assert float(Ea) > 0.1 * 150 * (0.03**2)  # self-contact all along the loop
    # The same pairs within the cutoff, summed in another order: round-off, ~1e-15 relative; 1e-12.
    assert float(Ec) == pytest.approx(float(Ea), rel=1e-12)
    for a, c in zip(Ga, Gc):
        np.testing.assert_allclose(np.asarray(c), np.asarray(a), rtol=0, atol=1e-12 * float(jnp.abs(a).max()))


def test_cell_list_overflow_raises(search_stage):
    rods = squashed_ring()
    term = Contact(D_CONTACT, 1.0, method="cells", capacity=4).prepare(rods)
    assert term.capacity == 4  # given values are kept
    with pytest.raises(Exception, match=r"capacity=4, but a segment had between \d+ and \d+"):
        jax.block_until_ready(jax.jit(lambda r: term.energy(r, 0.0))(rods))
    with pytest.raises(Exception, match="capacity=4"):
        jax.block_until_ready(jax.jit(jax.grad(lambda r: term.energy(r, 0.0)))(rods))
    needed = term.needed_capacity(rods)
    assert Contact(D_CONTACT, 1.0, method="cells").prepare(rods).capacity >= needed


def test_neighbours_of_straight_rods_do_not_repel():
    """With the default exclusion a straight open rod and a circular ring (Δs < d: several neighbours
    lie within d along the rod) feel no contact force at all; with exclude = 1 they would."""
    for rod in (jaxrod.straight(40, 1.0), jaxrod.ring(64, 0.4, 1)):
        d = 2.5 * float(rod.ds)
        term = Contact(d, 1.0).prepare((rod,))
        assert term.exclude == math.ceil(float(term.cutoff()) / float(rod.ds)) + 1
        E, G = jax.value_and_grad(
            lambda X, term=term: term.energy((eqx.tree_at(lambda r: r.X, rod, X),), 0.0)
        )(rod.X)
        assert float(E) == 0.0 and float(jnp.abs(G).max()) == 0.0
        assert float(energy_fn(Contact(d, 1.0, exclude=1), (rod,))((rod.X,))) > 0
        with pytest.raises(ValueError, match="exclude must exceed d/Δs"):
            Contact(d, 1.0, exclude=1).check((rod,), "Scene")


def test_prepare_is_needed_under_jit():
    rods = tangle()
    term = Contact(D_CONTACT)
    with pytest.raises(ValueError, match=r"term.prepare\(rods\)"):
        jax.jit(lambda r: term.energy(r, 0.0))(rods)
    # Eagerly it prepares itself, to the same value.
    assert float(term.energy(rods, 0.0)) == float(term.prepare(rods).energy(rods, 0.0))


def test_parameters_are_differentiable_and_vmappable():
    rods = tangle()
    term = Contact(D_CONTACT, 2.5).prepare(rods)
    f = jax.jit(lambda d: eqx.tree_at(lambda c: c.distance, term, d).energy(rods, 0.0))
    ds = jnp.array([0.09, 0.1, 0.11])
    np.testing.assert_allclose(jax.vmap(f)(ds), [f(x) for x in ds], rtol=1e-14)
    # dE/dd through both d and the default β = SHARPNESS/d; h = ε^(1/3) d, as above.
    h = EPS ** (1 / 3) * D_CONTACT
    fd = (float(f(D_CONTACT + h)) - float(f(D_CONTACT - h))) / (2 * h)
    assert float(jax.grad(f)(jnp.asarray(D_CONTACT))) == pytest.approx(fd, rel=1e-6)


def test_springs_bound_the_point_hessian():
    """`springs` bounds the largest eigenvalue of each point's 3 × 3 block of the Hessian while the
    overlaps stay below d/2 (its stated condition, asserted first)."""
    rods = tangle(cross_y=0.58)
    term = Contact(D_CONTACT, 2.5).prepare(rods)
    segs = [
        (np.asarray(r.X)[kk], np.asarray(r.X)[kk + 1], ir, kk)
        for ir, r in enumerate(rods)
        for kk in range(len(r.X) - 1)
    ]
    gaps = [
        brute_distance(a0, a1, b0, b1)
        for p, (a0, a1, ra, ka) in enumerate(segs)
        for (b0, b1, rb, kb) in segs[p + 1 :]
        if ra != rb or abs(ka - kb) > term.exclude
    ]
    assert D_CONTACT / 2 < min(gaps) < D_CONTACT
    k_eff, kr = term.springs(rods)
    assert kr == 0.0
    H = jax.jit(jax.hessian(energy_fn(term, rods)))(points_of(rods))
    worst = max(
        np.abs(np.linalg.eigvalsh(np.asarray(H[ir][ir])[p, :, p, :])).max()
        for ir, r in enumerate(rods)
        for p in range(r.X.shape[0])
    )
    assert 0 < worst <= k_eff


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(distance=0.0), "distance must be positive"),
        (dict(distance=0.1, stiffness=-1.0), "stiffness must be positive"),
        (dict(distance=0.1, sharpness=float("nan")), "sharpness must be positive"),
        (dict(distance=0.1, exclude=0), "exclude must be an integer ≥ 1; got 0"),
        (dict(distance=0.1, capacity=0), "capacity must be an integer ≥ 1; got 0"),
        (dict(distance=0.1, method="grid"), "method must be one of 'auto', 'all_pairs', 'cells'; got 'grid'"),
        (dict(distance=0.1, quadrature=0), "quadrature must be an integer"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Contact(**kwargs)


def test_attributes_are_flat():
    a = Contact(0.2, 3.0, exclude=4).attributes()
    assert a == {
        "kind": "Contact",
        "distance": 0.2,
        "stiffness": 3.0,
        "sharpness": pytest.approx(SHARPNESS / 0.2),
        "exclude": 4,
        "capacity": -1,
        "method": "auto",
        "rods": [],
        "quadrature": QUADRATURE,
    }
