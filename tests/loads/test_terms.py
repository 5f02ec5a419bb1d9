"""Energy terms (tethers, motors, body forces; `jaxrod.loads.terms`) and scenes of several rods: the loads
come from the total energy by AD (`jaxrod.loads.total`), several rods spread into one field."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.coupling.exchange import forcing
from jaxrod.fluid.grid import laplacian
from jaxrod.integrate.step import rates
from jaxrod.rod.rotation import rotate_triads
from jaxrod.scene import centered

L = 10.0
EX4 = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)


def ring(nodes=32, R=2.0, twist=3, amp=0.1, shift=(0.0, 0.0, 0.0)):
    r = centered(jaxrod.ring(nodes, R, twist, perturbation=(2, amp)), L)
    return eqx_move(r, shift)


def eqx_move(rod, shift):
    return jaxrod.Rod(rod.X + jnp.asarray(shift), rod.D, rod.ds, closed=rod.closed)


def open_rod(nodes=20, length=3.0, shift=(2.0, 2.0, 2.0)):
    s = jaxrod.straight(nodes, length, twist=0.3)
    bent = s.X + 0.05 * jnp.sin(jnp.arange(nodes + 1.0))[:, None] * jnp.asarray([1.0, 0.0, 0.0])
    return jaxrod.Rod(bent + jnp.asarray(shift), s.D, s.ds, closed=False)


def stokes(n=16):
    return jaxrod.Stokes(jaxrod.Grid(n, L), 0.01)


def replaced(rods, j, X, D):
    """The tuple of rods with rod j's X and D replaced."""
    return tuple(jaxrod.Rod(X, D, r.ds, r.closed) if i == j else r for i, r in enumerate(rods))


def rotation(D, theta):
    """The triads `D` (Q, 3, 3) rotated by the rotation vectors `theta` (Q, 3)."""
    return rotate_triads(D, theta)


# --------------------------------------------------------------------------------------------------
# The terms' energies and their loads
# --------------------------------------------------------------------------------------------------


def test_tether_force_and_torque_are_the_springs():
    """A point tether is a linear spring, ∂E/∂X_p = k (X_p − Y_p); a triad tether rotated by φ about n
    from its target has E = k_r (1 − cos φ) and the torque Σᵢ Dⁱ × ∂E/∂Dⁱ = k_r sin φ n (module
    docstring of jaxrod.loads.terms), both to round-off."""
    rod = open_rod()
    Y = rod.X[jnp.asarray([0, 5])] + jnp.asarray([[0.1, -0.2, 0.05], [0.0, 0.3, 0.0]])
    n = jnp.asarray([0.3, -0.5, 0.8]) / jnp.linalg.norm(jnp.asarray([0.3, -0.5, 0.8]))
    phi = 0.7
    T = rotation(rod.D[jnp.asarray([3])], -phi * n[None])  # the target: the triad turned back by φ
    k, kr = 2.5, 1.7
    tether = jaxrod.Tether((0, 5), Y, k, triads=(3,), target_triads=T, rotational_stiffness=kr)
    scene = jaxrod.Scene(rod, EX4, jaxrod.Dry(), terms=(tether,))
    gX, tau = scene.gradient(rod)
    gX0, tau0 = jaxrod.energy_gradient(rod, EX4)
    dX, dT = gX[0] - gX0, tau[0] - tau0
    want = jnp.zeros_like(rod.X).at[0].set(k * (rod.X[0] - Y[0])).at[5].set(k * (rod.X[5] - Y[1]))
    assert jnp.max(jnp.abs(dX - want)) < 1e-13  # a linear spring: exact up to round-off of O(1) values
    assert jnp.max(jnp.abs(dT.at[3].set(0.0))) < 1e-14  # only the tethered triad feels a couple
    assert jnp.max(jnp.abs(dT[3] - kr * np.sin(phi) * n)) < 1e-13
    E = tether.energy((rod,), 0.0)
    want_E = 0.5 * k * jnp.sum((rod.X[jnp.asarray([0, 5])] - Y) ** 2) + kr * (1 - np.cos(phi))
    assert abs(E - want_E) < 1e-14


def test_motor_target_turns_at_its_rate():
    """T(t) = exp(ωt â×) T₀: held at T₀, the triad's energy is k_r (1 − cos ωt) at every t (exact), and the
    couple on it is −k_r sin(ωt) â (it is pulled forward along the target's turn)."""
    rod = open_rod()
    omega, kr = 0.9, 3.0
    motor = jaxrod.Motor(0, omega, kr, rod_at=rod)
    scene = jaxrod.Scene(rod, EX4, jaxrod.Dry(), terms=(motor,))
    a = rod.D[0, 2]
    for t in (0.0, 0.4, 2.0, 5.0):
        E = motor.energy((rod,), jnp.asarray(t))
        assert abs(E - kr * (1 - np.cos(omega * t))) < 1e-13
        tau = scene.gradient(rod, jnp.asarray(t))[1][0] - jaxrod.energy_gradient(rod, EX4)[1]
        assert jnp.max(jnp.abs(tau[0] + kr * np.sin(omega * t) * a)) < 1e-13


def test_body_force_total_is_force_times_length():
    """−Σ ∂E/∂X of BodyForce(F) is F times the rod's length MΔs, for closed and open rods (the trapezoid
    weights of `point_weights`), and the points of a closed ring in Dry drift on average at exactly
    U = F/ζ (the elastic forces sum to zero and every point has the same drag ζΔs)."""
    F = jnp.asarray([0.2, -0.1, -1.0])
    for rod in (ring(), open_rod()):
        scene = jaxrod.Scene(rod, EX4, jaxrod.Dry(2.0, 1.0), terms=(jaxrod.BodyForce(F),))
        gX = scene.gradient(rod)[0][0] - jaxrod.energy_gradient(rod, EX4)[0]
        assert jnp.max(jnp.abs(-jnp.sum(gX, 0) - F * rod.length)) < 1e-13
    rod = ring()
    scene = jaxrod.Scene(rod, EX4, jaxrod.Dry(2.0, 1.0), terms=(jaxrod.BodyForce(F),))
    U, _ = rates(scene, rod)
    assert jnp.max(jnp.abs(jnp.mean(U, 0) - F / 2.0)) < 1e-13


def test_total_gradient_equals_finite_differences_of_the_total_energy():
    """The gradient of a scene of two rods with a tether, a motor and a body force against central
    differences of `Scene.potential` in X and in rotations of the triads (δDⁱ = δΩ × Dⁱ, eq. 37).
    Step 1e-6: truncation O(h²) ~ 1e-12 against round-off ~1e-16·E/h ~ 1e-9 relative."""
    r1, r2 = ring(), open_rod()
    terms = (
        jaxrod.Tether((0,), r2.X[:1] + 0.1, 3.0, triads=(1,), rod=1, rod_at=r2, rotational_stiffness=2.0),
        jaxrod.Motor(2, 0.5, 4.0, rod=1, rod_at=r2),
        jaxrod.BodyForce([0.0, 0.3, -1.0]),
    )
    scene = jaxrod.Scene((r1, r2), (EX4, jaxrod.Moduli([0.5, 0.4, 0.3], 20.0)), jaxrod.Dry(), terms=terms)
    t = jnp.asarray(0.7)
    gX, tau = scene.gradient(scene.rod, t)
    h = 1e-6
    rng = np.random.default_rng(0)
    for j, rod in enumerate(scene.rods):
        for _ in range(4):
            p = int(rng.integers(rod.X.shape[0]))
            c = int(rng.integers(3))
            Xp = rod.X.at[p, c].add(h)
            Xm = rod.X.at[p, c].add(-h)
            Ep = scene.potential(
                tuple(jaxrod.Rod(Xp, r.D, r.ds, r.closed) if i == j else r for i, r in enumerate(scene.rods)),
                t,
            )
            Em = scene.potential(
                tuple(jaxrod.Rod(Xm, r.D, r.ds, r.closed) if i == j else r for i, r in enumerate(scene.rods)),
                t,
            )
            assert abs((Ep - Em) / (2 * h) - gX[j][p, c]) < 1e-6 * (1 + abs(gX[j][p, c]))
            q = int(rng.integers(rod.D.shape[0]))
            e = jnp.zeros((rod.D.shape[0], 3)).at[q, c].set(h)
            Dp, Dm = rotation(rod.D, e), rotation(rod.D, -e)
            Ep = scene.potential(
                tuple(jaxrod.Rod(r.X, Dp, r.ds, r.closed) if i == j else r for i, r in enumerate(scene.rods)),
                t,
            )
            Em = scene.potential(
                tuple(jaxrod.Rod(r.X, Dm, r.ds, r.closed) if i == j else r for i, r in enumerate(scene.rods)),
                t,
            )
            assert abs((Ep - Em) / (2 * h) - tau[j][q, c]) < 1e-6 * (1 + abs(tau[j][q, c]))


# --------------------------------------------------------------------------------------------------
# Several rods
# --------------------------------------------------------------------------------------------------


def test_a_scene_of_one_rod_and_no_terms_is_the_scene_it_was():
    """`Scene(rod, ...)` without terms computes what the elastic energy alone gives: the gradient is
    `energy_gradient` bit for bit, and the potential is `energy`."""
    rod = ring()
    scene = jaxrod.Scene(rod, EX4, stokes())
    gX, tau = scene.gradient(rod)
    g0 = jaxrod.energy_gradient(rod, EX4)
    assert jnp.array_equal(gX[0], g0[0]) and jnp.array_equal(tau[0], g0[1])
    assert scene.potential(rod) == jaxrod.energy(rod, EX4)


@pytest.mark.slow  # ~14 s on 2 cores (three compiled solves); make test budget
def test_dry_rods_move_independently():
    """In `Dry` every point feels only its own drag, so the rods of a scene without terms move exactly
    as each alone (the same arithmetic per rod)."""
    r1, r2 = ring(), open_rod()
    m2 = jaxrod.Moduli([0.5, 0.4, 0.3], 20.0)
    both = jaxrod.solve(jaxrod.Scene((r1, r2), (EX4, m2), jaxrod.Dry()), 0.002, 1e-4)
    one = jaxrod.solve(jaxrod.Scene(r1, EX4, jaxrod.Dry()), 0.002, 1e-4)
    two = jaxrod.solve(jaxrod.Scene(r2, m2, jaxrod.Dry()), 0.002, 1e-4)
    assert jnp.max(jnp.abs(both.X[0] - one.X)) < 1e-14  # round-off of O(L) coordinates
    assert jnp.max(jnp.abs(both.X[1] - two.X)) < 1e-14
    assert jnp.max(jnp.abs(both.energy - one.energy - two.energy)) < 1e-12 * float(one.energy[0])


# With couples (~19 s on 2 cores) in the slow set, for the make test budget; without them in the default.
@pytest.mark.parametrize("couples", [pytest.param(True, marks=pytest.mark.slow), False])
def test_several_rods_share_one_field_by_superposition(couples):
    """Stokes flow is linear in its forcing: the velocities of two rods in one field equal the sum of
    what each rod's own loads produce at both rods' points, to round-off (one spread of all the points,
    one solve, one interpolation)."""
    r1, r2 = ring(), open_rod()
    m2 = jaxrod.Moduli([0.5, 0.4, 0.3], 20.0)
    fl = stokes()
    both = jaxrod.Scene((r1, r2), (EX4, m2), fl, couples=couples)
    U, W = rates(both, both.rod)
    g, d = fl.grid, fl.delta
    rods = (r1, r2)
    gX = [jaxrod.energy_gradient(r1, EX4)[0], jaxrod.energy_gradient(r2, m2)[0]]
    tau = [jaxrod.energy_gradient(r1, EX4)[1], jaxrod.energy_gradient(r2, m2)[1]]
    from jaxrod.coupling.exchange import rod_velocities

    total = [jnp.zeros_like(r.X) for r in rods], [jnp.zeros((r.D.shape[0], 3)) for r in rods]
    for j in range(2):
        g_only = [x if i == j else jnp.zeros_like(x) for i, x in enumerate(gX)]
        t_only = [x if i == j else jnp.zeros_like(x) for i, x in enumerate(tau)]
        f, sX, sQ = forcing(g, d, rods, g_only, t_only, couples)
        u = jaxrod.stokes_solve(g, f, fl.mu)
        Uj, Wj = rod_velocities(g, d, u, rods, sX, sQ, t_only, jaxrod.scene.rotational_drag(fl))
        total = [a + b for a, b in zip(total[0], Uj)], [a + b for a, b in zip(total[1], Wj)]
    scale = max(float(jnp.max(jnp.abs(x))) for x in U)
    for a, b in zip(U, total[0]):
        assert jnp.max(jnp.abs(a - b)) < 1e-12 * scale
    for a, b in zip(W, total[1]):
        assert jnp.max(jnp.abs(a - b)) < 1e-12 * max(float(jnp.max(jnp.abs(x))) for x in W)


def test_power_balance_of_two_rods_with_terms():
    """The energy law of a Stokes scene of two rods with passive terms (a tether and a body force): the
    rate Σ ∂E/∂X·U + Σ τ·Ω of the total energy equals minus the viscous dissipation μΣ u·(−Δ_h u) h³ of
    the one field they drive (eqs. 96, 99), to round-off: the terms' loads go the same way as the
    elastic ones."""
    r1, r2 = ring(), open_rod()
    terms = (jaxrod.Tether((0, 3), r2.X[:2] + 0.2, 5.0, rod=1), jaxrod.BodyForce([0.0, 0.0, -0.5]))
    fl = stokes()
    scene = jaxrod.Scene((r1, r2), (EX4, EX4), fl, terms=terms)
    gX, tau = scene.gradient(scene.rod)
    U, W = rates(scene, scene.rod)
    f, *_ = forcing(fl.grid, fl.delta, scene.rods, gX, tau, True)
    u = jaxrod.stokes_solve(fl.grid, f, fl.mu)
    power = sum(jnp.sum(a * b) for a, b in zip(gX, U)) + sum(jnp.sum(a * b) for a, b in zip(tau, W))
    dissipation = fl.mu * jnp.sum(u * -laplacian(fl.grid, u)) * fl.grid.h**3
    assert power < 0
    assert abs(power + dissipation) <= 1e-11 * abs(power)  # identities of the discrete operators


def test_energy_never_rises_for_two_rods_with_passive_terms():
    """Stokes is dissipative and the passive terms (tether, body force) are potentials: the total energy
    of two rods falls at every saved frame (explicit steps at half the stable Δt, whose estimate
    includes the tether's spring)."""
    r1, r2 = ring(), open_rod()
    terms = (jaxrod.Tether((0,), r2.X[:1] + 0.2, 5.0, rod=1),)
    scene = jaxrod.Scene((r1, r2), (EX4, EX4), stokes(), terms=terms)
    dt = 0.5 * jaxrod.stable_dt(scene)
    tr = jaxrod.simulate(scene, 200 * dt, dt, save_every=20, progress=False)
    E = np.asarray(tr.energy)
    assert np.all(np.diff(E) <= 1e-13 * E[0])


def test_stable_dt_includes_the_springs_of_the_terms():
    """A stiff tether raises the rate of its point: in Dry the estimate is 2/(4b/(ζΔs²) + k/(ζΔs) + ...)
    (`effective_moduli`), and the measured limit (perturbation growth over 400 steps, the measure of
    scripts/validation/stability_limits.py) lies within 25 % above it when k dominates 4b/Δs (measured
    1.1–1.2×: the sum k + 4b/Δs is the worst case, the stiffest stretch mode is not all at the tethered
    point). Without the term's spring the estimate would be 3.8× too large (k = 4000 against 4b/Δs = 1440)."""
    rod = open_rod()
    k = 4000.0
    scene = jaxrod.Scene(rod, EX4, jaxrod.Dry(), terms=(jaxrod.Tether((7,), rod.X[7:8], k),))
    est = jaxrod.stable_dt(scene)
    free = jaxrod.stable_dt(jaxrod.Scene(rod, EX4, jaxrod.Dry()))
    assert free > 3.5 * est
    growth = lambda dt: jaxrod.timestep.perturbation_growth(scene, dt, steps=400)
    assert growth(0.97 * est) < 1e3
    assert growth(1.25 * est) > 1e3


@pytest.mark.slow  # ~15 s on 2 cores (three steppers); make test budget
def test_motor_time_follows_the_run():
    """The state's clock drives the motor: a rod held by a stiff motor in Dry turns its triad at the
    motor's rate, so after t = 2 the driven triad has turned by ωt about the axis (to the motor's lag,
    k_r sin φ_lag = resisting couple, small here), with every stepper."""
    rod = jaxrod.straight(8, 1.0)
    rod = jaxrod.Rod(rod.X + 1.0, rod.D, rod.ds, closed=False)
    omega = 0.8
    motor = jaxrod.Motor(0, omega, 1e3, rod_at=rod)
    tether = jaxrod.Tether((0, 1), rod_at=rod, stiffness=1e3)
    scene = jaxrod.Scene(
        rod, jaxrod.Moduli([1.0, 1.0, 1.0], 50.0), jaxrod.Dry(1.0, 1.0), terms=(motor, tether)
    )
    for stepper in (jaxrod.Midpoint(), jaxrod.RKC(), jaxrod.Adaptive(1e-7, 1e-7)):
        dt = 0.5 * jaxrod.stable_dt(scene) if isinstance(stepper, jaxrod.Midpoint) else 0.05
        steps = round(2.0 / dt)
        tr = jaxrod.solve(scene, steps * dt, dt, save_every=steps, stepper=stepper)
        D = np.asarray(tr.D[-1, 0])
        T = np.asarray(motor.target(jnp.asarray(steps * dt)))
        lag = np.arccos(np.clip((np.trace(D @ T.T) - 1) / 2, -1, 1))
        assert lag < 0.02, (stepper, lag)  # the resisting couple of 8 triads is ~1e-2 of k_r


@pytest.mark.slow  # ~14 s on 2 cores (a float32 and a float64 step, op by op); make test budget
def test_terms_follow_the_dtype_of_the_rods():
    """A float32 scene stays float32 with terms made from Python floats (the Scene casts them), and one
    step of it agrees with the float64 step to float32 round-off."""
    r64 = open_rod()
    r32 = jaxrod.Rod(
        r64.X.astype(jnp.float32), r64.D.astype(jnp.float32), r64.ds.astype(jnp.float32), closed=False
    )
    terms = lambda r: (
        jaxrod.Tether((0,), r.X[:1] + 0.1, 3.0),
        jaxrod.Motor(0, 0.7, 5.0, rod_at=r),
        jaxrod.BodyForce([0.0, 0.0, -1.0]),
    )
    s32 = jaxrod.Scene(r32, EX4, jaxrod.Dry(), terms=terms(r32))
    s64 = jaxrod.Scene(r64, EX4, jaxrod.Dry(), terms=terms(r64))
    assert all(x.dtype == jnp.float32 for x in jax.tree.leaves(s32.terms) if hasattr(x, "dtype"))
    st = lambda s: jaxrod.step(s, jaxrod.integrate.step.initial_state(s), 1e-4)
    a, b = st(s32), st(s64)
    assert a.rod.X.dtype == jnp.float32 and a.t.dtype == jnp.float32
    assert jnp.max(jnp.abs(a.rod.X - b.rod.X)) < 1e-5  # float32 round-off of O(5) coordinates
