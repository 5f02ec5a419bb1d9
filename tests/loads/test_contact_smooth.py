"""The contact energy is smooth where strands are parallel (issue 31, "Contact, right first"), and its
pair sum has no scatter in reverse mode ("Contact, then fast"): `jaxrod.loads.contact`, The energy.

- Forces are continuous under tilting and sliding at exactly parallel strands, and mirror-symmetric for
  a mirror-symmetric configuration (the segment-distance energy of before moved a force of 4.0 of 15.3
  from one end node to the other under a tilt of ±1e-6 rad).
- Hessian-vector products (`jax.jvp` of `jax.grad`) equal central differences of the gradient, exactly
  parallel strands included.
- The custom derivative of `symmetric_pair_sum` equals plain automatic differentiation of the same sum,
  to first and second order, and the gradient's jaxpr holds no scatter.
- A gradient through a contact-active run equals Richardson-extrapolated central differences (slow).

All in float64 (`tests/conftest.py`); every tolerance is justified where it is used.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.extend as jex
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.loads import contact
from jaxrod.loads.contact import Contact

D = 0.5  # the contact distance of the parallel strands
GAP = 0.3  # their separation
NODES = 11  # per strand, length 1: Δs = 0.1 = d/5


def strand(X):
    X = np.asarray(X, np.float64)
    ds = float(np.linalg.norm(np.diff(X, axis=0), axis=1).mean())
    return jaxrod.Rod(X, np.tile(np.eye(3), (len(X) - 1, 1, 1)), ds, closed=False)


def parallel(tilt=0.0, slide=0.0):
    """Two straight strands of length 1 along x, `GAP` apart in y; the second turned by `tilt` (rad)
    about z through its middle and moved by `slide` along x."""
    x = np.linspace(0, 1, NODES)
    A = np.stack([x, np.zeros_like(x), np.zeros_like(x)], 1)
    c, s = np.cos(tilt), np.sin(tilt)
    u = x - 0.5
    B = np.stack([0.5 + slide + c * u, GAP + s * u, np.zeros_like(x)], 1)
    return strand(A), strand(B)


TERM = Contact(D, 1.0).prepare(parallel())
SHAPES = tuple(r.X.shape for r in parallel())


def _energy(Xs):
    rods = parallel()
    return TERM.energy(tuple(eqx.tree_at(lambda r: r.X, r, X) for r, X in zip(rods, Xs)), 0.0)


energy = jax.jit(_energy)
grad = jax.jit(jax.grad(_energy))
hvp = jax.jit(lambda Xs, V: jax.jvp(jax.grad(_energy), (Xs,), (V,))[1])


def forces(rods):
    return np.concatenate([-np.asarray(g) for g in grad(tuple(r.X for r in rods))])


def test_forces_continuous_under_tilting_and_sliding():
    F0 = forces(parallel())
    scale = np.abs(F0).max()
    assert scale > 1.0  # the strands are pressed: 0.3 < d = 0.5 (the largest force was 15.3)
    # The force is a C¹ function of the points: a change of O(θ) = 1e-6 in the points moves it by
    # ||Hessian|| · O(θ) ≲ 1e-6·max|F|/GAP·(a few); the old energy moved 0.26·max|F| (4.0 of 15.3). 1e-4
    # relative is far above the first and far below the second.
    for kind in ("tilt", "slide"):
        plus, minus = (forces(parallel(**{kind: s * 1e-6})) for s in (1, -1))
        assert np.abs(plus - minus).max() <= 1e-4 * scale, kind
        assert np.abs(plus - F0).max() <= 1e-4 * scale, kind


def test_forces_mirror_symmetric():
    """The pair is symmetric under x → 1 − x (node i ↔ node N − 1 − i) and under y → GAP − y with the
    strands swapped: F_x is odd and F_y even under the first, F_y of one strand is −F_y of the other
    under the second. The computation is not symmetric in its order of summation: round-off, ~1e-16 per
    term, ~1e-15 relative to max|F| over the ~100 point pairs of a node; 1e-13."""
    F = forces(parallel()).reshape(2, NODES, 3)
    scale = np.abs(F).max()
    np.testing.assert_allclose(F[:, ::-1, 0], -F[:, :, 0], rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(F[:, ::-1, 1], F[:, :, 1], rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(F[1, :, 1], -F[0, :, 1], rtol=0, atol=1e-13 * scale)
    assert np.abs(F[:, :, 2]).max() == 0.0
    # The end nodes are loaded alike (the old energy gave 4.0 and 0).
    assert F[0, 0, 1] == pytest.approx(F[0, -1, 1], rel=1e-13)


def configurations():
    """Exactly parallel strands, the same sliding (a half spacing) and tilted, and two random
    perturbations of them by 0.05 (d/10): contacts at many distances and angles."""
    out = [parallel(), parallel(slide=0.05), parallel(tilt=0.2)]
    rng = np.random.default_rng(0)
    for _ in range(2):
        out.append(tuple(strand(np.asarray(r.X) + 0.05 * rng.standard_normal(r.X.shape)) for r in parallel()))
    return out


def test_hvp_equals_central_differences():
    """jvp of grad against (∇E(X + hV) − ∇E(X − hV))/2h at h = 1e-4 for a random unit direction V. The
    difference's truncation error is h²/6 |∂⁴E[V, V, V]| ≲ h²/6 · k β² · (a few) ~ 1e-8·1600/6·(a few) ≈
    1e-5 here (β = 20/d = 40 the sharpness, the scale of φ's third and fourth derivatives); its round-off
    ε|∇E|/h ~ 1e-12. The check: the error is below 1e-4 of |HVP| and falls as h² (¼ at h/2, to within a
    band for the higher terms), which a wrong second derivative (an O(1) error) cannot do. The exactly
    parallel strands have point pairs at exactly ρ = d (a 0.3–0.4–0.5 triangle), where the softplus's
    argument is 0: a softplus split as max(x, 0) + log1p(e^(−|x|)) has a wrong automatic second
    derivative there (σ'(0) = 1/4 lost), caught here at 2 %."""
    rng = np.random.default_rng(1)
    for rods in configurations():
        Xs = tuple(jnp.asarray(r.X) for r in rods)
        V = tuple(jnp.asarray(rng.standard_normal(s)) for s in SHAPES)
        norm = np.sqrt(sum(float(jnp.sum(v * v)) for v in V))
        V = tuple(v / norm for v in V)
        Hv = np.concatenate([np.asarray(x) for x in hvp(Xs, V)])
        assert np.abs(Hv).max() > 1.0  # in contact

        def cd(h, Xs=Xs, V=V):
            gp = grad(tuple(x + h * v for x, v in zip(Xs, V)))
            gm = grad(tuple(x - h * v for x, v in zip(Xs, V)))
            return np.concatenate([(np.asarray(a) - np.asarray(b)) / (2 * h) for a, b in zip(gp, gm)])

        e1, e2 = (np.abs(cd(h) - Hv).max() for h in (1e-4, 5e-5))
        assert e1 <= 1e-4 * np.abs(Hv).max()
        assert 0.15 <= e2 / e1 <= 0.35 or e1 <= 1e-9 * np.abs(Hv).max()


# --------------------------------------------------------------------------------------------------
# The custom derivative rule
# --------------------------------------------------------------------------------------------------


def _pair_inputs():
    """Segments of the perturbed parallel strands, their symmetric partner lists (all pairs, the
    exclusion applied) and the parameters, as `Contact.energy` passes them."""
    rods = configurations()[3]
    P0, P1, labels = contact._segments(rods, (0, 1))
    r = TERM.cutoff()
    j, keep = TERM.partners(P0, P1, labels, r)
    return P0, P1, jnp.asarray(j), jnp.asarray(keep), TERM.distance, TERM.beta(), r


def _count(jaxpr, word):
    """The equations whose primitive's name contains `word`, in `jaxpr` and its sub-jaxprs."""
    n = 0
    for eqn in jaxpr.eqns:
        n += word in eqn.primitive.name
        for v in eqn.params.values():
            for sub in v if isinstance(v, (tuple, list)) else (v,):
                if isinstance(sub, jex.core.ClosedJaxpr):
                    n += _count(sub.jaxpr, word)
                elif isinstance(sub, jex.core.Jaxpr):
                    n += _count(sub, word)
    return n


def test_gradient_has_no_scatter():
    """The reverse mode of the pair sum transposes the product with the row gradients only: no
    scatter-add of the partners' cotangents, in the sum itself and in `Contact.energy` (all pairs); the
    plain sum's gradient has one (so the count sees it)."""
    P0, P1, j, keep, d, b, r = _pair_inputs()
    for f, want in ((contact.symmetric_pair_sum, 0), (contact.plain_pair_sum, None)):
        g = jax.make_jaxpr(jax.grad(lambda P0, P1, f=f: f(P0, P1, j, keep, d, b, r), argnums=(0, 1)))
        n = _count(g(P0, P1).jaxpr, "scatter")
        assert (n == 0) if want == 0 else (n > 0), (f.__name__, n)
    Xs = tuple(r.X for r in parallel())
    assert _count(jax.make_jaxpr(jax.grad(_energy))(Xs).jaxpr, "scatter") == 0


@pytest.mark.slow  # ~6 s quiet (35 s on 2 loaded cores): the compilation of reverse over reverse, twice
def test_rule_equals_plain_autodiff():
    """The rule's value, gradient and second derivatives (forward over reverse, and reverse over reverse
    of a scalar of the gradient) against plain AD of the un-customized sum, also in d and β: the same
    terms summed in another order (each pair's derivative once from each of its two rows against both
    from one), round-off ~1e-15 relative; 1e-12. j and keep (integers, booleans) take float0 tangents."""
    P0, P1, j, keep, d, b, r = _pair_inputs()
    args = (P0, P1, j, keep, d, b, r)
    assert float(contact.symmetric_pair_sum(*args)) == float(contact.plain_pair_sum(*args))
    rng = np.random.default_rng(2)
    V0, V1 = (jnp.asarray(rng.standard_normal(P0.shape)) for _ in range(2))
    W = jnp.asarray(rng.standard_normal(P0.shape))

    def first(f):
        return jax.grad(lambda P0, P1, d, b: f(P0, P1, j, keep, d, b, r), argnums=(0, 1, 2, 3))

    tangents = (
        V0,
        V1,
        np.zeros(j.shape, jax.dtypes.float0),
        np.zeros(keep.shape, jax.dtypes.float0),
        d,
        b,
        r,
    )

    def jvp_of(f):  # a JVP in every argument at once, the integer ones with float0 tangents
        return jax.jit(lambda a, t: jax.jvp(f, a, t)[1])(args, tangents)

    @functools.partial(jax.jit, static_argnames="f")
    def checks_of(P0, P1, d, b, f):
        g = first(f)(P0, P1, d, b)
        hvp = jax.jvp(lambda P0, P1: first(f)(P0, P1, d, b), (P0, P1), (V0, V1))[1]
        rr = jax.grad(lambda P0, d: jnp.sum(W * first(f)(P0, P1, d, b)[0]), argnums=(0, 1))(P0, d)
        return (*g, *hvp, *rr)

    got, want = (
        [*checks_of(P0, P1, d, b, f), jvp_of(f)] for f in (contact.symmetric_pair_sum, contact.plain_pair_sum)
    )
    for a, w in zip(got, want):
        a, w = np.asarray(a), np.asarray(w)
        assert np.abs(w).max() > 0
        np.testing.assert_allclose(a, w, rtol=0, atol=1e-12 * np.abs(w).max())


# --------------------------------------------------------------------------------------------------
# A gradient through a contact-active run
# --------------------------------------------------------------------------------------------------

RING_D = 0.3


def two_rings(nodes=24):
    """Two rings of radius 1 in the plane z = 0 in local drag (`Dry`), turned by half a node spacing so
    that each has an edge parallel to y at its left and right, the second a translate of the first:
    their facing edges are exactly parallel, 0.9 d apart (contact from the start). A `Motor` turns
    ring 0's first triad about z, a `BodyForce` pushes ring 1 into ring 0."""
    a = jaxrod.ring(nodes, 1.0, 1)
    c, s = np.cos(np.pi / nodes), np.sin(np.pi / nodes)
    Rz = jnp.asarray([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    A = jaxrod.Rod(a.X @ Rz.T, a.D @ Rz.T, a.ds)
    gap = 2 * float(jnp.max(A.X[:, 0])) + 0.9 * RING_D
    B = jaxrod.Rod(A.X + jnp.asarray([gap, 0.0, 0.0]), A.D, A.ds)
    terms = (
        jaxrod.Motor(0, rate=1.0, stiffness=5.0, rod_at=A, axis=[0.0, 0.0, 1.0]),
        jaxrod.BodyForce([-0.5, 0.0, 0.0], rods=(1,)),
        Contact(RING_D, 2.0),
    )
    return jaxrod.Scene((A, B), jaxrod.Moduli([1.0, 1.0, 0.8], 10.0), jaxrod.Dry(1.0, 1.0), terms=terms)


@pytest.mark.slow  # its compilation (reverse mode of a run with contact) is ~60 s quiet, ~290 s loaded
def test_gradient_through_contact_run_equals_richardson_differences():
    """d(loss)/d(contact stiffness, motor rate, force) through `solve`, loss a fixed random weighting of
    the final displacements, against central differences at h and h/2 extrapolated, R = (4 D(h/2) −
    D(h))/3, h = 1e-3 |p|: R's truncation is O(h⁴) ~ 1e-13 relative for a smooth loss (the C^∞ energy;
    measured |D(h) − D(h/2)| ≤ 3.3e-7 relative, so the h⁴ term is ≲ 1e-13), its round-off
    ~ε|loss|/(h|g|) ~ 1e-12. Measured: agreement to 1e-10. 1e-5 is the issue's bound. Over these 1000
    steps (t = 1.09) the facing edges turn through parallel; with the segment-distance energy the same
    check gave AD gradients of 1e8–4e9 against differences of −0.08, 0.89 and 10.3 (the second derivative
    of the clamped closest points grows as 1/(ac − b²) near parallel segments), and |D(h) − D(h/2)| of
    0.5–12 % (a kinked loss)."""
    scene = two_rings()
    assert float(scene.terms[2].energy(scene.rods)) > 0  # contact from the start
    dt = 0.5 * jaxrod.stable_dt(scene)
    steps = 1000
    W = jax.random.normal(jax.random.PRNGKey(0), (2,) + scene.rods[0].X.shape)

    def loss(theta):
        sc = jaxrod.set_parameter(scene, "terms[2].stiffness", theta[0])
        sc = jaxrod.set_parameter(sc, "terms[0].rate", theta[1])
        sc = jaxrod.set_parameter(sc, "terms[1].force", theta[2] * jnp.asarray([-1.0, 0.0, 0.0]))
        tr = jaxrod.solve(sc, steps * dt, dt, save_every=steps, checkpoint_every=steps)
        # Displacements, not positions: the positions' size would only add round-off to the differences.
        return sum(jnp.sum(W[i] * (tr.X[i][-1] - tr.X[i][0])) for i in range(2))

    theta0 = jnp.asarray([2.0, 1.0, 0.5])
    vg = jax.jit(jax.value_and_grad(loss))  # one compilation, also for the differences
    _, g = vg(theta0)
    for k in range(3):

        def D(h, k=k):
            e = jnp.zeros(3).at[k].set(h)
            return (float(vg(theta0 + e)[0]) - float(vg(theta0 - e)[0])) / (2 * h)

        h = 1e-3 * float(theta0[k])
        R = (4 * D(h / 2) - D(h)) / 3
        assert abs(float(g[k]) - R) <= 1e-5 * abs(R), (k, float(g[k]), R)
