"""The coupled step against an independent implementation (issue 16): `jaxrod.step` for Stokes
and Navier–Stokes scenes, with and without couple exchange, agrees to round-off with the NumPy
reference of `jaxrod/_reference/reference_ib.py`, which is written from the notes (loads of eqs. 84–89
by hand, the interaction of eqs. 93–98, the fluid of eqs. 99–101 with `numpy.fft`) and shares no code
with jaxrod.

The scene is a non-equilibrium twisted ring (twist 3, a mode-2 out-of-plane perturbation, every point
jittered and every triad turned at random), with distinct moduli in all six directions and an intrinsic
curvature and twist κ, so that every term of the loads and every index of the couple terms moves the
state; the grid is small (n = 16) to keep the test fast.

**Tolerance.** One step is a few thousand floating-point operations on O(1) quantities; the two
implementations differ in the order of their sums (automatic differentiation against the hand-written
eqs. 84–89, XLA's FFT against NumPy's, jaxrod's weights normalized to sum to one) by a few ulps per step,
≈ 1e-15 relative, and over 10 stable steps such differences add up at most linearly: ≤ 1e-14. The
bound 1e-12 (relative to max |X|, to |Dⁱ| = 1 and to max |u|) leaves a factor 100 above that, and a
change of scheme shows well above it: in the NS test, a backward-Euler half step of the fluid in place of
the Crank–Nicolson one changes X, D and u by 8e-11, 7e-10 and 1e-7 relative after these 10 steps, and
interpolating uⁿ⁺¹ instead of ½(uⁿ + uⁿ⁺¹) by 4e-5, 2e-4 and 6e-4 (measured with modified copies of the
reference). Each test also checks that the state moved by ≫ the tolerance (max |ΔX|, |ΔD| ≥ 1e-4).
"""

import jax
import numpy as np
import pytest

import jaxrod
import jaxrod._reference.reference_ib as ref
from jaxrod.integrate.step import State, step
from jaxrod.scene import ROTATIONAL_RADIUS, centered

L, N, M, STEPS = 10.0, 16, 48, 10
MU, RHO = 0.01, 1.0
A, B, KAPPA = [0.3, 0.35, 0.2], [50.0, 54.0, 58.0], [0.1, -0.2, 0.3]
MODULI = jaxrod.Moduli(A, B, KAPPA)
TOL = 1e-12  # relative; see the module docstring
MOVED = 1e-4  # the state must move by at least this much (1e8 × the tolerance)

_jstep = jax.jit(step)


def perturbed_ring():
    """A twisted ring (radius 2.5, 3 turns, mode-2 perturbation 0.3) centred in the box, its points
    jittered by 0.05 Δs and its triads turned by random angles of ~0.05 rad (exact rotations)."""
    base = centered(jaxrod.ring(M, 2.5, 3, perturbation=(2, 0.3)), L)
    rng = np.random.default_rng(16)
    X = np.asarray(base.X) + 0.05 * float(base.ds) * rng.standard_normal((M, 3))
    D = ref.rotate(np.asarray(base.D), 0.05 * rng.standard_normal((M, 3)))
    return jaxrod.Rod(X, D, base.ds)


def rotational_radius(cells):
    """a_r = (a_r/c from jaxrod's measured table) × c: an input of the reference (its formula, the
    local drag −τ/(8πμa_r³), is written independently)."""
    return ROTATIONAL_RADIUS["peskin4"][cells - 1] * cells * (L / N)


def divergence_free_flow(amplitude=0.5):
    """A smooth, discretely divergence-free velocity of max speed `amplitude`: the reference's Stokes
    solve of a random smooth force (the lowest Fourier modes)."""
    grid = ref.PeriodicGrid(N, L)
    rng = np.random.default_rng(1)
    fh = np.zeros((3, N, N, N // 2 + 1), complex)
    for i, j, k in np.ndindex(3, 3, 3):
        fh[:, i - 1, j - 1, k] = rng.standard_normal(3) + 1j * rng.standard_normal(3)
    u = grid.stokes(np.fft.irfftn(fh, s=(N, N, N), axes=(1, 2, 3)), 1.0)
    return amplitude * u / np.abs(u).max()


def run_jaxrod(scene, dt):
    state = State(scene.rod, scene.u)
    for _ in range(STEPS):
        state = _jstep(scene, state, dt)
    return state


def rel(a, b):
    """max |a − b| relative to max |b|."""
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


@pytest.mark.parametrize("couples, cells", [(True, 1), (False, 1), (True, 2), (False, 2)])
def test_stokes_step_matches_numpy_reference(couples, cells):
    """10 steps of the explicit midpoint rule with rotations (`Stokes`, Δt = 0.002): X and D agree with
    the NumPy reference to 1e-12 relative (measured ≤ 4e-15), for a delta of width c = h and 2h, with
    couple exchange (eqs. 95, 98; the reference in both of its forms, ∇_h on the delta and the curl on
    the grid as the equations are written) and without it (the local rotational drag −τ/(8πμa_r³))."""
    rod = perturbed_ring()
    grid = jaxrod.Grid(N, L)
    fluid = jaxrod.Stokes(grid, MU, jaxrod.Delta(cells * grid.h))
    dt = 0.002
    out = run_jaxrod(jaxrod.Scene(rod, MODULI, fluid, couples=couples), dt)
    jX, jD = np.asarray(out.rod.X), np.asarray(out.rod.D)
    X0, D0 = np.asarray(rod.X), np.asarray(rod.D)
    forms = ["gradient", "curl"] if couples else ["gradient"]
    for form in forms:
        reference = ref.StokesIB(
            N,
            L,
            MU,
            A,
            B,
            KAPPA,
            float(rod.ds),
            cells,
            couples=couples,
            rotational_radius=rotational_radius(cells),
            couple_form=form,
        )
        X, D = reference.run(X0, D0, dt, STEPS)
        dX, dD = rel(X, jX), float(np.abs(D - jD).max())
        print(f"Stokes couples={couples} c={cells}h {form}: X {dX:.2e}, D {dD:.2e}")
        assert dX <= TOL and dD <= TOL, (form, dX, dD)
    assert np.abs(jX - X0).max() >= MOVED and np.abs(jD - D0).max() >= MOVED


# (couples=False, advect=False) adds no code path that the three cases leave out
@pytest.mark.parametrize("couples, advect", [(True, True), (False, True), (True, False)])
def test_navier_stokes_step_matches_numpy_reference(couples, advect):
    """10 steps of the Lai–Peskin variant of `jaxrod.step` (`NavierStokes`, ρ = 1, μ = 0.01, Δt = 0.01)
    from a smooth flow of speed 0.5: X, D and u agree with the NumPy reference (its own Crank–Nicolson
    fluid step with skew-symmetric advection, eqs. 99–101) to 1e-12 relative (measured ≤ 3e-15), with
    and without couples and advection. The flag under test matters: the reference run with the other
    `advect` differs from jaxrod's by ≥ 1e-6 in X or u (advection of the initial flow)."""
    rod = perturbed_ring()
    u0 = divergence_free_flow()
    fluid = jaxrod.NavierStokes(jaxrod.Grid(N, L), RHO, MU, advect=advect)
    dt = 0.01
    out = run_jaxrod(jaxrod.Scene(rod, MODULI, fluid, couples=couples, u=u0), dt)
    jX, jD, ju = np.asarray(out.rod.X), np.asarray(out.rod.D), np.asarray(out.u)
    X0, D0 = np.asarray(rod.X), np.asarray(rod.D)

    def reference(advect):
        return ref.NavierStokesIB(
            N,
            L,
            RHO,
            MU,
            A,
            B,
            KAPPA,
            float(rod.ds),
            advect=advect,
            couples=couples,
            rotational_radius=rotational_radius(1),
        )

    X, D, u = reference(advect).run(X0, D0, u0, dt, STEPS)
    dX, dD, du = rel(X, jX), float(np.abs(D - jD).max()), rel(u, ju)
    print(f"NS couples={couples} advect={advect}: X {dX:.2e}, D {dD:.2e}, u {du:.2e}")
    assert dX <= TOL and dD <= TOL and du <= TOL, (dX, dD, du)
    assert np.abs(jX - X0).max() >= MOVED and np.abs(jD - D0).max() >= MOVED
    assert np.abs(ju - u0).max() >= MOVED
    Xo, _, uo = reference(not advect).run(X0, D0, u0, dt, STEPS)
    print(f"  the reference with advect={not advect}: X {rel(Xo, jX):.1e}, u {rel(uo, ju):.1e}")
    assert max(rel(Xo, jX), rel(uo, ju)) >= 1e-6
