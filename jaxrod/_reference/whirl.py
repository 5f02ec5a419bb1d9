"""The twirling–whirling study (`scripts/validation/validate_whirl.py`, whose docstring states the
model), shared with `tests/validation/test_whirl.py`: the reference threshold of the linearized twirling
rod (Chebyshev collocation, SciPy; and second-order finite differences of the same operator, its
independent check), the motor-driven rod in `Dry`, and its growth rate.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import time

import jax.numpy as jnp
import numpy as np
import scipy.linalg
from scipy.optimize import brentq

import jaxrod

# The simulated rod, in units L = A = ζ = 1 (time in bending times ζL⁴/A).
L, A, A3 = 1.0, 1.0, 1.0
ZETA, EPS = 1.0, 0.02  # ζ_r = ε ζ L²: thin-rod values are ε ~ 10⁻³; 0.02 keeps ω_c = Γ_c/ε moderate
SETTINGS = dict(n=32, b=800.0, kr=500.0, k=1e4, dt=1e-3, t1=0.6, fit_from=0.25, delta=1e-3)
OFFSET = np.array([2.0, 2.0, 0.0])  # the base point (any: Dry has no box)


# --------------------------------------------------------------------------------------------------
# The reference: linear stability of the twirling state (NumPy).


def _cheb(N):
    """Chebyshev differentiation matrix and points on [−1, 1] (Trefethen, Spectral Methods in MATLAB)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    dX = x[:, None] - x[None, :]
    D = np.outer(c, 1 / c) / (dX + np.eye(N + 1))
    return D - np.diag(D.sum(1)), x


def eigenvalues(Gamma, eps=0.0, N=48):
    """The eigenvalues λ (units A/(ζL⁴)) of the linearized twirling rod at Γ = ζ_r ω L²/A, ε = ζ_r/(ζL²),
    sorted by decreasing real part (module docstring; finite ones only)."""
    D, x = _cheb(N)
    s = (1 - x) / 2  # s = 0 (the clamp) at x = 1, s = 1 (the free end) at x = −1
    D1 = -2 * D
    D2 = D1 @ D1
    D3, D4 = D2 @ D1, D2 @ D2
    eye = np.eye(N + 1)
    Lop = (-D4 + 1j * Gamma * (D1 @ np.diag(1 - s) @ D2)).astype(complex)
    Bop = (eye - eps * D2).astype(complex)
    i0, i1 = 0, N  # rows replaced by the boundary conditions: 0, 1 at the clamp, N, N − 1 at the free end
    for row, op, bop in (
        (i0, eye[i0], 0.0),  # u(0) = 0
        (i0 + 1, D1[i0], 0.0),  # u'(0) = 0
        (i1, D2[i1], 0.0),  # u''(L) = 0
        (i1 - 1, D3[i1], eps * D1[i1]),  # u'''(L) = ε λ u'(L)
    ):
        Lop[row], Bop[row] = op, bop
    lam = scipy.linalg.eig(Lop, Bop, right=False)
    lam = lam[np.isfinite(lam) & (np.abs(lam) < 1e8)]
    return lam[np.argsort(-lam.real)]


def reference_threshold(eps=0.0, N=48):
    """`(Γ_c, |Im λ| at Γ_c)`: the Hopf threshold of the linearized twirling rod and the precession rate
    of the critical mode (units A/(ζL⁴))."""
    Gc = brentq(lambda G: eigenvalues(G, eps, N)[0].real, 6.0, 11.0, xtol=1e-7)
    return Gc, abs(eigenvalues(Gc, eps, N)[0].imag)


def fd_eigenvalues(Gamma, eps=0.0, M=100):
    """The eigenvalues of the same linearized rod as `eigenvalues`, by second-order finite differences
    on M intervals: an independent check of the Chebyshev solve (its Γ_c converges as h² = 1/M²).

    With uₖ = ∂ₛᵏu, the equation λ(u − εu₂) = −u₄ + iΓ(−u₂ + (1 − s)u₃) (`eigenvalues`' operator
    ∂ₛ[(1 − s)u₂], expanded) is imposed at the nodes s_j = jh, h = L/M, j = 1 … M, with the centred
    stencils of u₂, u₃, u₄. The ghost nodes follow from the boundary conditions by centred differences:
    u₀ = 0 and u₋₁ = u₁ at the clamp; u_{M+1} = 2u_M − u_{M−1} (u₂ = 0) and
    u_{M+2} = 2u_{M+1} − 2u_{M−1} + u_{M−2} + ελh²(u_{M+1} − u_{M−1}) (u₃ = ελu₁) at the free end. The
    λ-part of u_{M+2} enters only u₄ at j = M (the u₃ term has the factor 1 − s = 0 there), so it moves
    to the right-hand side: a regular pencil `A u = λ B u` in the M unknowns u₁ … u_M."""
    h = L / M
    # E: the unknowns u_1..u_M -> the nodes j = -1..M+2 (row j + 1); lam_ghost: the λ-part of u_{M+2}.
    E = np.zeros((M + 4, M))
    E[2:-2] = np.eye(M)
    E[0] = E[2]
    E[M + 2] = 2 * E[M + 1] - E[M]
    E[M + 3] = 2 * E[M + 2] - 2 * E[M] + E[M - 1]
    lam_ghost = eps * h**2 * (E[M + 2] - E[M])
    j = np.arange(1, M + 1)

    def at(k):  # the rows u_{j+k} of every equation j
        return E[j + 1 + k]

    d2 = (at(1) - 2 * at(0) + at(-1)) / h**2
    d3 = (at(2) - 2 * at(1) + 2 * at(-1) - at(-2)) / (2 * h**3)
    d4 = (at(2) - 4 * at(1) + 6 * at(0) - 4 * at(-1) + at(-2)) / h**4
    Aop = -d4 + 1j * Gamma * (-d2 + (1 - j * h)[:, None] * d3)
    Bop = (at(0) - eps * d2).astype(complex)
    Bop[-1] += lam_ghost / h**4  # −u₄ at j = M holds −ελ(u_{M+1} − u_{M−1})/h²
    lam = scipy.linalg.eigvals(Aop, Bop)
    return lam[np.argsort(-lam.real)]


def fd_threshold(eps=0.0, M=100):
    """Γ_c of `fd_eigenvalues` on M intervals (the Hopf threshold, as in `reference_threshold`)."""
    return brentq(lambda G: fd_eigenvalues(G, eps, M)[0].real, 6.0, 11.0, xtol=1e-10)


# --------------------------------------------------------------------------------------------------
# The simulation (jaxrod, Dry).


def whirl_scene(Gamma, *, n, b, kr, k, delta, eps=EPS, fluid=None):
    """The motor-driven rod at Γ: `(scene, ω)`. Its tip is displaced by δL in x along u = δ (s/L)²
    (the triads are left along z: the shear this leaves relaxes at rate ~4b/(ζΔs²), in the start-up)."""
    rod = jaxrod.straight(n, L)
    s = np.asarray(rod.X[:, 2])
    X = np.asarray(rod.X) + OFFSET
    X[:, 0] += delta * L * (s / L) ** 2
    rod = jaxrod.Rod(jnp.asarray(X), rod.D, rod.ds, closed=False)
    omega = Gamma * A / (eps * ZETA * L**2)
    motor = jaxrod.Motor(0, omega, kr, rod_at=rod)
    tether = jaxrod.Tether((0,), jnp.asarray(X[:1]), k)
    fluid = jaxrod.Dry(ZETA, eps * ZETA * L**2) if fluid is None else fluid
    return jaxrod.Scene(rod, jaxrod.Moduli([A, A, A3], b), fluid, terms=(motor, tether)), omega


def tip_signal(tr):
    """u_tip(t) = x + iy of the free end relative to the axis."""
    X = np.asarray(tr.X)
    return (X[:, -1, 0] - OFFSET[0]) + 1j * (X[:, -1, 1] - OFFSET[1])


def growth(t, u, fit_from):
    """`(Re λ, |Im λ|)`: least-squares slopes of log|u| and of the unwrapped phase of u, t ≥ fit_from."""
    sel = t >= fit_from
    rate = np.polyfit(t[sel], np.log(np.abs(u[sel])), 1)[0]
    freq = np.polyfit(t[sel], np.unwrap(np.angle(u[sel])), 1)[0]
    return float(rate), float(abs(freq))


def run(Gamma, **over):
    """Simulate at Γ with `SETTINGS` (overridden by `over`): a dict of the growth rate, the precession rate,
    the motor's lag and the wall time."""
    cfg = {**SETTINGS, **over}
    scene, omega = whirl_scene(Gamma, n=cfg["n"], b=cfg["b"], kr=cfg["kr"], k=cfg["k"], delta=cfg["delta"])
    steps = round(cfg["t1"] / cfg["dt"])
    t0 = time.perf_counter()
    tr = jaxrod.simulate(
        scene, steps * cfg["dt"], cfg["dt"], save_every=10, progress=False, stepper=jaxrod.RKC(max_stages=600)
    )
    wall = time.perf_counter() - t0
    t, u = np.asarray(tr.t), tip_signal(tr)
    rate, freq = growth(t, u, cfg["fit_from"])
    return dict(
        Gamma=Gamma, omega=omega, rate=rate, precession=freq, tip_final=float(abs(u[-1])), seconds=wall
    )


def zero_crossing(G, r):
    """Γ where the growth rate crosses zero: linear interpolation between the bracketing sweep points."""
    G, r = np.asarray(G), np.asarray(r)
    j = int(np.nonzero((r[:-1] < 0) & (r[1:] >= 0))[0][0])
    return float(G[j] - r[j] * (G[j + 1] - G[j]) / (r[j + 1] - r[j]))
