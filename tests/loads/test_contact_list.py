"""The neighbour list of `jaxrod.Contact` kept from step to step of a run (`Contact.refresh`,
`jaxrod.State.caches`, `jaxrod/loads/contact.py` module docstring, Search): the run with the list equals
the run with a fresh search at every evaluation, the list is rebuilt exactly when a point has moved more
than half the skin, an overflow names the capacity to pass, and the drivers (`solve`, `simulate`,
chunks, resume, `vmap`, `jax.grad`) give the same results as without a list."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.integrate import engine
from jaxrod.integrate.step import initial_state
from jaxrod.loads.contact import SKIN, Contact, NeighbourList

MODULI = jaxrod.Moduli(1.0, 10.0)


def squashed(n=40, gap=0.5):
    """A closed ring of n nodes flattened into a loop whose two sides are `gap` d apart (d = 1.5 Δs,
    returned): self-contact along the loop, which pushes the sides apart, so the points move."""
    rod = jaxrod.ring(n, 1.0, 0)
    d = 1.5 * float(rod.ds)
    X = np.array(rod.X)
    X[:, 1] *= 0.5 * gap * d
    X += 1e-3 * d * np.random.default_rng(0).standard_normal(X.shape)
    return jaxrod.Rod(X, rod.D, rod.ds, closed=True), d


def dry_scene(skin_frac=0.05, n=40, **kw):
    """The Dry scene of `squashed` with `Contact(d, method="cells")` (the candidate search, and so the
    run's list, also below `ALL_PAIRS_UP_TO` segments) and the skin `skin_frac` d."""
    rod, d = squashed(n)
    term = Contact(d, 1.0, skin=skin_frac * d, method="cells", **kw)
    return jaxrod.Scene(rod, MODULI, jaxrod.Dry(), terms=(term,)), d


def loop(scene, dt, steps, listed):
    """The end state of `steps` Midpoint steps (`engine.advance`) with the run's neighbour list (`listed`:
    the triple from `engine.start`) or a fresh search at every evaluation (no caches)."""
    stepper = jaxrod.Midpoint()
    step = engine.advance(stepper, scene, dt)

    @jax.jit
    def run(scene):
        state = initial_state(scene)
        if listed:
            sc = engine.start(stepper, scene, state, dt)
        else:
            sc = (state, stepper.init(scene, state, dt), jnp.zeros((), jnp.int32))
        return jax.lax.fori_loop(0, steps, lambda _, c: step(c), sc)[0]

    return run(scene)


@pytest.mark.slow  # ~20 s on 2 cores: two compiled loops of the contact gradient
def test_run_with_the_list_equals_the_fresh_search():
    """60 Dry steps of a ring in self-contact that pushes its sides apart, skin 0.05 d: the list is
    rebuilt several times (counted by the list), and the end state equals that of the run searching
    afresh at every evaluation to round-off: both evaluate the same pairs within r (a rebuilt list
    holds every pair within r + skin), only their order in the rows differs."""
    scene, d = dry_scene()
    dt = 0.5 * float(jaxrod.stable_dt(scene))
    a, b = loop(scene, dt, 60, True), loop(scene, dt, 60, False)
    assert b.caches is None
    builds = int(a.caches[0].builds)
    moved = float(jnp.max(jnp.linalg.norm(a.rods[0].X - scene.rods[0].X, axis=-1)))
    assert moved > 0.1 * d  # the sides moved apart: 4 half-skins, so at least 3 rebuilds after the first
    assert builds >= 4
    # Round-off of the summation order: ~ε |F| dt per step, over 60 steps of a dissipative run; 1e-13 d.
    np.testing.assert_allclose(np.asarray(a.rods[0].X), np.asarray(b.rods[0].X), rtol=0, atol=1e-13 * d)


def moved_by(rod, dx, k=7):
    """The rod with point k moved by dx along z."""
    Y = np.asarray(rod.X).copy()
    Y[k, 2] += dx
    return (eqx.tree_at(lambda r: r.X, rod, jnp.asarray(Y)),)


def test_rebuilt_exactly_when_a_point_moved_more_than_half_the_skin():
    """`refresh` keeps the list while every end point is within skin/2 of where it was built and
    rebuilds it (`builds` + 1) once one is beyond, by 1e-9 relative either side of skin/2."""
    scene, d = dry_scene(skin_frac=SKIN)
    term, rods = scene.terms[0], scene.rods
    skin = float(term.list_skin())
    assert skin == pytest.approx(SKIN * d)
    refresh = jax.jit(lambda rods, c: term.refresh(rods, c))
    nl = jax.jit(lambda rods: term.refresh(rods))(rods)
    assert isinstance(nl, NeighbourList) and int(nl.builds) == 1
    assert int(refresh(moved_by(rods[0], 0.5 * skin * (1 - 1e-9)), nl).builds) == 1
    assert int(refresh(moved_by(rods[0], 0.5 * skin * (1 + 1e-9)), nl).builds) == 2


@pytest.mark.slow  # ~20 s on 2 cores (the compiles of the contact gradient)
def test_a_kept_list_holds_every_pair_in_range():
    """After every point moved by just under skin/2 in a random direction the list is kept (no
    rebuild), and it still holds every pair within r: the energy and its gradient with it equal the
    fresh search's to round-off."""
    scene, d = dry_scene(skin_frac=SKIN)
    term, rods = scene.terms[0], scene.rods
    skin = float(term.list_skin())
    nl = term.refresh(rods)
    X = np.asarray(rods[0].X)
    u = np.random.default_rng(1).standard_normal(X.shape)
    Y = X + 0.5 * skin * (1 - 1e-6) * u / np.linalg.norm(u, axis=-1, keepdims=True)
    at = (eqx.tree_at(lambda r: r.X, rods[0], jnp.asarray(Y)),)
    assert int(term.refresh(at, nl).builds) == 1
    with_list = term.with_cache(nl)

    def vg(t):
        return jax.jit(jax.value_and_grad(lambda Y: t.energy((eqx.tree_at(lambda r: r.X, rods[0], Y),), 0.0)))

    (E1, G1), (E0, G0) = vg(with_list)(jnp.asarray(Y)), vg(term)(jnp.asarray(Y))
    assert float(E0) > 0  # pairs in range
    # The same pairs, summed in another order: round-off, ~1e-16 relative; 1e-12.
    assert float(E1) == pytest.approx(float(E0), rel=1e-12)
    np.testing.assert_allclose(np.asarray(G1), np.asarray(G0), rtol=0, atol=1e-12 * float(jnp.abs(G0).max()))


def test_overflow_names_the_capacity_to_pass():
    """A list that needs more partners than `capacity` raises at its build, inside `jit`, naming the
    capacity given and the one to pass."""
    rod, d = squashed()
    term = Contact(d, 1.0, capacity=2, skin=0.5 * d, method="cells").prepare((rod,))
    assert term.capacity == 2
    with pytest.raises(
        Exception,
        match=r"got capacity=2, but a segment had between \d+ and \d+\. Pass Contact\(\.\.\., capacity=\d+\)",
    ):
        jax.block_until_ready(jax.jit(lambda r: term.refresh(r).j)((rod,)))


def test_no_list_without_a_search_nor_for_terms_without_a_cache():
    """All pairs (`method="all_pairs"`) keep no list, nor do terms without a cache
    (`AbstractTerm.refresh`'s default): the scene's caches are then `None` and the run is the one it was
    before lists. `"auto"` below `ALL_PAIRS_UP_TO` segments keeps a list of every partner (S − 1 wide:
    it cannot overflow)."""
    rod, d = squashed()
    tether = jaxrod.Tether(0, stiffness=1.0, rod_at=rod)
    S = rod.D.shape[0]
    auto = jaxrod.Scene(rod, MODULI, jaxrod.Dry(), terms=(Contact(d, 1.0),)).refresh((rod,))[0]
    assert isinstance(auto, NeighbourList) and auto.j.shape == (S, S - 1)
    for terms in ((Contact(d, 1.0, method="all_pairs"), tether), (tether,), ()):
        scene = jaxrod.Scene(rod, MODULI, jaxrod.Dry(), terms=terms)
        assert scene.refresh(scene.rods) is None
        assert scene.cached(None) is scene
    scene = jaxrod.Scene(rod, MODULI, jaxrod.Dry(), terms=(tether, Contact(d, 1.0, method="cells")))
    caches = jax.jit(lambda sc: sc.refresh(sc.rods))(scene)
    assert caches[0] is None and isinstance(caches[1], NeighbourList)
    cached = scene.cached(caches).terms
    same = lambda a, b: all(x is y for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))
    assert same(cached[1].neighbours, caches[1])  # the list goes to Contact, the tether is as it was
    assert same(cached[0], scene.terms[0]) and scene.terms[1].neighbours is None


# --------------------------------------------------------------------------------------------------
# The drivers
# --------------------------------------------------------------------------------------------------


def without_list(scene):
    """The same scene whose `Contact` evaluates all pairs (no list)."""
    term = scene.terms[0]
    return eqx.tree_at(lambda s: s.terms, scene, (dataclasses.replace(term, method="all_pairs"),))


@pytest.mark.slow  # ~60 s on 2 cores (235 s for both kinds at a load of 19): compiled runs of each driver
@pytest.mark.parametrize("kind", ["dry", "stokes"])
def test_solve_and_simulate_with_the_list(kind):
    """A Dry and a Stokes scene in self-contact through `solve` and `simulate` (chunks of one frame and
    of all frames), with the run's list (skin 0.05 d: rebuilt): the chunked runs equal each other
    exactly (the list is carried from chunk to chunk) and `solve` to round-off; for Dry, `solve` equals
    all pairs without a list to round-off."""
    rod, d = squashed(40)
    terms = (Contact(d, 1.0, skin=0.05 * d, method="cells"),)
    if kind == "dry":
        scene = jaxrod.Scene(rod, MODULI, jaxrod.Dry(), terms=terms)
    else:
        L = 4.0
        grid = jaxrod.Grid(16, L)
        scene = jaxrod.Scene(jaxrod.scene.centered(rod, L), MODULI, jaxrod.Stokes(grid, 1.0), terms=terms)
    dt = 0.5 * float(jaxrod.stable_dt(scene))
    t1 = 40 * dt
    a = jaxrod.solve(scene, t1, dt, save_every=10)
    moved = float(np.max(np.linalg.norm(np.asarray(a.X[-1] - a.X[0]), axis=-1)))
    assert moved > 0.05 * d  # ≥ 2 half-skins: rebuilt
    if kind == "dry":
        b = jaxrod.solve(without_list(scene), t1, dt, save_every=10)
        # Round-off of the summation order (test_run_with_the_list_equals_the_fresh_search); 1e-12 d.
        np.testing.assert_allclose(np.asarray(a.X), np.asarray(b.X), rtol=0, atol=1e-12 * d)
    s1 = jaxrod.simulate(scene, t1, dt, save_every=10, frames_per_chunk=1, progress=False)
    s4 = jaxrod.simulate(scene, t1, dt, save_every=10, frames_per_chunk=4, progress=False)
    np.testing.assert_array_equal(np.asarray(s1.X), np.asarray(s4.X))
    # solve's checkpointed scan and simulate's loop: the same steps, compiled apart; round-off, 1e-12 d
    np.testing.assert_allclose(np.asarray(s1.X), np.asarray(a.X), rtol=0, atol=1e-12 * d)


@pytest.mark.slow  # ~20 s on 2 cores
def test_resumed_run_rebuilds_the_list_and_equals_the_whole_run(tmp_path):
    """A run split by a resume from its file (the list is not saved: the resumed run builds it afresh
    at the saved frame) equals the uninterrupted run to round-off, and the file's attributes do not
    depend on the list."""
    scene, d = dry_scene()
    dt = 0.5 * float(jaxrod.stable_dt(scene))
    whole = jaxrod.simulate(scene, 40 * dt, dt, save_every=10, progress=False)
    path = tmp_path / "run.h5"
    jaxrod.simulate(scene, 20 * dt, dt, save_every=10, out=path, progress=False)
    resumed = jaxrod.simulate(scene, 40 * dt, dt, save_every=10, resume=path, progress=False)
    # Round-off of the summation order of a list built at another point; 1e-12 d.
    np.testing.assert_allclose(np.asarray(resumed.X), np.asarray(whole.X), rtol=0, atol=1e-12 * d)


@pytest.mark.slow  # ~20 s on 2 cores
def test_vmapped_runs_with_the_list_equal_a_loop():
    """An ensemble of 2 (`jax.vmap` of `solve` over the contact stiffness; the rebuild's condition is
    then per member, the list rebuilt for both when either needs it and kept where not) equals the
    loop of the two runs to round-off."""
    scene, d = dry_scene()
    dt = 0.5 * float(jaxrod.stable_dt(scene))
    ks = jnp.asarray([1.0, 3.0])

    def run(k):
        return jaxrod.solve(
            eqx.tree_at(lambda s: s.terms[0].stiffness, scene, k), 40 * dt, dt, save_every=40
        ).X

    batched = jax.vmap(run)(ks)
    for i, k in enumerate(ks):
        np.testing.assert_allclose(np.asarray(batched[i]), np.asarray(run(k)), rtol=0, atol=1e-12 * d)
    assert not np.allclose(np.asarray(batched[0]), np.asarray(batched[1]))  # the members differ


@pytest.mark.slow  # ~40 s on 2 cores (~2 min at a load of 15): a compiled reverse-mode run
def test_gradient_through_solve_with_the_list_equals_central_differences():
    """`jax.grad` through `solve` (with the run's list, rebuilt on the way: skin 0.05 d) with respect to
    the contact stiffness: the integer list is not differentiated, and the gradient equals central
    differences of the same run."""
    scene, d = dry_scene()
    dt = 0.5 * float(jaxrod.stable_dt(scene))

    @jax.jit
    def J(k):
        s = eqx.tree_at(lambda s: s.terms[0].stiffness, scene, k)
        return jnp.sum(jaxrod.solve(s, 20 * dt, dt, save_every=20).X[-1] ** 2)

    k, h = 1.0, 1e-4
    g = float(jax.grad(J)(jnp.asarray(k)))
    fd = float((J(jnp.asarray(k + h)) - J(jnp.asarray(k - h))) / (2 * h))
    assert g != 0
    # central differences: truncation h² J'''/6 ~ 1e-9 relative, round-off ε|J|/h ~ 1e-12; 1e-7
    assert g == pytest.approx(fd, rel=1e-7)
