"""Contact: a smooth repulsion between non-neighbouring segments of the scene's rods (an energy term of
`jaxrod.loads.terms`, added to the elastic energy of eq. 70; its forces come by automatic
differentiation like every other load).

**The energy.** For every pair of segments (a, b) of the rods (edges X[k−1]→X[k] of a closed rod,
X[k]→X[k+1] of an open one, `jaxrod.Rod`), within one rod or across rods, that is not excluded,

    E = k Σ_(a,b) ψ_ab,    ψ_ab = Σ_p Σ_q w_p w_q φ(|A(s_p) − B(s_q)|),
    φ(ρ) = [ (1/β) log(1 + exp(β (d − ρ))) ]²,

the barrier φ of the distance between points of the two segments, A(s) = A0 + s(A1 − A0), integrated
along both by the Gauss–Legendre rule of `quadrature` points (s_p, w_p) on [0, 1] (`gauss_legendre`,
default `QUADRATURE` = 2; the weights sum to 1, so a pair's ψ is a mean of φ over the two segments and
k keeps its meaning), d the contact distance, k the stiffness and β the sharpness. φ is the IMC penalty
of Tong, Choi & Jawed, "A fully implicit method for robust frictional contact handling in elastic
rods", Extreme Mech. Lett. 58 (2023) 101924: the square of a softplus, i.e. of a smoothed ramp
max(d − ρ, 0). Its integration along both segments is the section-to-section interaction potential
(SSIP) of Grill, Wall & Meier, "A computational model for molecular interactions between curved slender
fibers undergoing large 3D deformations with a focus on electrostatic, van der Waals and repulsive
steric forces", arXiv:1907.12997 (2019; Int. J. Numer. Methods Eng. 2020): a pair potential of the
distance between cross-sections, integrated by Gauss quadrature along both fibres' centerlines (two
nested 1-D integrals), with a steep repulsive law for steric contact. Such a potential depends on the
points, not on a closest-point projection, so it has no singularity where the curves are parallel.

- Why not the segment–segment distance Δ_ab (`segment_distance`, the energy until issue 31)? Its
  minimum is not smooth where segments are parallel, which is where plectonemes, bundles and linked
  rings touch: between two parallel strands the closest point jumps from one end of a segment to the
  other under a tilt of ±1e-6 rad, moving a force of 4.0 (of 15.3) between the end nodes, and gradients
  through a run with such contacts missed central differences by 0.4 %. ψ has no minimum: it is C^∞ in
  the points wherever no two quadrature points of a pair coincide (strands apart), and forces are
  continuous under tilting and sliding and mirror-symmetric for symmetric configurations
  (`tests/loads/test_contact_smooth.py`).
- The quadrature count: sliding one straight strand past another (parallel or crossing), ψ summed over
  the strand's segments is not exactly invariant; the corrugation (max − min)/mean of a segment's energy
  over one spacing, measured (`scripts/bench/bench_contact_pairs.py --parts corrugation`, gaps 0.5 …
  0.95 d), is with Q = 2 at most 9e-3 parallel and 5e-2 crossing for Δs = d/2 (6e-5 and 3e-4 for
  Δs = d/4), below the segment-distance energy's (5e-2 and 7e-2 at Δs = d/2) for every Δs ≤ d; Q = 1
  (midpoints) is worse than that everywhere, Q = 3 gains a factor 4–30 at 9/4 of the cost. Beyond
  Δs = d, Q = 2 corrugates more (up to 2.3 at Δs = 2d): rods coarser than d need `quadrature` 3–4, or
  better a finer rod.
- The effective contact distance. As Δs/d → 0 both energies tend to the same double integral
  (1/Δs²) ∫∫ φ over the two strands, so k and d mean what they did. For Δs ~ d a pair's ψ is the mean
  of φ over its points rather than φ at its closest points: a lighter contact at the same separation, so a
  pair pressed by a given load settles closer than before, and the largest force a pair law resists
  before the strands pass is smaller. Measured (`--parts distance`, the energy averaged over the
  sliding): at the load the segment-distance energy balanced at 0.9 d, the new settles at 0.845 /
  0.844 d (parallel / crossing strands) for Δs = d/4, 0.80 / 0.79 d for d/2 and 0.71 / 0.66 d for d;
  the largest force is 0.60, 0.40 and 0.20–0.25 of the old. The old energy's extra weight was an
  error of first order in Δs (the closest points of two segments are nearer than their points on
  average); for the same protection take k larger by the inverse ratio (docs/terms.md, Contact).
- For ρ ≪ d − 1/β, φ ≈ (d − ρ)²: a linear spring of constant φ'' = 2k on the overlap d − ρ, no
  singular barrier that can overflow when a large step overshoots. Its curvature is bounded for every
  β: φ''/k = 2[σ² + softplus·σ(1 − σ)] (σ the logistic of β(d − ρ)) has the supremum 2 × 1.0453 (at
  β(d − ρ) = 3.1), so the sharpness does not stiffen the explicit stability limit (`springs`).
- Beyond d the force decays as exp(−2β(ρ − d)): smoothly, without a kink at the onset of contact.
- The gradient is computed row by row over symmetric partner lists without a scatter in reverse mode
  (`symmetric_pair_sum`, a `jax.custom_jvp`), and second derivatives are exact.

**Units.** ρ, d and 1/β are lengths and φ is a length², so k is an energy per length², i.e. a force per
length, the unit of `Tether`'s stiffness: 2k is the spring constant of one pair in full contact.

**Choosing k and β.** A pair of segments in full contact (ρ < d − 1/β at all its point pairs) pressed
together by a force F settles at the mean overlap d − ρ ≈ F/(2k): to keep the overlap below a fraction
p of d, take k ≳ F/(2pd) (F the largest contact force expected, for instance a bending load a/ℓ² over
a contact length ℓ; over a contact length ℓ ≫ Δs it is shared by the (ℓ/Δs)·(d/Δs) pairs in range).
The default β = 20/d (`SHARPNESS`) makes the softplus differ from the ramp max(d − ρ, 0) by at most
ln 2/β = 3.5 % of d; a larger β is closer to a hard contact distance and shortens the range (below) but
makes the energy's curvature change over a shorter length 1/β, which an implicit or Newton solver must
resolve (IMC's K₁ = 15/δ for a tolerance δ is the same scale).

**Range.** φ is never exactly zero; point pairs farther apart than the range r = d + τ/β,
τ = ln(1/(√ε β d)) (ε the machine epsilon of the rods' dtype) are dropped: there φ(r) ≤ ε d², and the
weights of a pair sum to 1, so what is dropped of a pair is below ε d², the round-off of one pair in
full contact (k d²). A pair of segments whose distance Δ_ab (or, a weaker test, whose bounding spheres'
gap) is ≥ r has all its point pairs ≥ r apart (a point distance is ≥ the segments' minimum): so the
search may drop it, and both search methods give the same energy to round-off. In float64 with the
default β, r ≈ 1.75 d.

**Exclusion.** Two segments of one rod whose index distance along the rod (periodic for a closed rod)
is ≤ `exclude` are never paired: neighbours along a rod are within d of each other in space at rest
and must not repel. The segments at index distance e + 1 are (at rest, straight) e Δs apart at their
nearest ends, so the default `exclude = ⌈r/Δs⌉ + 1` (the largest over the rods) keeps every included
pair beyond the range r in the unstressed straight rod with one spacing to spare, for compression and
curvature. Segments of different rods are never excluded.

**Search.** The pairs are given as symmetric partner lists (`Contact.partners`: each pair in the rows
of both its segments, `(S, C)` segment indices and which slots to keep), found in one of two ways.

- *A fresh search, at every evaluation* (a direct call: `jaxrod.forces`, the energies,
  `jaxrod.stable_dt`, statics, `jaxrod.step`). Below `ALL_PAIRS_UP_TO` segments in all (static)
  every ordered pair (i, (i + m) mod S), m = 1..S − 1, is evaluated, the exclusion a NumPy mask fixed at
  trace time. From it on a two-stage candidate search: a cheap, not differentiated test on bounding
  spheres (midpoints m, lengths ℓ: |m_a − m_b| ≤ r + (ℓ_a + ℓ_b)/2, necessary for Δ_ab < r) on all
  pairs (`dense_candidates`, below `CELLS_FROM` segments) keeps the first `capacity` candidates of
  each segment (static; fixed array shapes, jittable); from `CELLS_FROM` on a cell list gives them
  (cells of side r + the longest segment about the midpoints, the segments of the 27 cells around a
  segment's own, `cell_candidates`; `capacity` is then the count in the 27 cells), filtered by the same
  test.
- *A neighbour list kept over the steps of a run* (`Contact.refresh`, `NeighbourList`): the drivers
  (`solve`, `simulate`, `ensemble`, `fit`: `jaxrod.integrate.engine.advance`) keep it in the state
  (`jaxrod.State.caches`) and give it to the step's energies (`with_cache`). It is the candidate
  search above at the range r + skin (`skin`, default `SKIN` × d = d/4), built at the start of the run
  with the segments' end points, and rebuilt after a step only when some end point has moved more
  than skin/2 since (Verlet's criterion: a segment distance changes by at most the largest
  displacement of its end points, so every pair now within r was within r + skin at the build). The
  decision is traced: a `lax.while_loop` that runs its body once or not at all (`_when`), which alone
  is a `lax.cond`, and under `vmap` (an ensemble) rebuilds every member's list in the steps where some
  member needs it, each member keeping its own list where it does not (a `cond` would become a select
  that searches at every step). An evaluation inside a step whose stage points have already moved
  beyond skin/2 (a step that crosses the threshold) searches afresh for itself, the same condition, so
  no evaluation ever misses a pair in range. The list is kept for `method="auto"` and `"cells"`
  (`"all_pairs"` keeps none): below `ALL_PAIRS_UP_TO` segments `"auto"`'s list holds every partner
  (S − 1 slots: no crowding can overflow it, and its program has no check), from it on (and for
  `"cells"`) `capacity` partners per segment. While the list holds no pair (`NeighbourList.active`
  false: the rods apart) and no point has moved beyond skin/2, the pair sum and its row gradients are
  skipped (`symmetric_pair_sum(..., active=)`: a `lax.cond` in the value and in the custom rule, so
  reverse mode keeps only g as a residual); the list and a fresh search are the two branches of one
  `lax.cond` that return the energy, so the list's arrays are read in place. The list holds integers and
  reference points cut from the gradient: `jax.grad` through a run does not differentiate it. It is
  not saved with the frames: a resumed run builds it afresh, and since pairs beyond r contribute
  nothing, the run is the same to round-off (the order of a row's pairs) wherever it was split; chunks
  carry it, so `simulate`'s chunks give exactly the frames of one chunk.

When a segment has more candidates than `capacity`, `eqx.error_if` raises (inside `jit`, at the build
of a list too) with the capacity and the range of the count needed: an error, not NaN, because an
overflowing search silently misses contacts and the rods could pass through each other, which no later
check would see. The default `capacity` (`prepare`) is four times the count the initial rods need at
r + skin, at least `MIN_CAPACITY`. The distances and the barrier are then evaluated on the S × C pairs
only, with the coordinates as three component arrays (elementwise, one fused loop; on CPU ~40× faster
than on `(..., 3)` arrays). Measured (`scripts/bench/bench_neighbours.py`, a Dry ring, 2 CPUs,
float64): the list removes the search from every evaluation but one per rebuild; what remains is the
pair evaluation and its gradient, whose cost is S × C. JAX MD's neighbour list (`jax_md.partition`),
measured against it in the same script, is no faster at the same width C (the default `capacity`, four
times the initial need, is wider than JAX MD's 1.25 times, which is what costs).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_derivatives import SymbolicZero
from jaxtyping import Array, Float

from .. import _checks
from .._declare import Parameter
from ..rod.rod import Rod
from .terms import AbstractTerm, _check_rod, _indices

SHARPNESS = 20.0
"""Default β d: the softplus's sharpness β = SHARPNESS / d (module docstring)."""

ALL_PAIRS_UP_TO = 512
"""`method="auto"` evaluates all pairs below this many segments in all, the candidate search from it on.
All pairs cannot overflow: below 512 segments it costs about as much as the search (at 200 nodes, 1.96 ms
against 1.44 ms on a ring, 1.36 against 1.86 ms in self-contact, `scripts/bench/bench_contact.py`), and the
search's capacity, sized from the initial rods, overflowed in the `linked-rings` preset (160 segments)
once the rings crowded together."""

CELLS_FROM = 1024
"""The candidate search (`method="cells"`) tests the bounding spheres of all pairs below this many
segments in all (`dense_candidates`), of those in neighbouring cells from it on (`cell_candidates`)."""

SKIN = 0.25
"""Default skin of the neighbour list, as a fraction of d: the list holds the pairs within r + skin and is
rebuilt once a point has moved more than skin/2 (module docstring, Search). Its width grows with r + skin
(r ≈ 1.75 d in float64) and its rebuilds as 1/skin. Measured (`scripts/bench/bench_neighbours.py
--sizes 200 --shapes squashed --skins 0.1 0.25 0.5 1 --lists-only`, 200 Dry steps of a relaxing 200-node
loop in self-contact, 2 CPUs at a load of ~12): skins of 0.1, 0.25, 0.5 and 1 d gave widths 120, 128, 144,
156, 19, 8, 4 and 2 builds, and 11.3, 14.2, 16.8 and 16.5 ms a step: the pair evaluation over the width
costs more than the builds, so the skin is small, and 0.25 d rather than 0.1 d keeps the rebuilds rare
in runs that move faster (thermal ones)."""

MIN_CAPACITY = 32
"""The smallest default `capacity` (`Contact.prepare`): room for the contacts that arise later."""

QUADRATURE = 2
"""The default number of Gauss–Legendre points per segment of the pair energy (module docstring,
The energy): `Contact(quadrature=...)`."""

MAX_QUADRATURE = 16
"""The largest `quadrature` accepted: the pair's cost grows as its square."""

CURVATURE_MAX = 1.0453
"""sup over ρ of φ''(ρ)/(2k) (module docstring), for `Contact.springs`."""

_METHODS = ("auto", "all_pairs", "cells")
_OFFSETS = np.array([(i, j, k) for k in (-1, 0, 1) for j in (-1, 0, 1) for i in (-1, 0, 1)], np.int32)


# --------------------------------------------------------------------------------------------------
# Segment–segment distance
# --------------------------------------------------------------------------------------------------


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _closest(P0, P1, Q0, Q1):
    """`closest_parameters` on components: each argument a tuple of 3 arrays (broadcast)."""
    d1 = tuple(p1 - p0 for p0, p1 in zip(P0, P1))
    d2 = tuple(q1 - q0 for q0, q1 in zip(Q0, Q1))
    w = tuple(p0 - q0 for p0, q0 in zip(P0, Q0))
    a, e, b, c, f = _dot(d1, d1), _dot(d2, d2), _dot(d1, d2), _dot(d1, w), _dot(d2, w)
    eps = jnp.finfo(a.dtype).eps
    denom = a * e - b * b
    general = denom > 64 * eps * a * e
    s = jnp.where(general, jnp.clip((b * f - c * e) / jnp.where(general, denom, 1), 0, 1), 0)
    has_e, has_a = e > 0, a > 0
    t = jnp.where(has_e, (b * s + f) / jnp.where(has_e, e, 1), 0)
    tc = jnp.clip(t, 0, 1)
    s_again = jnp.where(has_a, jnp.clip((b * tc - c) / jnp.where(has_a, a, 1), 0, 1), 0)
    s = jnp.where(t != tc, s_again, s)
    return s, tc, tuple(wk + s * ak - tc * bk for wk, ak, bk in zip(w, d1, d2))


def closest_parameters(P0, P1, Q0, Q1):
    """The parameters `(s, t)` in [0, 1]² of the closest points P0 + s(P1 − P0) and Q0 + t(Q1 − Q0) of two
    segments (shapes `(..., 3)` → `(...,)`, `(...,)`).

    Ericson, *Real-Time Collision Detection* (2005) §5.1.9: the minimizer over s for the unclamped t,
    clamped, then t for that s, clamped, then s again if t was clamped. Parallel segments (a c − b² ≤
    64 ε a c, with a = |P1 − P0|², c = |Q1 − Q0|²) and zero-length ones take s = 0 first (every s of the
    overlap is then a minimizer); the divisions are guarded so that no branch produces inf or NaN, also
    under differentiation. Computed on components (three arrays of shape `(...)`, not one `(..., 3)`:
    XLA then fuses it into one elementwise loop, ~40× faster on CPU than reductions over a last axis of
    3)."""
    s, t, _ = _closest(*(_components(P) for P in (P0, P1, Q0, Q1)))
    return s, t


def _components(P):
    return tuple(P[..., k] for k in range(3))


def _norm_and_unit(u):
    """|u| and u/|u| (u a tuple of 3 components) with the value 0 and finite derivatives of every order at
    u = 0."""
    q = _dot(u, u)
    pos = q > 0
    r = jnp.where(pos, jnp.sqrt(jnp.where(pos, q, 1)), 0)
    inv = jnp.where(pos, 1 / jnp.where(pos, r, 1), 0)
    return r, tuple(uk * inv for uk in u)


@jax.custom_jvp
def _distance(P0, P1, Q0, Q1):
    """`segment_distance` on components (each argument a tuple of 3 arrays, broadcast)."""
    return _norm_and_unit(_closest(P0, P1, Q0, Q1)[2])[0]


@_distance.defjvp
def _distance_jvp(primals, tangents):
    P0, P1, Q0, Q1 = primals
    dP0, dP1, dQ0, dQ1 = tangents
    s, t, gap = _closest(P0, P1, Q0, Q1)
    dist, n = _norm_and_unit(gap)
    du = tuple(a + s * (b - a) - c - t * (e - c) for a, b, c, e in zip(dP0, dP1, dQ0, dQ1))
    return dist, _dot(n, du)


def segment_distance(P0, P1, Q0, Q1) -> Array:
    """Δ = min over s, t ∈ [0, 1] of |P0 + s(P1 − P0) − Q0 − t(Q1 − Q0)|, the distance between the segments
    [P0, P1] and [Q0, Q1] (each `(..., 3)`, broadcast; returns `(...)`).

    **Derivatives.** By Danskin's (envelope) theorem the gradient of a minimum is the gradient of the
    minimized function at the minimizer: ∂Δ/∂P0 = (1 − s) n, ∂Δ/∂P1 = s n, ∂Δ/∂Q0 = −(1 − t) n,
    ∂Δ/∂Q1 = −t n, with n the unit vector from the closest point of Q to that of P (`closest_parameters`).
    The JVP (a `jax.custom_jvp` rule, which computes the closest points once for the value and the
    derivative) is this formula, not the derivative of the clamped closed form: the latter is exact only
    in exact arithmetic (its term ∂Δ/∂s · ∂s/∂P vanishes at the minimizer, but near parallel segments
    it is round-off times 1/(ac − b²)). The rule is itself differentiable with s and t as functions of
    the points, so second derivatives (Hessians) are those of the minimum where it is smooth. At Δ = 0
    (crossing segments) n is taken as 0, a subgradient; parallel overlapping segments (a kink of Δ)
    get the subgradient of the s chosen by `closest_parameters`. Finite everywhere.
    """
    return _distance(*(_components(P) for P in (P0, P1, Q0, Q1)))


# --------------------------------------------------------------------------------------------------
# The segments of the scene and the pairs to evaluate
# --------------------------------------------------------------------------------------------------


def _segments(rods, chosen):
    """End points `(S, 3)`, `(S, 3)` of the segments of the chosen rods, in order, and their static
    labels: rod, index along the rod, the rod's segment count and whether it is closed, each `(S,)`."""
    P0, P1, rid, idx, size, closed = [], [], [], [], [], []
    for i in chosen:
        r = rods[i]
        M = r.D.shape[-3]
        if r.closed:
            P0.append(jnp.roll(r.X, 1, axis=-2))
            P1.append(r.X)
        else:
            P0.append(r.X[:-1])
            P1.append(r.X[1:])
        rid.append(np.full(M, i))
        idx.append(np.arange(M))
        size.append(np.full(M, M))
        closed.append(np.full(M, r.closed))
    labels = tuple(np.concatenate(v).astype(np.int32) for v in (rid, idx, size, closed))
    return jnp.concatenate(P0), jnp.concatenate(P1), labels


def _excluded(labels, i, j, exclude: int):
    """Whether the pairs of segments (i, j) (integer arrays, NumPy or traced) are neighbours of one rod."""
    xp = np if isinstance(i, np.ndarray) and isinstance(j, np.ndarray) else jnp
    rid, idx, size, closed = (xp.asarray(v) for v in labels)
    dk = xp.abs(idx[i] - idx[j])
    dk = xp.where(closed[i] == 1, xp.minimum(dk, size[i] - dk), dk)
    return (rid[i] == rid[j]) & (dk <= exclude)


def _ordered_pairs(S: int):
    """Every ordered pair of distinct segments: (i, (i + m) mod S) for m = 1..S − 1, NumPy `(S, S − 1)`
    (static), each unordered pair in both rows (the symmetric list of `Contact.partners`), and which to
    keep (all)."""
    i = np.arange(S, dtype=np.int32)[:, None]
    m = np.arange(1, S, dtype=np.int32)[None, :]
    j = ((i + m) % S).astype(np.int32)
    return np.broadcast_to(i, j.shape), j, np.ones(j.shape, bool)


def _bounds(P0, P1):
    """Midpoints `(3, S)` and half lengths `(S,)` of the segments (bounding spheres), not differentiated."""
    P0, P1 = jax.lax.stop_gradient(P0), jax.lax.stop_gradient(P1)
    return 0.5 * (P0 + P1).T, 0.5 * jnp.linalg.norm(P1 - P0, axis=-1)


def _near(mid_i, half_i, mid_j, half_j, radius):
    """The bounding-sphere test |m_i − m_j| ≤ r + ℓ_i/2 + ℓ_j/2, a necessary condition for Δ_ij < r
    (Δ ≥ |m_i − m_j| − ℓ_i/2 − ℓ_j/2), widened by 64 ε relative against round-off."""
    d2 = sum((a - b) ** 2 for a, b in zip(mid_i, mid_j))
    reach = (radius + half_i + half_j) * (1 + 64 * jnp.finfo(d2.dtype).eps)
    return d2 <= reach * reach


def _compact(mask, capacity: int):
    """The first `capacity` columns where `mask` `(S, N)` is set, per row: `(cols, valid, count)`, `cols`
    `(S, capacity)` (clipped to N − 1 where not `valid`), `count` `(S,)` the number set."""
    cum = jnp.cumsum(mask, axis=1, dtype=jnp.int32)
    slots = jnp.arange(1, capacity + 1, dtype=jnp.int32)
    cols = jax.vmap(lambda c: jnp.searchsorted(c, slots, side="left"))(cum).astype(jnp.int32)
    count = cum[:, -1]
    return jnp.minimum(cols, mask.shape[1] - 1), slots[None] <= count[:, None], count


def dense_candidates(P0, P1, radius, allowed, capacity: int):
    """The candidate partners of every segment from the bounding-sphere test on all pairs (not
    differentiated): pairs (i, (i + m) mod S), m = 1..S − 1 (each unordered pair in both rows, a symmetric
    list), that are `allowed` (static NumPy `(S, S − 1)`: not excluded) and pass `_near`, the first
    `capacity` of them per segment.

    **Returns:** `(cand, valid, needed)` as `cell_candidates`."""
    S = P0.shape[0]
    mid, half = _bounds(P0, P1)
    radius = jax.lax.stop_gradient(radius)
    n = S - 1

    def windows(x):  # x[(i + m) mod S] for m = 1..n, (S, n): contiguous windows of x repeated twice
        xx = jnp.concatenate([x, x])
        return jax.vmap(lambda i: jax.lax.dynamic_slice(xx, (i + 1,), (n,)))(jnp.arange(S))

    mask = _near(
        tuple(m[:, None] for m in mid), half[:, None], tuple(windows(m) for m in mid), windows(half), radius
    )
    cols, valid, count = _compact(mask & jnp.asarray(allowed), capacity)
    cand = (jnp.arange(S, dtype=jnp.int32)[:, None] + cols + 1) % S
    return cand, valid, jnp.max(count)


def cell_candidates(P0, P1, radius, capacity: int):
    """The candidate partners of every segment from a cell list (not differentiated).

    Cells of side h = `radius` + max |P1 − P0| about the midpoints: two segments closer than `radius` have
    midpoints closer than h, so they lie in neighbouring cells (of the 27 around each). h is enlarged
    where needed so that there are at most 1001 cells per axis (the keys fit in int32).

    **Returns:** `(cand, valid, needed)`: `cand` `(S, capacity)` segment indices, `valid` which slots hold
    a candidate, `needed` the largest number of candidates of a segment (overflow when > capacity).
    """
    P0, P1 = jax.lax.stop_gradient(P0), jax.lax.stop_gradient(P1)
    S = P0.shape[0]
    mid = 0.5 * (P0 + P1)
    lo = jnp.min(mid, axis=0)
    extent = jnp.max(mid, axis=0) - lo
    h = jax.lax.stop_gradient(radius) + jnp.max(jnp.linalg.norm(P1 - P0, axis=-1))
    h = jnp.maximum(h, jnp.max(extent) / 1000)
    ijk = jnp.floor((mid - lo) / h).astype(jnp.int32)
    n = jnp.max(ijk, axis=0) + 1

    def key(c):
        return c[..., 0] + n[0] * (c[..., 1] + n[1] * c[..., 2])

    order = jnp.argsort(key(ijk)).astype(jnp.int32)
    sorted_keys = key(ijk)[order]
    nb = ijk[:, None, :] + jnp.asarray(_OFFSETS)[None]  # (S, 27, 3)
    inside = jnp.all((nb >= 0) & (nb < n), axis=-1)
    nk = key(nb).ravel()
    start = jnp.searchsorted(sorted_keys, nk, side="left").reshape(S, 27).astype(jnp.int32)
    end = jnp.searchsorted(sorted_keys, nk, side="right").reshape(S, 27).astype(jnp.int32)
    count = jnp.where(inside, end - start, 0)
    cum = jnp.cumsum(count, axis=1)
    total = cum[:, -1]
    slots = jnp.arange(capacity, dtype=jnp.int32)
    cell = jax.vmap(lambda c: jnp.searchsorted(c, slots, side="right"))(cum)  # the cell of each slot
    cell = jnp.minimum(cell, 26).astype(jnp.int32)
    base = jnp.take_along_axis(start - (cum - count), cell, axis=1)
    cand = order[jnp.clip(base + slots[None], 0, S - 1)]
    return cand, slots[None] < total[:, None], jnp.max(total)


def _overflow_messages(capacity: int, S: int):
    """The messages of a capacity overflow, one per range of the count needed (it is only known inside
    `jit`, where messages are static): (capacity, 2 capacity], (2 capacity, 4 capacity], … up to S."""
    bounds, hi = [], capacity
    while hi < S:
        bounds.append((hi, min(2 * hi, S)))
        hi *= 2
    bounds = bounds or [(capacity, S)]
    return [
        f"Contact: capacity must be at least the largest number of candidate segments of a segment (in "
        f"the candidate search); got capacity={capacity}, but a segment had between {lo + 1} and {up}. Pass "
        f"Contact(..., capacity={up}) or more (or method='all_pairs')."
        for lo, up in bounds
    ], np.array([up for _, up in bounds])


# --------------------------------------------------------------------------------------------------
# The pair energy: the barrier integrated along both segments
# --------------------------------------------------------------------------------------------------


def gauss_legendre(quadrature: int):
    """The `quadrature` Gauss–Legendre nodes `s` on [0, 1] and their weights `w` (NumPy, each
    `(quadrature,)`), the weights summing to 1: Σ_p w_p f(s_p) = ∫₀¹ f(s) ds for every polynomial f of
    degree ≤ 2 `quadrature` − 1."""
    x, w = np.polynomial.legendre.leggauss(quadrature)
    return 0.5 * (x + 1), 0.5 * w


def _softplus_parts(x):
    """softplus(x) = log(1 + eˣ) and its derivative, the logistic σ(x) (`jax.nn`'s: stable for every x,
    and their derivatives are right at x = 0 too, unlike a split max(x, 0) + log1p(e^(−|x|)), whose
    automatic second derivative misses σ'(0) = 1/4 there)."""
    return jax.nn.softplus(x), jax.nn.sigmoid(x)


def _point_pairs(A0, A1, B0, B1, r, quadrature: int):
    """The point pairs of two segments (each a tuple of 3 component arrays, broadcast):
    `(w_p w_q, s_p, u, q, ρ, 1/ρ)` for p, q over the `quadrature` Gauss–Legendre points, u = A(s_p) −
    B(s_q), q = |u|², ρ = |u|; ρ and 1/ρ guarded (0 at u = 0, finite derivatives of every order there)
    and weights 0 for pairs at ρ ≥ r (dropped)."""
    s, w = gauss_legendre(quadrature)
    dA = tuple(a1 - a0 for a0, a1 in zip(A0, A1))
    dB = tuple(b1 - b0 for b0, b1 in zip(B0, B1))
    B = [tuple(b0 + float(sq) * db for b0, db in zip(B0, dB)) for sq in s]
    for sp, wp in zip(s, w):
        A = tuple(a0 + float(sp) * da for a0, da in zip(A0, dA))
        for Bq, wq in zip(B, w):
            u = tuple(a - bq for a, bq in zip(A, Bq))
            q = _dot(u, u)
            pos = q > 0
            rho = jnp.where(pos, jnp.sqrt(jnp.where(pos, q, 1)), 0)
            inv = jnp.where(pos, 1 / jnp.where(pos, rho, 1), 0)
            yield jnp.where(q < r * r, float(wp * wq), 0.0), float(sp), u, rho, inv


def pair_energy(A0, A1, B0, B1, d, b, r, quadrature: int = QUADRATURE):
    """ψ/k for the segments [A0, A1] and [B0, B1] (each a tuple of 3 component arrays, broadcast; returns
    their broadcast shape): Σ_p Σ_q w_p w_q φ(|A(s_p) − B(s_q)|) over the `quadrature` Gauss–Legendre
    points of each segment (`gauss_legendre`, A(s) = A0 + s(A1 − A0)), point pairs at a distance ≥ r
    dropped (module docstring, The energy). Symmetric, ψ(A, B) = ψ(B, A), and C^∞ in the points wherever
    no two quadrature points coincide (the norm is guarded there: finite derivatives of every order).
    Elementwise: XLA fuses it into one loop over the pairs."""
    total = 0.0
    for ww, _, _, rho, _ in _point_pairs(A0, A1, B0, B1, r, quadrature):
        sp, _ = _softplus_parts(b * (d - rho))
        total = total + ww * (sp / b) ** 2
    return total


def _pair_gradients(A0, A1, B0, B1, d, b, r, quadrature: int, parameters: bool):
    """ψ/k (`pair_energy`) and its derivatives in the first segment's end points (two tuples of 3
    components), and, if `parameters`, in d and β (else `None`), in closed form: with x = β(d − ρ),
    φ = (softplus(x)/β)², ∂φ/∂u = −2 softplus(x) σ(x)/β · u/ρ, ∂φ/∂d = 2 softplus σ/β and ∂φ/∂β =
    2 softplus σ (d − ρ)/β² − 2 softplus²/β³; the end points take the weights 1 − s_p and s_p. A few
    transcendentals and one square root per point pair, an elementwise loop that XLA fuses.
    Ordinary JAX operations: differentiable again (second derivatives by AD of these formulas)."""
    psi, gd, gb = 0.0, 0.0, 0.0
    g0, g1 = [0.0] * 3, [0.0] * 3
    for ww, sp, u, rho, inv in _point_pairs(A0, A1, B0, B1, r, quadrature):
        f, sig = _softplus_parts(b * (d - rho))
        psi = psi + ww * (f / b) ** 2
        c = -2 * ww * f * sig / b * inv  # w_p w_q φ'(ρ)/ρ
        for k in range(3):
            g0[k] = g0[k] + (1 - sp) * c * u[k]
            g1[k] = g1[k] + sp * c * u[k]
        if parameters:
            gd = gd + ww * 2 * f * sig / b
            gb = gb + ww * (2 * f * sig * (d - rho) / b**2 - 2 * f * f / b**3)
    return psi, tuple(g0), tuple(g1), (gd, gb) if parameters else None


def _rows(A0, A1, B0, B1, keep, d, b, r, quadrature: int):
    """Σ_a Σ_c keep[a, c] ψ(a, c)/k: `A0`, `A1` `(3, S)` the segments' own end points (components first),
    `B0`, `B1` `(3, S, C)` their partners', `keep` `(S, C)`."""
    psi = pair_energy(tuple(A0[:, :, None]), tuple(A1[:, :, None]), tuple(B0), tuple(B1), d, b, r, quadrature)
    return jnp.sum(jnp.where(keep, psi, 0))


def plain_pair_sum(P0, P1, j, keep, d, b, r, quadrature: int = QUADRATURE) -> Float[Array, ""]:
    """`symmetric_pair_sum` without its derivative rule: the same sum, differentiated by plain automatic
    differentiation (whose reverse mode scatters the partners' cotangents back to their segments). The
    independent path against which the tests check the rule."""
    A0, A1 = P0.T, P1.T  # components first, (3, S): the pair evaluation is elementwise (module docstring)
    return 0.5 * _rows(A0, A1, A0[:, j], A1[:, j], keep, d, b, r, quadrature)


def row_gradients(P0, P1, j, keep, d, b, r, quadrature: int = QUADRATURE, parameters: bool = True):
    """The sum of rows and its gradients with each segment's partners held fixed:
    `(Σ, g0, g1, g_d, g_β)`, Σ = Σ_a Σ_c keep[a, c] ψ(a, j[a, c])/k, g0[a] and g1[a] `(S, 3)` its
    derivatives in segment a's own end points P0[a], P1[a] only (row a: Σ_c keep[a, c] ∂ψ(a, j[a, c])/∂a,
    a reduction over the row), g_d and g_β in d and β (`None` unless `parameters`). In closed form
    (`_pair_gradients`), an ordinary differentiable function of all the points (the partners enter
    through the gather), so that the derivatives of `symmetric_pair_sum`'s rule are exact to every
    order."""
    A0, A1 = P0.T, P1.T
    own = (tuple(A0[:, :, None]), tuple(A1[:, :, None]))
    psi, g0, g1, gp = _pair_gradients(*own, tuple(A0[:, j]), tuple(A1[:, j]), d, b, r, quadrature, parameters)

    def row(x):
        return jnp.sum(jnp.where(keep, x, 0), axis=-1)

    g0, g1 = (jnp.stack([row(g) for g in gs], axis=-1) for gs in (g0, g1))
    total = jnp.sum(row(psi))
    if not parameters:
        return total, g0, g1, None, None
    return total, g0, g1, jnp.sum(row(gp[0])), jnp.sum(row(gp[1]))


@functools.partial(jax.custom_jvp, nondiff_argnums=(8,))
def _symmetric_pair_sum(P0, P1, j, keep, d, b, r, active, quadrature):
    f = lambda: plain_pair_sum(P0, P1, j, keep, d, b, r, quadrature)
    if active is None:
        return f()
    return jax.lax.cond(active, f, lambda: jnp.zeros((), jnp.result_type(P0, d, b)))


def _symmetric_pair_sum_jvp(quadrature, primals, tangents):
    P0, P1, j, keep, d, b, r, active = primals
    dP0, dP1, _, _, dd, db, _, _ = tangents  # j, keep: integers (float0); r: the mask only, derivative 0
    parameters = not (isinstance(dd, SymbolicZero) and isinstance(db, SymbolicZero))
    f = lambda: row_gradients(P0, P1, j, keep, d, b, r, quadrature, parameters)
    if active is None:
        total, g0, g1, gd, gb = f()
    else:  # skipped while the list holds no pair: only the row gradients g (S, 3) are residuals
        zero = lambda: jax.tree.map(lambda x: jnp.zeros(x.shape, x.dtype), jax.eval_shape(f))
        total, g0, g1, gd, gb = jax.lax.cond(active, f, zero)
    tangent = jnp.zeros_like(total)
    for g, t in ((g0, dP0), (g1, dP1), (gd, dd), (gb, db)):
        if g is not None and not isinstance(t, SymbolicZero):
            tangent = tangent + (1 if g is g0 or g is g1 else 0.5) * jnp.sum(g * t)
    return 0.5 * total, tangent


_symmetric_pair_sum.defjvp(_symmetric_pair_sum_jvp, symbolic_zeros=True)


def symmetric_pair_sum(
    P0, P1, j, keep, d, b, r, quadrature: int = QUADRATURE, active=None
) -> Float[Array, ""]:
    """E/k = ½ Σ_a Σ_c keep[a, c] ψ(a, j[a, c]) over symmetric partner lists (`Contact.partners`): each
    unordered pair counted from both of its rows, so the sum is Σ over unordered pairs of ψ_ab/k (module
    docstring; `pair_energy`). `P0`, `P1` `(S, 3)` the segments' end points, `j` `(S, C)` partner
    indices, `keep` `(S, C)` which slots to count, d, β the distance and sharpness, r the range, and
    `quadrature` (static) the points per segment.

    **Derivative (no scatter in reverse mode).** A `jax.custom_jvp` whose tangent is
    Σ_a g_a · dseg_a + ½(∂Σ/∂d dd + ∂Σ/∂β dβ), g_a the derivative of row a in segment a's own end points
    (`row_gradients`). It is the derivative of the sum **provided the list is symmetric**: for every kept
    slot (a, c) with j[a, c] = b there is a kept slot of row b with partner a (as many of them), and ψ is
    symmetric. Then the terms of the partners' derivatives, ½ Σ_a Σ_c ∂ψ(a, b)/∂b · dseg_b, are, re-indexed
    by the mirrored slots, ½ Σ_b g_b · dseg_b again, so dE/k = Σ_a g_a · dseg_a. Reverse mode transposes
    only the product with g (a multiplication), never the gather of the partners: no scatter-add. g is
    computed by plain automatic differentiation of the rows, with the partners gathered, so it is itself a
    differentiable function of all the points, and second derivatives (`jax.jvp` of `jax.grad`, or
    reverse over reverse) are exact. `j`, `keep` take no tangent; r enters only through the mask of the
    point pairs dropped, a derivative of 0 (as plain AD gives). A non-symmetric list gives the wrong
    gradient (`plain_pair_sum` is the un-customized sum).

    `active` (a traced boolean, or `None`: always): where false the sum is 0 and neither it nor the row
    gradients are evaluated (`lax.cond` inside the value and inside the rule, so that reverse mode keeps
    only g, not the pairs' intermediates, as residuals); `Contact.energy` passes whether its run's list
    holds a pair."""
    return _symmetric_pair_sum(P0, P1, j, keep, d, b, r, active, quadrature)


# --------------------------------------------------------------------------------------------------
# The neighbour list kept from step to step
# --------------------------------------------------------------------------------------------------


class NeighbourList(eqx.Module):
    """The symmetric candidate partners of a `Contact` (`Contact.partners`: `j` `(S, C)` segment indices,
    `keep` `(S, C)` the slots that hold one) within the list's range r + skin of the end points `P0`, `P1`
    `(S, 3)` it was built at, and `builds` the number of builds in the run so far (a traced count).
    While no end point has moved more than skin/2 since, it holds every pair now within r (module
    docstring, Search). What `Contact.refresh` keeps in a run's state (`jaxrod.State.caches`); not
    differentiated."""

    j: Array
    keep: Array
    P0: Array
    P1: Array
    builds: Array
    active: Array | None = None
    """Whether any slot holds a pair (a traced boolean): while it is false and no point has moved more
    than skin/2, no pair is within r and `Contact.energy` skips the pair evaluation (`lax.cond`)."""


def _when(pred, f, x, *args):
    """`f(x, *args)` where `pred`, else `x`, for values that are not differentiated (the arguments are
    cut from the gradient): a `lax.while_loop` that runs its body once or not at all. Alone it is a
    `lax.cond`; under `vmap` (an ensemble) the body runs, for all members, only in the steps where some
    member's `pred` holds, each member keeping its `x` where its own does not (a cond becomes a select
    under `vmap`, which would run `f` at every step)."""
    x, args = jax.lax.stop_gradient((x, args))
    body = lambda c: (jnp.zeros_like(c[0]), f(c[1], *args))
    return jax.lax.while_loop(lambda c: c[0], body, (jnp.asarray(pred), x))[1]


def _moved(P0, P1, nl: NeighbourList):
    """The largest squared displacement of an end point from those of the list's build."""
    sq = lambda a, b: jnp.max(jnp.sum((a - b) ** 2, axis=-1))
    return jnp.maximum(sq(P0, nl.P0), sq(P1, nl.P1))


# --------------------------------------------------------------------------------------------------
# The term
# --------------------------------------------------------------------------------------------------


def _skin(where: str, value, dtype):
    """The checked `skin`: a real scalar ≥ 0 (finite when concrete)."""
    x = _checks.float_array(where, "skin", value, dtype)
    if x.ndim != 0:
        raise ValueError(f"{where}: skin must be a scalar length ≥ 0; got shape {tuple(x.shape)}.")
    if not _checks.is_traced(x) and not (np.isfinite(float(x)) and float(x) >= 0):
        raise ValueError(f"{where}: skin must be a finite length ≥ 0; got {_checks.show(value)}.")
    return x


class Contact(AbstractTerm):
    """A smooth repulsion between non-neighbouring segments of the scene's rods, within a rod and across
    rods (module docstring):

        E = k Σ_(a,b) Σ_p Σ_q w_p w_q [ (1/β) log(1 + exp(β (d − |A(s_p) − B(s_q)|))) ]²

    over the pairs of segments not excluded, (s_p, w_p) the Gauss–Legendre points of each segment, point
    pairs at distances ≥ r dropped.

    **Arguments:**

    - `distance`: d, the contact distance (length, > 0; an array leaf): the sum of the two rods' radii.
    - `stiffness`: k, force per length (energy per length², > 0; an array leaf); 2k is a pair's spring
      constant in full contact.
    - `exclude`: segments of one rod at index distance ≤ `exclude` along it are not paired (static
      int ≥ 1; default `None`: ⌈r/Δs⌉ + 1, fixed by `prepare` from the concrete rods).
    - `sharpness`: β, per length (> 0; an array leaf; default `None`: β = `SHARPNESS`/d, following d).
    - `capacity`: the candidate partners per segment of the candidate search and of a run's neighbour
      list (static int ≥ 1; default `None`: fixed by `prepare`, four times the count the initial rods
      need within r + skin and at least `MIN_CAPACITY` = 32; rods that crowd more than that raise the
      overflow error, which names the capacity to pass).
    - `method`: `"auto"` (all pairs below `ALL_PAIRS_UP_TO` segments in all, else `"cells"`),
      `"all_pairs"` or `"cells"` (the candidate search, and in a run its neighbour list) (static).
    - `rods`: which rods of the scene take part (static; default all).
    - `skin`: the neighbour list's skin (a length ≥ 0; an array leaf; default `None`: `SKIN` × d): a
      run's list holds the pairs within r + skin and is rebuilt once a point has moved more than
      skin/2 (module docstring, Search). A larger skin rebuilds less often but holds more pairs.
    - `quadrature`: the Gauss–Legendre points per segment of the pair energy (static int in [1, 16];
      default `QUADRATURE` = 2: corrugation ≤ 5e-2 for Δs ≤ d/2, module docstring; the cost grows as its
      square).

    `prepare(rods)` returns the term with `exclude` and `capacity` fixed from concrete rods; the `Scene`
    calls it with its initial rods. In a run the term carries its neighbour list (`neighbours`, a
    `NeighbourList` set by `with_cache`; `None` otherwise). **Raises:** `ValueError` naming the parameter
    for a non-positive or non-finite d, k or β, `exclude < 1`, `capacity < 1`, a `quadrature` outside [1,
    16], a negative, non-finite or non-scalar `skin` or an unknown method (`TypeError` for a skin that is
    not a real number); at `prepare` (the `Scene`), naming the distance and `exclude`, for an `exclude`
    (given, or the default for the distance) that leaves no pair at all (one rod, every index distance
    within it: the term would add no force yet lower `jaxrod.stable_dt`) or one that does not exceed d/Δs
    (the rod's neighbours would repel at rest); `energy` and a run's list build raise (through
    `eqx.error_if`, inside `jit`) when a segment has more candidates than `capacity`.
    """

    distance: Float[Array, ""]
    stiffness: Float[Array, ""]
    sharpness: Float[Array, ""] | None
    exclude: int | None = eqx.field(static=True)
    capacity: int | None = eqx.field(static=True)
    method: str = eqx.field(static=True)
    rods: tuple[int, ...] | None = eqx.field(static=True)
    quadrature: int = eqx.field(static=True)
    skin: Float[Array, ""] | None
    neighbours: NeighbourList | None = eqx.field(default=None, init=False)

    # E is proportional to k; d and β are lengths (β: per length), not scales of the energy.
    parameters = (
        Parameter("distance", positive=True),
        Parameter("stiffness", positive=True, scaling=True),
        Parameter("sharpness", positive=True),
    )

    def __init__(
        self,
        distance,
        stiffness=1.0,
        *,
        exclude: int | None = None,
        sharpness=None,
        capacity: int | None = None,
        method: str = "auto",
        rods=None,
        skin=None,
        quadrature: int = QUADRATURE,
    ):
        w = "Contact"
        self.distance = _checks.float_array(w, "distance", distance)
        dtype = self.distance.dtype
        self.stiffness = _checks.float_array(w, "stiffness", stiffness, dtype)
        self.sharpness = None if sharpness is None else _checks.float_array(w, "sharpness", sharpness, dtype)
        self.exclude = None if exclude is None else _checks.integer(w, "exclude", exclude, 1)
        self.capacity = None if capacity is None else _checks.integer(w, "capacity", capacity, 1)
        self.method = _checks.choice(w, "method", method, _METHODS)
        self.rods = None if rods is None else _indices(w, "rods", rods)
        self.skin = None if skin is None else _skin(w, skin, dtype)
        self.neighbours = None
        self.quadrature = _checks.integer(w, "quadrature", quadrature, 1, MAX_QUADRATURE)

    # --- parameters --------------------------------------------------------------------------------

    def beta(self) -> Float[Array, ""]:
        """β, the sharpness (per length): `sharpness`, or `SHARPNESS`/d."""
        return SHARPNESS / self.distance if self.sharpness is None else self.sharpness

    def cutoff(self, dtype=None) -> Float[Array, ""]:
        """r = d + τ/β, τ = max(0, ln(1/(√ε β d))): beyond it φ ≤ ε d² and pairs are dropped (ε of `dtype`,
        default the parameters')."""
        d, b = self.distance, self.beta()
        eps = jnp.finfo(dtype or d.dtype).eps
        tau = jnp.maximum(0.0, -jnp.log(jnp.sqrt(eps) * b * d))
        return d + tau / b

    def list_skin(self, dtype=None) -> Float[Array, ""]:
        """The neighbour list's skin: `skin`, or `SKIN` × d."""
        skin = SKIN * self.distance if self.skin is None else self.skin
        return skin if dtype is None else skin.astype(dtype)

    def _chosen(self, rods):
        return tuple(range(len(rods))) if self.rods is None else self.rods

    def _method(self, S: int) -> str:
        if self.method == "auto":
            return "all_pairs" if S < ALL_PAIRS_UP_TO else "cells"
        return self.method

    # --- concrete preparation ----------------------------------------------------------------------

    def default_exclude(self, rods) -> int:
        """⌈r/Δs⌉ + 1 for the smallest Δs of the chosen (concrete) rods, r the largest range over a batch
        of parameters (module docstring)."""
        chosen = self._chosen(rods)
        ds = min(float(np.min(np.asarray(rods[i].ds))) for i in chosen)
        r = float(np.max(np.asarray(self.cutoff(rods[chosen[0]].X.dtype))))
        return math.ceil(r / ds) + 1

    def needed_capacity(self, rods) -> int:
        """The largest number of candidates of a segment of the concrete `rods` in the candidate search
        (module docstring, Search) at the neighbour list's range r + skin: pairs not excluded (`exclude`,
        default `default_exclude`), within the bounding-sphere reach below `CELLS_FROM` segments; in its
        27 cells from it on."""
        P0, P1, labels = _segments(rods, self._chosen(rods))
        r = jnp.max(self.cutoff(P0.dtype) + self.list_skin(P0.dtype))
        exclude = self.exclude if self.exclude is not None else self.default_exclude(rods)
        term = dataclasses.replace(self, exclude=exclude)
        return int(jax.jit(lambda P0, P1, r: term._search(P0, P1, labels, r, 1)[2])(P0, P1, r))

    def prepare(self, rods: tuple[Rod, ...]) -> Contact:
        """The term with what needs concrete rods fixed: `exclude` (`default_exclude`) and, where the
        candidate search is used, `capacity` (max(`MIN_CAPACITY`, 4 × `needed_capacity`), at most the
        segment count). Given values are kept. Called by the `Scene` with its initial rods; `rods` must be
        concrete."""
        if _checks.is_traced(rods, self):
            raise ValueError(
                "Contact.prepare: rods and the term's parameters must be concrete; got traced values."
            )
        self.check(rods, "Contact.prepare")
        exclude = self.exclude if self.exclude is not None else self.default_exclude(rods)
        self._check_some_pair(rods, exclude)
        capacity = self.capacity
        S = sum(rods[i].D.shape[-3] for i in self._chosen(rods))
        if capacity is None and self._method(S) == "cells":  # the search's, and the run's list's
            needed = dataclasses.replace(self, exclude=exclude).needed_capacity(rods)
            capacity = min(S, max(MIN_CAPACITY, 4 * needed))
        return dataclasses.replace(self, exclude=exclude, capacity=capacity)

    def _check_some_pair(self, rods, exclude: int) -> None:
        """`ValueError` when `exclude` leaves no pair at all: one rod taking part (pairs across rods are
        never excluded) whose index distances along it (≤ M/2 closed, ≤ M − 1 open) are all ≤ exclude.
        Such a term adds no force, yet its springs would still lower `jaxrod.stable_dt`."""
        chosen = self._chosen(rods)
        if len(chosen) != 1:
            return
        r = rods[chosen[0]]
        M = r.D.shape[-3]
        reach = M // 2 if r.closed else M - 1
        if exclude >= reach:
            d = float(np.max(np.asarray(self.distance)))
            how = "given" if self.exclude is not None else f"⌈r/Δs⌉ + 1 for the distance d = {d:g}"
            raise ValueError(
                f"Contact.prepare: Contact distance d = {d:g} with exclude = {exclude} ({how}) excludes "
                f"every pair of rod {chosen[0]} ({M} segments, {'closed' if r.closed else 'open'}: index "
                f"distances ≤ {reach}); the term would do nothing but lower stable_dt. Use a smaller "
                "distance (or exclude), or a finer rod."
            )

    # --- the term ----------------------------------------------------------------------------------

    def _search(self, P0, P1, labels, r, capacity: int):
        """`(cand, valid, needed)` of the candidate search (`dense_candidates` below `CELLS_FROM` segments,
        else `cell_candidates`), `valid` already restricted to the pairs that are not excluded, counted
        once and pass the bounding-sphere test."""
        S = P0.shape[0]
        if S < CELLS_FROM:
            i, j, keep = _ordered_pairs(S)
            allowed = keep & ~_excluded(labels, i, j, self.exclude)
            return dense_candidates(P0, P1, r, allowed, capacity)
        cand, valid, needed = cell_candidates(P0, P1, r, capacity)
        i = jnp.arange(S, dtype=jnp.int32)[:, None]
        mid, half = _bounds(P0, P1)
        near = _near(
            tuple(m[:, None] for m in mid), half[:, None], tuple(m[cand] for m in mid), half[cand], r
        )
        valid = valid & (cand != i) & ~_excluded(labels, i, cand, self.exclude) & near
        return cand, valid, needed

    def energy(self, rods, t=None) -> Float[Array, ""]:
        """E = k Σ ψ_ab over the non-excluded pairs within the range (class docstring). Needs `exclude`
        (and `capacity` for the cell list) fixed, by the constructor or `prepare`; on concrete rods it
        prepares itself."""
        chosen = self._chosen(rods)
        P0, P1, labels = _segments(rods, chosen)
        S = P0.shape[0]
        method = self._method(S)
        if self.exclude is None or (method == "cells" and self.capacity is None):
            if _checks.is_traced(rods, self):
                raise ValueError(
                    "Contact: exclude (and capacity, for the cell list) must be fixed before tracing; got "
                    "None. Call term = term.prepare(rods) with the concrete initial rods (the Scene does), "
                    "or pass them."
                )
            return self.prepare(rods).energy(rods, t)
        dtype = P0.dtype
        d, k, b = (jnp.asarray(v, dtype) for v in (self.distance, self.stiffness, self.beta()))
        r = self.cutoff(dtype).astype(dtype)

        q, nl = self.quadrature, self.neighbours
        if not isinstance(nl, NeighbourList):
            j, keep = self.partners(P0, P1, labels, r)
            return k * symmetric_pair_sum(P0, P1, j, keep, d, b, r, q)
        # A run's list (`refresh`): valid while no end point has moved more than skin/2 since its build;
        # an evaluation beyond (a stage of a step that crosses it) searches afresh. The two are branches
        # of one `lax.cond` that return the energy, so the list's arrays are read, never copied out of
        # the branch. A list with no pair (a ring before it writhes) skips the evaluation (`active`).
        skin = self.list_skin(dtype)
        stale = _moved(*jax.lax.stop_gradient((P0, P1)), nl) > (0.5 * skin) ** 2

        def fresh():
            j, keep = self._checked_search(*jax.lax.stop_gradient((P0, P1)), labels, r + skin)
            return k * symmetric_pair_sum(P0, P1, j, keep, d, b, r, q)

        listed = lambda: k * symmetric_pair_sum(P0, P1, nl.j, nl.keep, d, b, r, q, nl.active)
        return jax.lax.cond(stale, fresh, listed)

    def partners(self, P0, P1, labels, r):
        """The symmetric partner lists `(j, keep)`, `j` `(S, C)` segment indices and `keep` `(S, C)` which
        slots hold a pair to evaluate: every unordered pair {a, b} that is evaluated appears in both rows,
        (a, b) in row a and (b, a) in row b, so that the energy is ½ Σ over all rows and the gradient of a
        segment is a reduction over its own row (`symmetric_pair_sum`: no scatter in reverse mode). These
        are the lists of a fresh search; a run's `NeighbourList` is read by `energy` itself (a subclass
        that attaches a cache of another kind through `with_cache` gives its lists here)."""
        S = P0.shape[0]
        if self._method(S) == "all_pairs":
            i, j, keep = _ordered_pairs(S)  # static: the exclusion is a NumPy mask fixed at trace time
            return j, keep & ~_excluded(labels, i, j, self.exclude)
        return self._checked_search(P0, P1, labels, r)

    def _capacity(self, S: int) -> int:
        """The width of the candidate search and of a run's list: `capacity` for the cell list; S − 1 (every
        partner: it cannot overflow) for a run's list below `ALL_PAIRS_UP_TO` segments (`_listed`)."""
        return self.capacity if self._method(S) == "cells" else S - 1

    def _checked_search(self, P0, P1, labels, radius):
        """`(j, keep)` of the candidate search within `radius`, `eqx.error_if` (inside `jit`) when a segment
        has more candidates than `capacity`: the message names the capacity to pass. A width that holds
        every candidate (S − 1 partners below `CELLS_FROM` segments, S in the 27 cells from it on) cannot
        overflow and has no check (a program with the check is not kept in the persistent compilation
        cache, `jaxrod.integrate.compilation`)."""
        S = P0.shape[0]
        capacity = self._capacity(S)
        j, keep, needed = self._search(P0, P1, labels, radius, capacity)
        if capacity >= (S - 1 if S < CELLS_FROM else S):
            return j, keep
        msgs, ups = _overflow_messages(capacity, S)
        branch = jnp.minimum(jnp.searchsorted(jnp.asarray(ups), needed), len(msgs) - 1)
        j = eqx.branched_error_if(j, needed > capacity, branch, msgs)
        return j, keep

    # --- the neighbour list of a run (`jaxrod.AbstractTerm.refresh`) --------------------------------

    def _listed(self, S: int) -> bool:
        """Whether a run keeps a neighbour list: where the candidate search is used (`method="cells"`, or
        `"auto"` from `ALL_PAIRS_UP_TO` segments on), once `exclude` and `capacity` are fixed (`prepare`).
        Below it `"auto"` evaluates all pairs, which cannot overflow a capacity."""
        if self.exclude is None:
            return False
        if self._method(S) == "cells":
            return self.capacity is not None
        return self.method == "auto"

    def refresh(self, rods, cache=None) -> NeighbourList | None:
        """The neighbour list at `rods` after a step: `cache` itself while no end point of a segment has
        moved more than skin/2 since its build, else (a traced condition, `_when`) a new list within
        r + skin, `builds` counting them; built at the start of a run (`cache` `None`). `None` where no
        list is kept (all pairs). Overflowing `capacity` raises (`eqx.error_if`), naming the capacity to
        pass."""
        P0, P1, labels = _segments(rods, self._chosen(rods))
        if not self._listed(P0.shape[0]):
            return None
        dtype = P0.dtype
        P0, P1 = jax.lax.stop_gradient((P0, P1))
        skin = self.list_skin(dtype)
        radius = self.cutoff(dtype).astype(dtype) + skin

        def build(c, P0, P1, radius):
            j, keep = self._checked_search(P0, P1, labels, radius)
            return NeighbourList(j, keep, P0, P1, c.builds + 1, jnp.any(keep))

        if cache is None:
            zero = NeighbourList(None, None, None, None, jnp.zeros((), jnp.int32), None)
            return build(zero, *jax.lax.stop_gradient((P0, P1, radius)))
        return _when(_moved(P0, P1, cache) > (0.5 * skin) ** 2, build, cache, P0, P1, radius)

    def with_cache(self, cache) -> Contact:
        """The term whose `energy` uses the neighbour list `cache` (`refresh`)."""
        if cache is None:
            return self
        return eqx.tree_at(lambda t: t.neighbours, self, cache, is_leaf=lambda x: x is None)

    def check(self, rods, where):
        chosen = self._chosen(rods)
        for i in chosen:
            _check_rod(where, i, rods)
        if not chosen:
            raise ValueError(f"{where}: Contact rods must name at least one rod; got {list(chosen)}.")
        if self.exclude is not None and not _checks.is_traced(rods, self):
            for i in chosen:
                r = rods[i]
                M, ds = r.D.shape[-3], float(np.min(np.asarray(r.ds)))
                reach = M // 2 if r.closed else M - 1  # an exclude beyond this excludes every pair
                d = float(np.max(np.asarray(self.distance)))
                if self.exclude < reach and self.exclude * ds <= d:
                    raise ValueError(
                        f"{where}: Contact exclude must exceed d/Δs = {d / ds:.3g} on rod {i} for the "
                        f"distance d = {d:g} (Δs = {ds:g}; else the rod's own neighbours repel at rest; the "
                        f"default is {self.default_exclude(rods)}); got exclude = {self.exclude}. Lower the "
                        "distance or raise exclude."
                    )

    def springs(self, rods):
        """`(k_eff, 0)`, k_eff = 2 × 1.0453 k × 4 × (2⌈d/Δs⌉ + 1), Δs the smallest spacing of the rods.

        A pair's Hessian in one of its end points X, say A0 of segment a, is
        Σ_p Σ_q w_p w_q (1 − s_p)² [φ''(ρ) n nᵀ + φ'(ρ)/ρ (I − n nᵀ)], ρ = |A(s_p) − B(s_q)|, n the unit
        vector between the two points (`pair_energy`). The bracket is at most 2k × `CURVATURE_MAX` along n
        (module docstring) and φ'/ρ ≤ 2k(d − ρ + ln 2/β)/ρ across it, below that bound (to 2.3 %) while the
        point overlaps d − ρ stay under d/2; they do where the segments' overlap d − Δ_ab does (ρ ≥ Δ_ab).
        Beyond it no bound holds (φ'/ρ grows as 1/ρ: k is then too small for the load). The weights give
        Σ_p w_p (1 − s_p)² = ∫₀¹ (1 − s)² ds = 1/3 (exact for `quadrature` ≥ 2; 1/4 for 1) times
        Σ_q w_q = 1: a pair's block is at most 1/3 of the bound, which is kept as it was for the
        segment-distance energy (weight w ≤ 1 at the closest point), a margin of 3 on the point block for
        what the block bound leaves out (the coupling of a point to its neighbours). A point belongs to
        two segments, each near at most 2⌈d/Δs⌉ + 1 segments of a rod that crosses it within d, and such
        a rod may press from either side (the neighbouring turns of a coil): 4 (2⌈d/Δs⌉ + 1) pairs at
        most, unless more than two stretches of rod crowd within d of one point. Concrete values."""
        chosen = self._chosen(rods)
        ds = min(float(np.min(np.asarray(rods[i].ds))) for i in chosen)
        d = float(np.max(np.asarray(self.distance)))
        k = float(np.max(np.asarray(self.stiffness)))
        return 2 * CURVATURE_MAX * k * 4 * (2 * math.ceil(d / ds) + 1), 0.0

    def attributes(self):
        return {
            **super().attributes(),
            "sharpness": float(np.max(np.asarray(self.beta()))),  # β in effect, also when not given
            "exclude": -1 if self.exclude is None else self.exclude,
            "capacity": -1 if self.capacity is None else self.capacity,
            "method": self.method,
            "rods": [] if self.rods is None else list(self.rods),
            "quadrature": self.quadrature,
        }
