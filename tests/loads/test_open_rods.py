"""Open rods stepped in fluid (issue 16): a straight rod with intrinsic curvature and twist
κ = (0.5, 0, 0.2) (eq. 70 with κ) relaxes in Stokes and in Navier–Stokes flow, with free ends.

The rod is `jaxrod.straight(20, 4)` centred in the box L = 10, n = 16 (it stays ≥ 4h away from the
box faces, so its periodic images hardly interact). Checked along the run:

- **the coupled step for an open rod** agrees with the NumPy reference of `jaxrod/_reference/reference_ib.py`
  (its own end terms: F = 0 beyond the end triads and N = 0 at the end half-links, eqs. 46, 56) over
  the first 10 steps, to 1e-12 relative (the round-off argument of `tests/integrate/test_reference_ib.py`);
- **energy**: the elastic energy E (Stokes) or E + ½ρΣ|u|²h³ (Navier–Stokes) never rises, at any step,
  by more than round-off (1e-13 E₀: the energies are sums of ~10³ positive terms, so their round-off is
  ~1e-14 E₀), and it falls substantially (measured: E to 5% of E₀ in Stokes; E + K to 15% in NS);
- **free ends** (eqs. 46, 56): the loads of a free rod have no resultant. The total force on the rod
  Σⱼ ∂E/∂Xⱼ = Σⱼ (F_{j−1} − F_j) telescopes to the internal forces beyond the two ends, and the total
  torque about the origin Σₖ τₖ + Σⱼ Xⱼ × ∂E/∂Xⱼ to the internal forces and moments there (the interior
  terms F × e + e × F cancel), so both vanish exactly when F and N vanish at the free ends. Both are
  ≤ 1e-12 of the sum of the magnitudes of their terms at every tenth step; in NS their counterpart in
  the fluid is conserved: the fluid momentum Σ_x u h³ stays zero (the force density has the rod's net
  force as its integral, as Σ_x δ_c h³ = 1 and the couple term is a curl); and at the start and the end
  the loads at every point, the end points and end triads included, equal the hand-written eqs. (84)–(85)
  of `jaxrod/_reference/hand_loads.py`, which pad F and N with zeros beyond the ends.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
import jaxrod._reference.reference_ib as ref
from jaxrod._reference.hand_loads import hand_rod_loads
from jaxrod.integrate.step import State, elastic_energy, fluid_energy, step
from jaxrod.scene import centered

L, N, TRIADS, LENGTH = 10.0, 16, 20, 4.0
A, B, KAPPA = [1.0, 1.1, 0.7], [54.0, 59.4, 64.8], [0.5, 0.0, 0.2]
MODULI = jaxrod.Moduli(A, B, KAPPA)
MU = 0.01
RHO = 0.1  # ν = 0.1: the flow the relaxing rod sets up decays within the run (ρ = 1 takes ~10× longer)
# (Δt, steps): T = 3 in Stokes, 5 in NS, with Δt at half of a step size that was also stable here (the
# explicit step's limit is set by the stretch stiffness b)
RUNS = {"stokes": (0.004, 750), "ns": (0.01, 500)}
CHUNK = 10  # steps per jitted call; the loads are checked at the end of each chunk

energy_gradient = jax.jit(jaxrod.energy_gradient)
hand_loads = jax.jit(hand_rod_loads)


def scene(kind):
    rod = centered(jaxrod.straight(TRIADS, LENGTH), L)
    grid = jaxrod.Grid(N, L)
    fluid = jaxrod.Stokes(grid, MU) if kind == "stokes" else jaxrod.NavierStokes(grid, RHO, MU)
    return jaxrod.Scene(rod, MODULI, fluid)


@eqx.filter_jit
def chunk(sc, state, dt):
    """`CHUNK` steps; per step the elastic and kinetic energies and the fluid momentum Σ_x u h³."""

    def body(s, _):
        s = step(sc, s, dt)
        mom = jnp.zeros(3) if s.u is None else jnp.sum(s.u, axis=(1, 2, 3)) * sc.fluid.grid.h**3
        return s, (elastic_energy(sc, s), fluid_energy(sc, s), mom)

    return jax.lax.scan(body, state, None, length=CHUNK)


def balance(rod):
    """(|Σ ∂E/∂X| / Σ|∂E/∂X|, |Σ τ + Σ X × ∂E/∂X| / (Σ|τ| + Σ|X||∂E/∂X|)): the net force and torque
    about the origin, each relative to the sum of the magnitudes of its terms."""
    gX, tau = (np.asarray(v) for v in energy_gradient(rod, MODULI))
    X = np.asarray(rod.X)
    force = np.abs(gX.sum(0)).max() / np.abs(gX).sum()
    torque = np.abs(tau.sum(0) + np.cross(X, gX).sum(0)).max()
    return force, torque / (
        np.abs(tau).sum() + (np.linalg.norm(X, axis=1) * np.linalg.norm(gX, axis=1)).sum()
    )


@pytest.mark.parametrize("kind", ["stokes", "ns"])
def test_bent_open_rod_relaxes_with_free_ends(kind):
    """The straight rod with intrinsic κ relaxes for T = 3 (Stokes) or 5 (NS); see the module docstring
    for what is checked and why each bound holds. (One test per fluid, not a shared fixture: under
    pytest-xdist a module-scoped fixture would be rebuilt on each worker.)"""
    sc = scene(kind)
    dt, steps = RUNS[kind]
    rod0 = sc.rod
    state = State(rod0, sc.u)
    E, K, P, worst, span = [], [], [], np.zeros(2), [L, 0.0]
    for c in range(steps // CHUNK):
        state, (e, k, p) = chunk(sc, state, dt)
        E.append(np.asarray(e)), K.append(np.asarray(k)), P.append(np.asarray(p))
        worst = np.maximum(worst, balance(state.rod))
        X = np.asarray(state.rod.X)
        span = [min(span[0], X.min()), max(span[1], X.max())]
        if c == 0:
            first = state

    # 1. The first CHUNK = 10 steps against the NumPy reference (open layout, its own end terms):
    #    1e-12 relative (measured ≤ 6e-16), and the rod moved by ≫ that.
    X0, D0 = np.asarray(rod0.X), np.asarray(rod0.D)
    if kind == "stokes":
        X, D = ref.StokesIB(N, L, MU, A, B, KAPPA, float(rod0.ds), closed=False).run(X0, D0, dt, CHUNK)
    else:
        reference = ref.NavierStokesIB(N, L, RHO, MU, A, B, KAPPA, float(rod0.ds), closed=False)
        X, D, u = reference.run(X0, D0, np.zeros((3, N, N, N)), dt, CHUNK)
        ju = np.asarray(first.u)
        assert np.abs(u - ju).max() <= 1e-12 * np.abs(ju).max()
    jX, jD = np.asarray(first.rod.X), np.asarray(first.rod.D)
    dX, dD = np.abs(X - jX).max() / np.abs(jX).max(), np.abs(D - jD).max()
    print(f"{kind} open rod, {CHUNK} steps against the reference: X {dX:.1e}, D {dD:.1e}")
    assert dX <= 1e-12 and dD <= 1e-12
    assert np.abs(jX - X0).max() >= 1e-4 and np.abs(jD - D0).max() >= 1e-4

    # 2. Energy: never rises above round-off (1e-13 E₀), falls substantially, and the rod stayed
    #    inside the box at every chunk end.
    E0 = float(elastic_energy(sc, State(rod0, sc.u)))
    total = np.concatenate([[E0], np.concatenate(E) + np.concatenate(K)])
    rise = np.diff(total).max() / E0
    print(
        f"{kind}: E+K from {E0:.4f} to {total[-1]:.4f} ({total[-1] / E0:.3f}), largest change {rise:.1e} E0"
    )
    assert np.all(np.isfinite(total))
    assert rise <= 1e-13
    assert total[-1] <= 0.25 * E0  # measured 0.05 (Stokes), 0.15 (NS)
    h = L / N
    assert span[0] >= 4 * h and span[1] <= L - 4 * h

    # 3. No net force or torque on the free rod (eqs. 46, 56), at every chunk end: M + 1 = 21 terms,
    #    each with the round-off of a few ε of its size, ≤ 1e-14 of their sum; 1e-12 leaves ×100
    #    (measured ≤ 4e-17).
    print(f"{kind}: worst net force {worst[0]:.1e}, net torque {worst[1]:.1e} (relative)")
    assert worst[0] <= 1e-12 and worst[1] <= 1e-12
    if kind == "ns":
        # The fluid momentum: each step adds the round-off of a sum over 3·16³ terms of size
        # ≤ max|u| h³, at worst ε L³ max|u|; over 500 steps ≤ 3e-11, inside 1e-12 L³ max|u| = 2.6e-10
        # (measured 2e-15). A missing end load would add Δt|F|/ρ ~ 1e-2 per step.
        P = np.abs(np.concatenate(P)).max()
        umax = float(jnp.max(jnp.abs(state.u)))
        print(f"ns: max |Σ u h³| {P:.1e} (L³ max|u| = {L**3 * umax:.1e})")
        assert P <= 1e-12 * L**3 * umax

    # 4. The loads at every point, end points and end triads included, equal the hand-written
    #    eqs. (84)–(85) with F, N padded by zeros beyond the ends, at the start and at the end: the same
    #    O(10) flops per entry on O(1) loads, round-off ~1e-15 of their size; 1e-12 leaves ×1000
    #    (measured ≤ 2e-16). At the start only the two end triads carry a load (τ = ∓N of the uniformly
    #    bent end links): that tests the end terms alone.
    for rod in (rod0, state.rod):
        gX, tau = (np.asarray(v) for v in energy_gradient(rod, MODULI))
        f, n = (np.asarray(v) * float(rod.ds) for v in hand_loads(rod, MODULI))
        scale = max(np.abs(f).max(), np.abs(n).max())
        assert np.abs(gX - f).max() <= 1e-12 * scale and np.abs(tau - n).max() <= 1e-12 * scale
