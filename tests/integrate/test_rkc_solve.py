"""RKC in `jaxrod.solve` (issue 18): the stage count fixed from the initial stiffness, reverse-mode
gradients through it against central differences, the start-up of the first step, and the stiffness
guard (`jaxrod.StabilityError`, `jaxrod.StabilityWarning`)."""

import math
import re
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod import chebyshev as ch
from jaxrod import presets


def dry_ring(b=54.0):
    """A 16-node twisted ring bent by modes 2 and 3 and stretched by 3%: off the slow manifold (the
    stretch relaxes at the stiff rate ~4b/(ζΔs²) ≈ 1400)."""
    r = jaxrod.ring(16, 1.0, 2, perturbation=[(2, 0.15), (3, 0.1)])
    return jaxrod.Scene(
        jaxrod.Rod(r.X * 1.03, r.D, r.ds), jaxrod.Moduli([0.3, 0.3, 0.2], b), jaxrod.Dry(1.0, 1.0)
    )


def stokes_ring():
    """A 16-node ring (radius 1, twist 2, modes 2 and 3) in Stokes flow on an 8³ grid of side 4 (c = h)."""
    g = jaxrod.Grid(8, 4.0)
    r = jaxrod.ring(16, 1.0, 2, perturbation=[(2, 0.1), (3, 0.05)])
    rod = jaxrod.scene.centered(jaxrod.Rod(r.X * 1.02, r.D, r.ds), 4.0)
    return jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Stokes(g, 0.5, jaxrod.Delta(g.h)))


def test_solve_fixes_the_stage_count_from_the_initial_stiffness():
    """`RKC().prepare` on the Dry ring: ρ₀ from 30 power iterations is the closed-form λ_max = 2/stable_dt
    to 2% (`test_chebyshev.py`), so s is the smallest count with β(s) ≥ 2λ_maxΔt for λ_max within 2%,
    and k the smallest with λ_maxΔt/2ᵏ ≤ 1 (same tolerance). `solve` with `RKC()` takes those steps:
    its frames equal those with the prepared stepper bit for bit."""
    sc, dt = dry_ring(), 0.02
    lam = 2 / jaxrod.stable_dt(sc)
    st = jaxrod.RKC().prepare(sc, dt)
    allowed = {int(ch.stages_for(f * lam * dt)) for f in (0.98, 1.0, 1.02)}
    assert st.stages in allowed, (st.stages, allowed)
    assert st.startup in {math.ceil(math.log2(f * lam * dt)) for f in (0.98, 1.02)}
    assert ch.beta(st.stages) >= 2 * 0.98 * lam * dt
    a = jaxrod.solve(sc, 0.2, dt, save_every=2, stepper=jaxrod.RKC())
    b = jaxrod.solve(sc, 0.2, dt, save_every=2, stepper=st)
    np.testing.assert_array_equal(a.X, b.X)
    assert st.prepare(sc, dt) is st  # nothing left to choose
    assert st.differentiable and not jaxrod.RKC().differentiable


@pytest.mark.slow  # ~45 s (Dry) and ~1.5 min (Stokes) of compiling the gradient on 2 cores
@pytest.mark.parametrize("model", ["dry", "stokes"])
def test_gradient_through_rkc_matches_central_differences(model):
    """d/dθ of a trajectory misfit by reverse mode through `solve` with RKC at 15-20x the explicit limit
    (stages fixed by `prepare`, with the start-up substeps), for θ = log a₁, log a₃, log μ (Dry: log ζ)
    and a step of the initial centerline along a fixed direction, against central differences.
    Steps h = 1e-4 in the log-parameters and 1e-5 in X: the truncation error is ~h²|J‴|/6|J′| ≲ 1e-8
    relative and the round-off ~ε|J|/(h|J′|) ≲ 1e-10, so the issue's bound 1e-6 relative holds with
    room to spare unless the gradient is wrong. One gradient of all four (one compilation)."""
    sc = dry_ring() if model == "dry" else stokes_ring()
    dt = 15 * jaxrod.stable_dt(sc) if model == "dry" else 20 * jaxrod.stable_dt(sc)
    dt = float(f"{dt:.2g}")
    st = jaxrod.RKC().prepare(sc, dt)
    assert st.startup > 0 and st.stages > 3
    target = jaxrod.solve(sc, 8 * dt, dt, save_every=2, stepper=st).X * 1.01
    names = ("a1", "a3", "drag" if model == "dry" else "mu")
    direction = jnp.cos(jnp.arange(sc.rod.X.size).reshape(sc.rod.X.shape) * 1.3)
    direction = direction / jnp.linalg.norm(direction)
    x0 = jnp.asarray([math.log(float(jaxrod.get_parameter(sc, n))) for n in names] + [0.0])

    @jax.jit
    def loss(x):
        s = eqx.tree_at(lambda s: s.rod.X, sc, sc.rod.X + x[3] * direction)
        for i, n in enumerate(names):
            s = jaxrod.set_parameter(s, n, jnp.exp(x[i]))
        tr = jaxrod.solve(s, 8 * dt, dt, save_every=2, stepper=st)
        return jnp.mean(jnp.sum((tr.X - target) ** 2, -1))

    g = jax.jit(jax.grad(loss))(x0)
    for i, (what, h) in enumerate(zip(names + ("X",), (1e-4, 1e-4, 1e-4, 1e-5))):
        e = jnp.zeros(4).at[i].set(h)
        fd = float((loss(x0 + e) - loss(x0 - e)) / (2 * h))
        assert abs(float(g[i]) - fd) <= 1e-6 * abs(fd), (what, float(g[i]), fd)


def test_startup_removes_the_stiff_transient_error():
    """The Dry ring starts 3% stretched, a transient at rate ρ ≈ 1450 (ρΔt = 58 at Δt = 0.04). Measured
    centerline errors at t = 0.4 against midpoint at Δt = 2.5e-5 (itself 1e-9 off): without the start-up
    2.5e-3, 1.3e-3, 1.7e-4 at Δt = 0.04, 0.02, 0.01; with it 1.2e-4, 9.2e-5, 2.3e-5. Asserted at
    Δt = 0.04: the start-up makes the error at least 10x smaller (measured 21x)."""
    sc, T, dt = dry_ring(), 0.4, 0.04
    ref = jaxrod.solve(sc, T, 2.5e-5, save_every=16000).X[-1]
    err = {}
    for k in (0, None):
        st = jaxrod.RKC(startup=k).prepare(sc, dt)
        X = jaxrod.solve(sc, T, dt, save_every=round(T / dt), stepper=st).X[-1]
        err[k] = float(jnp.max(jnp.abs(X - ref)))
    assert err[None] * 10 <= err[0], err


@pytest.mark.slow  # four stage counts compiled (~40 s on 2 cores)
def test_the_guard_refuses_too_few_fixed_stages():
    """A fixed stage count below the stiffness: β(4) = 9.7 against ρΔt ≈ 29 (Dry ring, Δt = 0.02) is
    unstable; `solve` raises `StabilityError` naming the spectral radius reached and a count that
    would do, with the frames in `trajectory`. β(7) = 31.4 ≥ ρΔt but below √2·ρΔt: stable, with a
    `StabilityWarning` that the margin is used up; with 12 stages (β = 92.4) nothing is said."""
    sc, dt = dry_ring(), 0.02
    with pytest.raises(
        jaxrod.StabilityError, match=r"solve: the stiffness .* β\(4\) = 9\.7.*RKC\(stages=1[01]\)"
    ) as e:
        jaxrod.solve(sc, 0.2, dt, stepper=jaxrod.RKC(stages=4, startup=0))
    assert e.value.trajectory is not None and e.value.trajectory.X.shape[0] == 11
    with pytest.warns(jaxrod.StabilityWarning, match=r"less than √safety of margin"):
        jaxrod.solve(sc, 0.2, dt, stepper=jaxrod.RKC(stages=7))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jaxrod.solve(sc, 0.2, dt, stepper=jaxrod.RKC(stages=12))
    # Inside the caller's jit the same condition stops the run through eqx.error_if.
    run = jax.jit(lambda s: jaxrod.solve(s, 0.2, dt, stepper=jaxrod.RKC(stages=4, startup=0)).X)
    with pytest.raises(Exception, match=r"solve: the steps of RKC\(.*stages=4.*\) were unstable"):
        jax.block_until_ready(run(sc))


@pytest.mark.slow  # the Stokes Michell ring to t = 40 at Δt = 1, twice (~1 min on 2 cores)
def test_the_guard_sees_the_buckling_ring_stiffen():
    """The Stokes Michell ring (n = 16, 48 nodes, ex4 moduli): while it buckles the strands approach and
    ρ rises from 254 to over 400 (`jaxrod.chebyshev` module docstring). With stages fixed for safety
    1.2 (β(s) ≥ 1.2ρ₀Δt) that rise makes the fixed stages unstable, and `solve` says so
    (`StabilityError`); with the default safety 2 it stays stable and `solve` warns that the margin is
    used up, reporting the largest ρ, which is asserted > 1.4ρ₀ (ρ₀ from 30 power iterations on the
    initial state; the rise to over 400 from 254 is 1.57ρ₀, so 1.4 leaves the estimate's lag room)."""
    sc = presets.build(presets.config("michell", model="stokes", n=16, nodes=48, amplitude=0.05))
    with pytest.raises(jaxrod.StabilityError, match="the stiffness rose during the run"):
        jaxrod.solve(sc, 40.0, 1.0, stepper=jaxrod.RKC(safety=1.2))
    with pytest.warns(jaxrod.StabilityWarning, match=r"spectral radius reached (\d+)") as record:
        tr = jaxrod.solve(sc, 40.0, 1.0, stepper=jaxrod.RKC())
    assert np.all(np.isfinite(np.asarray(tr.X)))
    msg = next(str(w.message) for w in record if "spectral radius reached" in str(w.message))
    rho = float(re.search(r"spectral radius reached ([0-9.]+(?:e[+-]?[0-9]+)?)", msg).group(1))
    rho0 = float(jaxrod.spectral_radius(sc, jaxrod.State(sc.rod, sc.u), iters=30)[0])
    assert rho > 1.4 * rho0, (rho, rho0)
