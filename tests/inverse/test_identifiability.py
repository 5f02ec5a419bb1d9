"""The scaling degeneracy of quasi-static scenes (issue: identifiability).

`Dry`: U = −(∂E/∂X)/(ζΔs), Ω = −τ/(ζ_r Δs); `Stokes`: u solves −μΔu + ∇p = f with f linear in the loads
(and, with `couples=False`, Ω = −τ/(8πμa_r³)). E is linear in the moduli a, b, so scaling every a_i, b_i
and the mobility parameters (ζ and ζ_r, or μ) by one λ leaves the rates, the trajectory and the fit loss
unchanged. In `NavierStokes` the inertia ρ(∂u/∂t + u·∇u) breaks it unless ρ is scaled too.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.scene import centered

LAM = 1.7
EPS = float(jnp.finfo(jnp.float64).eps)


def _loss(base, t1, dt, every):
    """The fit's loss J (mean squared centerline misfit over ℓ²) as a function of log-parameters, against
    an "observation" that is the initial rod at rest (any data will do: the invariance is the
    trajectory's)."""
    T = round(t1 / dt) // every + 1
    Xo = jnp.broadcast_to(base.rod.X, (T,) + base.rod.X.shape)
    scale = jnp.mean(jnp.sum((Xo - Xo.mean(1, keepdims=True)) ** 2, -1))

    def J(theta):
        sc = base
        for n, v in theta.items():
            sc = jaxrod.set_parameter(sc, n, jnp.exp(v))
        tr = jaxrod.solve(sc, t1, dt, save_every=every, throw=False)
        return jnp.mean(jnp.sum((tr.X - Xo) ** 2, -1)) / scale

    return J, {"t": dt * every * np.arange(T), "X": np.asarray(Xo)}


def _check_invariant(base, names, t1, dt, every):
    J, data = _loss(base, t1, dt, every)
    theta = {n: jnp.log(jnp.asarray(jaxrod.get_parameter(base, n))) for n in names}
    # Forward mode (P ≤ 8 tangents) compiles faster here than reverse mode.
    value_and_grad = eqx.filter_jit(lambda th: (J(th), jax.jacfwd(J)(th)))
    J1, g = value_and_grad(theta)
    Jl, _ = value_and_grad({n: v + np.log(LAM) for n, v in theta.items()})
    g = np.concatenate([np.ravel(g[n]) for n in names])
    n_steps = round(t1 / dt)
    X = np.asarray(base.rod.X)
    ell = np.sqrt(float(np.mean(np.sum((X - X.mean(0)) ** 2, -1))))
    # Round-off bound. Each step perturbs X by a few ε·|X| (the update X + Δt·U and the rates' own
    # relative error); over n steps δX ≤ 10·n·ε·max|X| with a margin of 10. J = ⟨|ΔX|²⟩/ℓ², so
    # |J(λ) − J(1)| ≤ 2√J·δX/ℓ. The derivative along v = (1, …, 1) is Σ g_i, zero in exact arithmetic; each
    # g_i carries a relative error ≤ 10·n·ε, so |Σ g_i| ≤ 10·n·ε·Σ|g_i| ≤ 10·n·ε·√P·|∇J|.
    dX = 10 * n_steps * EPS * np.max(np.abs(X))
    bound_J = 2 * np.sqrt(float(J1)) * dX / ell
    bound_g = 10 * n_steps * EPS * np.sqrt(g.size)
    print(
        f"{names}: J = {float(J1):.3e}, J(λ) − J = {float(Jl) - float(J1):.2e} (bound {bound_J:.1e}), "
        f"Σg/|g| = {g.sum() / np.linalg.norm(g):.2e} (bound {bound_g:.1e})"
    )
    assert float(J1) > 1e-10  # the rod moves: J is not trivially constant
    assert abs(float(Jl) - float(J1)) <= bound_J
    assert abs(g.sum()) <= bound_g * np.linalg.norm(g)
    assert np.min(np.abs(g)) > 0  # every parameter matters on its own
    return J1, data


RING = jaxrod.ring(16, 1.0, 2, perturbation=[(2, 0.15), (3, 0.1)])
SMALL = centered(jaxrod.ring(12, 1.0, 2, perturbation=[(2, 0.15)]), 4.0)
GRID = jaxrod.Grid(8, 4.0)
MODULI = jaxrod.Moduli([0.3, 0.3, 0.2], 10.0)


def test_dry_loss_is_invariant_under_the_common_scaling():
    base = jaxrod.Scene(RING, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Dry(0.7, 1.3))
    J1, data = _check_invariant(base, ("a", "b", "drag", "rotational_drag"), 0.1, 1e-3, 10)
    # The hand-written J is the fit's loss (same formula): round-off, 1e-12.
    res = jaxrod.fit(base, data, "a1", steps=0, dt=1e-3, uncertainty=False)
    assert float(res.loss[0]) == pytest.approx(float(J1), rel=1e-12)


@pytest.mark.slow  # ~17 s on 2 cores (a Stokes solve and its gradient compiled); the Dry case is quick
def test_stokes_loss_is_invariant_under_the_common_scaling():
    base = jaxrod.Scene(SMALL, MODULI, jaxrod.Stokes(GRID, 0.8))
    _check_invariant(base, ("a", "b", "mu"), 0.16, 0.02, 2)


def test_navier_stokes_loss_changes_unless_rho_is_scaled_too():
    base = jaxrod.Scene(SMALL, MODULI, jaxrod.NavierStokes(GRID, 1.0, 0.8))
    J, _ = _loss(base, 0.12, 0.02, 2)
    names = ("a", "b", "mu", "rho")
    theta = {n: jnp.log(jnp.asarray(jaxrod.get_parameter(base, n))) for n in names}
    f = eqx.filter_jit(J)
    J1 = float(f(theta))
    J_rho_fixed = float(f({n: v + (np.log(LAM) if n != "rho" else 0.0) for n, v in theta.items()}))
    J_all = float(f({n: v + np.log(LAM) for n, v in theta.items()}))
    print(f"NS: J = {J1:.4e}, a, b, μ scaled: {J_rho_fixed:.4e}, ρ too: {J_all:.4e}")
    # With ρ fixed, stiffer moduli and a thicker fluid give the same Stokes rates but a 1.7× shorter
    # inertial time ρh²/μ relative to the elastic one: J changes at order one (measured: ×2.1).
    assert abs(J_rho_fixed - J1) > 0.5 * J1
    # With ρ scaled too, ρ(∂u/∂t + u·∇u) = μΔu − ∇p + f scales as a whole: invariant to round-off (the
    # bound of _check_invariant with n = 6 steps: 2√J·10·n·ε·max|X|/ℓ).
    X = np.asarray(SMALL.X)
    ell = np.sqrt(np.mean(np.sum((X - X.mean(0)) ** 2, -1)))
    assert abs(J_all - J1) <= 2 * np.sqrt(J1) * 10 * 6 * EPS * np.max(np.abs(X)) / ell


# ------------------------------------------------------------------------------------------------------
# fit refuses the degenerate parameter sets

DRY = jaxrod.Scene(RING, MODULI, jaxrod.Dry(0.7, 1.3))
STOKES = jaxrod.Scene(SMALL, MODULI, jaxrod.Stokes(GRID, 0.8))
NS = jaxrod.Scene(SMALL, MODULI, jaxrod.NavierStokes(GRID, 1.0, 0.8))

DEGENERATE = [
    (DRY, ("a", "b", "drag", "rotational_drag")),
    (DRY, ("a12", "a3", "b", "rotational_drag", "drag")),
    (DRY, ("a1", "a2", "a3", "b12", "b3", "drag", "rotational_drag", "kappa3")),
    (STOKES, ("a", "b", "mu")),
    (STOKES, ("mu", "b1", "b2", "b3", "a", "kappa")),
    (NS, ("a", "b", "mu", "rho")),
]
FINE = [
    (DRY, ("a", "b", "drag")),  # ζ_r fixed
    (DRY, ("a12", "b", "drag", "rotational_drag")),  # a3 fixed
    (STOKES, ("a12", "a3", "mu")),  # b fixed: the brief's example (a and a3 together overlap, refused)
    (STOKES, ("a", "b")),  # μ fixed
    (STOKES, ("a12", "a3", "b12", "mu")),  # b3 fixed
    (NS, ("a", "b", "mu")),  # ρ fixed: NS is not degenerate then (above)
]


@pytest.mark.parametrize("scene, params", DEGENERATE, ids=[" ".join(p) for _, p in DEGENERATE])
def test_fit_refuses_the_whole_degenerate_direction(scene, params):
    with pytest.raises(ValueError, match=r"cannot all be fitted together.*same factor λ.*fix one of them"):
        jaxrod.fit(scene, {"t": [0.0, 0.1], "X": np.zeros((2,) + scene.rod.X.shape)}, params, dt=0.1)


@pytest.mark.parametrize("scene, params", FINE, ids=[" ".join(p) for _, p in FINE])
def test_fit_accepts_a_parameter_set_with_one_fixed(scene, params):
    # The identifiability check comes before the observed data are read: data with a negative time then
    # raise their own error, which shows that the parameter set passed (without running a simulation).
    with pytest.raises(ValueError, match=r"times must be ≥ 0"):
        jaxrod.fit(scene, {"t": [-0.1, 0.1], "X": np.zeros((2,) + scene.rod.X.shape)}, params, dt=0.1)
