"""An independent NumPy implementation of the coupled immersed-boundary step of `jaxrod.step`, for
Stokes and Navier–Stokes scenes (issue 16: the suite checks the coupled step against it).

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it. Nothing
here comes from jaxrod: the reference is written from Lim, Ferent, Wang & Peskin (SIAM J. Sci. Comput.
31(1), 2008; docs/model.md) and from the schemes documented in `jaxrod.step` and
`jaxrod.fluid.navier_stokes`, in float64 NumPy (`numpy.fft` for the fluid), vectorized over points.

- **Rod loads** (eqs. 84–89), written analytically where jaxrod differentiates the energy of eq. (70)
  automatically: F (eq. 86) at the triads, N (eqs. 87–89, with intrinsic curvature κ) on the links,
  ∂E/∂X = Δs f^B = F(s) − F(s + Δs) (eq. 84) at the centerline points and the torque
  τ = Δs n^B = N(s − Δs/2) − N(s + Δs/2) + F(s) × e(s) (eq. 85, e the edge of the triad): the loads that
  hold the rod, whose negatives go to the fluid. Closed rods are periodic; for an open rod F and N are
  zero beyond the ends (eqs. 46, 56).
- **Delta**: Peskin's 4-point kernel, δ_c(x) = c⁻³ φ(x/c)φ(y/c)φ(z/c) with c/h an integer.
- **Interaction** (eqs. 93–98): U = Σ_x u δ_c(x − X) h³ at the centerline points; with couples,
  Ω = Σ_x ½(∇_h × u) δ_c(x − X(s)) h³ at the triad points X(s) (the midpoints of the neighbouring
  centerline points) and the force density f = −Σ ∂E/∂X δ_c(x − X) + ½∇_h × Σ (−τ) δ_c(x − X(s)).
  The couple terms are available in two forms, equal by summation by parts (eq. 97 and the remark after
  eq. 98): `couple_form="gradient"` (default) applies ∇_h to the delta, G = h³ ∇_h δ_c (Ω = ½ Σ_x u × G,
  spread ½ G × (−τ)/h³); `couple_form="curl"` is eqs. (95) and (98) as written, the central-difference
  curl on the grid and the ordinary delta. Without couples (`couples=False`) the fluid receives the
  forces only and each triad turns at the local rotational drag Ω = −τ/(8πμ a_r³) of a sphere of radius
  a_r (`rotational_radius`, an input).
- **Fluid** (eqs. 99–101), periodic grid, central differences (symbols i sin(kh)/h for ∇_h, exactly 0 at
  the Nyquist wavenumber, where sin π = 0; −(4/h²) Σ sin²(kh/2) for Δ_h): the steady Stokes solve
  μΔ_h u − ∇_h p + f = 0, ∇_h·u = 0 (û(0) = 0), and one Navier–Stokes step, Crank–Nicolson viscosity
  with the skew-symmetric advection S_h(u)u and the force f/ρ taken explicitly at the stage velocity:
  the half step to u* from (uⁿ, f) over Δt/2, then the full step from uⁿ with (u*, f) over Δt, each
  (u′ − uⁿ)/τ = νΔ_h(u′ + uⁿ)/2 + f/ρ − S_h(v)v − ∇_h p/ρ with ∇_h·u′ = 0, solved exactly by FFT.
- **Time steps**: Stokes, the explicit midpoint rule with the triads turned by exact rotations
  (Rodrigues); Navier–Stokes, the Lai–Peskin variant of `jaxrod.step`: the rod to the midpoint with the
  velocity of uⁿ, the force there, the fluid step, then the rod over Δt with ½(uⁿ + uⁿ⁺¹) interpolated
  at the midpoint configuration.

Layout as `jaxrod.Rod`: closed, `X` `(M, 3)` at s_k + Δs/2 and `D` `(M, 3, 3)` (rows Dⁱ) at s_k, triad
k seeing the edge X[k] − X[k−1]; open, `X` `(M + 1, 3)` at s_j − Δs/2, triad k seeing X[k+1] − X[k].
Vector fields on the grid are `(3, n, n, n)`, the grid points x = (i, j, k)h on [0, L)³.
"""

from __future__ import annotations

import numpy as np

E3 = np.array([0.0, 0.0, 1.0])
_J, _K = [1, 2, 0], [2, 0, 1]  # (i, j, k) cyclic: j = _J[i], k = _K[i]


def cross(u, v):
    """u × v along the last axis."""
    return np.stack(
        [
            u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
            u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
            u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0],
        ],
        -1,
    )


def peskin4(r):
    """Peskin's 4-point kernel φ(r), support |r| < 2."""
    a = np.abs(r)
    in1, in2 = a < 1, (a >= 1) & (a < 2)
    inner = (3 - 2 * a + np.sqrt(np.where(in1, 1 + 4 * a - 4 * a * a, 1.0))) / 8
    outer = (5 - 2 * a - np.sqrt(np.where(in2, -7 + 12 * a - 4 * a * a, 1.0))) / 8
    return np.where(in1, inner, np.where(in2, outer, 0.0))


def expmap(theta):
    """Rodrigues: exp(θ×) `(M, 3, 3)` = I + (sin|θ|/|θ|) θ× + ((1 − cos|θ|)/|θ|²)(θ×)², with the Taylor
    series of the two coefficients below |θ|² = 1e-8 (their truncation error is below round-off there)."""
    t2 = np.sum(theta * theta, axis=-1)
    small = t2 < 1e-8
    t2s = np.where(small, 1.0, t2)
    t = np.sqrt(t2s)
    a = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - np.cos(t)) / t2s)
    K = np.zeros(theta.shape + (3,))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -theta[:, 2], theta[:, 1], -theta[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = theta[:, 2], -theta[:, 1], theta[:, 0]
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


def rotate(D, theta):
    """Each director row of D[k] turned by exp(θ_k×): D[k] Rᵀ."""
    return D @ np.swapaxes(expmap(theta), 1, 2)


# --------------------------------------------------------------------------------------------------
# The rod: eqs. (84)–(89)
# --------------------------------------------------------------------------------------------------


def strains(X, D, ds, closed=True):
    """`(Γ, K, e, D0, D1)`: the shear/stretch strains Γᵢ = Dⁱ·e/Δs of the M triads and their edges e,
    the curvatures Kᵢ of eq. (88) on the links (M for a closed rod, M − 1 for an open one, link k+½
    joining the triads D0 = D(k) and D1 = D(k+1))."""
    if closed:
        e = X - np.roll(X, 1, axis=0)
        D0, D1 = D, np.roll(D, -1, axis=0)
    else:
        e = X[1:] - X[:-1]
        D0, D1 = D[:-1], D[1:]
    gamma = np.einsum("kic,kc->ki", D, e) / ds
    K = (np.sum(D1[:, _J] * D0[:, _K], -1) - np.sum(D0[:, _J] * D1[:, _K], -1)) / (2 * ds)  # eq. (88)
    return gamma, K, e, D0, D1


def _moduli(a, b, kappa):
    return (np.broadcast_to(np.asarray(v, float), (3,)) for v in (a, b, kappa))


def internal_loads(X, D, ds, a, b, kappa, closed=True):
    """`(F, N, e)`: F (eq. 86) at the triads, N (eqs. 87–89, Nᵢ = aᵢ(Kᵢ − κᵢ)) on the links and the
    edges e of the triads."""
    a, b, kappa = _moduli(a, b, kappa)
    gamma, K, e, D0, D1 = strains(X, D, ds, closed)
    F = np.einsum("ki,kic->kc", b * (gamma - E3), D)  # eq. (86)
    Dt = 0.5 * (cross(D1[:, _J], D0[:, _K]) + cross(D0[:, _J], D1[:, _K]))  # eq. (89)
    N = np.einsum("ki,kic->kc", a * (K - kappa), Dt)  # eq. (87)
    return F, N, e


def elastic_loads(X, D, ds, a, b, kappa, closed=True):
    """`(∂E/∂X, τ)` = `(Δs f^B, Δs n^B)`: the force at the centerline points (eq. 84) and the torque at
    the triads (eq. 85) that hold the rod, shaped like X and `(M, 3)`.

    Closed: ∂E/∂X[k] = F_k − F_{k+1}, τ_k = F_k × e_k + N_{k−½} − N_{k+½} (indices mod M). Open: the same
    with F = 0 beyond the end triads (eq. 46: the end points feel only their own triad's F) and N = 0 at
    the end half-links (eq. 56)."""
    F, N, e = internal_loads(X, D, ds, a, b, kappa, closed)
    if closed:
        return F - np.roll(F, -1, axis=0), cross(F, e) + np.roll(N, 1, axis=0) - N
    z = np.zeros((1, 3))
    Fp, Np = np.concatenate([z, F, z]), np.concatenate([z, N, z])  # Fp[j] = F_{j−1}, Np[k] = N_{k−½}
    return Fp[:-1] - Fp[1:], cross(F, e) + Np[:-1] - Np[1:]


def triad_points(X, closed=True):
    """X(s_k): the midpoints of the two centerline points around each triad."""
    if closed:
        return 0.5 * (X + np.roll(X, 1, axis=0))
    return 0.5 * (X[1:] + X[:-1])


def elastic_energy(X, D, ds, a, b, kappa, closed=True):
    """E of eq. (70) with κ: ½ Σ_links Σᵢ aᵢ(Kᵢ − κᵢ)² Δs + ½ Σ_triads Σᵢ bᵢ(Γᵢ − δ₃ᵢ)² Δs."""
    a, b, kappa = _moduli(a, b, kappa)
    gamma, K, *_ = strains(X, D, ds, closed)
    return 0.5 * ds * (np.sum(a * (K - kappa) ** 2) + np.sum(b * (gamma - E3) ** 2))


# --------------------------------------------------------------------------------------------------
# The periodic grid and the fluid: eqs. (99)–(101)
# --------------------------------------------------------------------------------------------------


class PeriodicGrid:
    """The grid x = (i, j, k)h, h = L/n, on [0, L)³, with the Fourier symbols of the central differences
    on the `rfftn` layout: ∇_h ↔ i d, d_j = sin(k_j h)/h (exactly 0 at the Nyquist wavenumber
    k_j = π/h, where sin π = 0 but `np.sin(np.pi)` is 1.2e-16: with that round-off the projection below
    would act on the sawtooth modes, where ∇_h p ≡ 0), and Δ_h ↔ λ = −(4/h²) Σ_j sin²(k_j h/2)."""

    def __init__(self, n, length):
        self.n, self.length, self.h = n, float(length), float(length) / n
        m = np.fft.fftfreq(n, d=1.0 / n)
        ms = (m[:, None, None], m[None, :, None], np.arange(n // 2 + 1.0)[None, None, :])
        angle = [2 * np.pi * q / n for q in ms]  # k_j h
        self.d = [np.where(np.abs(q) == n / 2, 0.0, np.sin(t)) / self.h for q, t in zip(ms, angle)]
        self.lam = -(4 / self.h**2) * sum(np.sin(0.5 * t) ** 2 for t in angle)
        dd = sum(x**2 for x in self.d)
        self.inv_dd = np.where(dd > 0, 1.0 / np.where(dd > 0, dd, 1.0), 0.0)

    def fft(self, u):
        return np.fft.rfftn(u, axes=(1, 2, 3))

    def ifft(self, uh):
        n = self.n
        return np.fft.irfftn(uh, s=(n, n, n), axes=(1, 2, 3))

    def project(self, gh):
        """ĝ − d (d·ĝ)/|d|²: the part of ĝ that ∇_h p cannot absorb (unchanged where d = 0)."""
        d = self.d
        ratio = (d[0] * gh[0] + d[1] * gh[1] + d[2] * gh[2]) * self.inv_dd
        return np.stack([gh[i] - d[i] * ratio for i in range(3)])

    def diff(self, f, j):
        """Central difference (f(x + h e_j) − f(x − h e_j))/2h of a scalar field `(n, n, n)`."""
        return (np.roll(f, -1, axis=j) - np.roll(f, 1, axis=j)) / (2 * self.h)

    def curl(self, u):
        """∇_h × u with central differences."""
        D = self.diff
        return np.stack(
            [D(u[2], 1) - D(u[1], 2), D(u[0], 2) - D(u[2], 0), D(u[1], 0) - D(u[0], 1)],
        )

    def advection(self, u):
        """(S_h(u)u)_i = ½ (u·∇_h u_i + ∇_h·(u u_i)) (eq. 101)."""
        D = self.diff
        return np.stack(
            [0.5 * sum(u[j] * D(u[i], j) + D(u[j] * u[i], j) for j in range(3)) for i in range(3)]
        )

    def stokes(self, f, mu):
        """μ Δ_h u − ∇_h p + f = 0, ∇_h·u = 0: û = −P f̂/(μλ), û = 0 at k = 0 (zero-mean velocity)."""
        lam = self.lam
        scale = np.where(lam < 0, -1.0 / (mu * np.where(lam < 0, lam, -1.0)), 0.0)
        return self.ifft(self.project(self.fft(f)) * scale)

    def navier_stokes_step(self, u, f, rho, mu, dt, advect=True):
        """uⁿ → uⁿ⁺¹ of ρ(∂u/∂t + S_h(u)u) + ∇_h p = μΔ_h u + f, ∇_h·u = 0 (eqs. 99–100): two
        Crank–Nicolson stages with explicit forcing and advection (see the module docstring)."""
        nu, lam = mu / rho, self.lam
        uh = self.fft(u)

        def stage(v, tau):
            g = f / rho - (self.advection(v) if advect else 0.0)
            # (1 − νλτ/2) û′ = (1 + νλτ/2) ûⁿ + τ (ĝ − i d p̂/ρ), with p̂ fixed by d·û′ = 0: the
            # projection of the right-hand side (the real divisor commutes with it)
            rhs = (1 + 0.5 * nu * tau * lam) * uh + tau * self.fft(g)
            return self.ifft(self.project(rhs) / (1 - 0.5 * nu * tau * lam))

        return stage(stage(u, 0.5 * dt), dt)


# --------------------------------------------------------------------------------------------------
# The delta and the interaction: eqs. (93)–(98)
# --------------------------------------------------------------------------------------------------


def _outer(wx, wy, wz):
    return (wx[:, :, None, None] * wy[:, None, :, None] * wz[:, None, None, :]).reshape(len(wx), -1)


class ReferenceIB:
    """The rod–fluid interaction of eqs. (93)–(98) on a `PeriodicGrid` (see the module docstring).

    **Arguments:** `n`, `length` the grid; `a`, `b`, `kappa` the moduli of eq. (70) (3 each or scalars);
    `ds` the reference spacing; `cells` = c/h of the delta; `closed` the rod's layout; `couples` the
    couple exchange; `rotational_radius` a_r of the local rotational drag 8πμa_r³ (needed without
    couples); `couple_form` `"gradient"` or `"curl"`.
    """

    def __init__(
        self,
        n,
        length,
        a,
        b,
        kappa,
        ds,
        cells=1,
        *,
        closed=True,
        couples=True,
        rotational_radius=None,
        couple_form="gradient",
    ):
        self.grid = PeriodicGrid(n, length)
        self.n, self.h, self.r = n, self.grid.h, int(cells)
        self.a, self.b, self.kappa = _moduli(a, b, kappa)
        self.ds, self.closed, self.couples = float(ds), bool(closed), bool(couples)
        if couple_form not in ("gradient", "curl"):
            raise ValueError(f"couple_form must be 'gradient' or 'curl'; got {couple_form!r}")
        self.couple_form = couple_form
        self.a_r = rotational_radius
        if not couples and rotational_radius is None:
            raise ValueError("couples=False needs the rotational radius a_r")

    # ---- rod ----

    def loads(self, X, D):
        """`(∂E/∂X, τ)` of eqs. (84)–(89)."""
        return elastic_loads(X, D, self.ds, self.a, self.b, self.kappa, self.closed)

    def energy(self, X, D):
        return elastic_energy(X, D, self.ds, self.a, self.b, self.kappa, self.closed)

    # ---- delta supports ----

    def _stencil(self, points, widen):
        """Flat indices `(P, s³)` and 1D weights φ((x_j − X)/c)/(c/h) `(P, 3, s)` at the s = 4c/h grid
        points per axis with |x_j − X| < 2c; `widen` adds one point on each side."""
        r, n = self.r, self.n
        xi = points / self.h
        s = 4 * r + 2 * widen
        idx = (np.floor(xi - 2 * r).astype(np.int64) + (1 - widen))[:, :, None] + np.arange(s)
        w = peskin4((idx - xi[:, :, None]) / r) / r
        idx %= n
        lin = (idx[:, 0, :, None, None] * n + idx[:, 1, None, :, None]) * n + idx[:, 2, None, None, :]
        return lin.reshape(len(points), -1), w

    def support(self, points):
        """δ_c(x − X_p) h³ at the supports: `(index, weight)` both `(P, (4c/h)³)`."""
        lin, w = self._stencil(points, 0)
        return lin, _outer(w[:, 0], w[:, 1], w[:, 2])

    def couple_support(self, points):
        """G_p(x) = h³ ∇_h δ_c(x − X_p) (central differences in x) at the widened supports:
        `(index (P, S), G (P, 3, S))`."""
        lin, w = self._stencil(points, 1)
        pad = np.pad(w, ((0, 0), (0, 0), (1, 1)))
        dw = (pad[..., 2:] - pad[..., :-2]) / (2 * self.h)
        wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
        G = [_outer(dw[:, 0], wy, wz), _outer(wx, dw[:, 1], wz), _outer(wx, wy, dw[:, 2])]
        return lin, np.stack(G, axis=1)

    def _scatter(self, index, values):
        """Σ of `values` `(3, ...)` at the flat grid indices `index` (same trailing shape): one
        `np.bincount` per component into a `(3, n, n, n)` field."""
        n = self.n
        idx = index.ravel()
        v = values.reshape(3, -1)
        return np.stack([np.bincount(idx, v[c], minlength=n**3) for c in range(3)]).reshape(3, n, n, n)

    def _spread_values(self, supp, values):
        """v_p δ_c(x − X_p) at the support `supp = (index, weight)`: `(3, P, S)`."""
        return values.T[:, :, None] * supp[1] / self.h**3

    def _couple_values(self, csupp, couples):
        """½ G_p(x) × N_p / h³ = ½ ∇_h × (N_p δ_c(x − X_p)) (N_p is constant under ∇_h): `(3, P, S)`."""
        G, Nc = csupp[1], couples[:, :, None]
        vals = [G[:, 1] * Nc[:, 2] - G[:, 2] * Nc[:, 1], G[:, 2] * Nc[:, 0] - G[:, 0] * Nc[:, 2]]
        vals.append(G[:, 0] * Nc[:, 1] - G[:, 1] * Nc[:, 0])
        return 0.5 * np.stack(vals) / self.h**3

    def spread(self, points, values, supp=None):
        """Σ_p v_p δ_c(x − X_p) for point values `(P, 3)` (eq. 98, first term, with v = −∂E/∂X)."""
        supp = self.support(points) if supp is None else supp
        return self._scatter(supp[0], self._spread_values(supp, values))

    def interpolate(self, u, points, supp=None):
        """Σ_x u(x) δ_c(x − X_p) h³ (eq. 93): `(P, 3)`."""
        i, w = self.support(points) if supp is None else supp
        return np.einsum("cps,ps->pc", u.reshape(3, -1)[:, i], w)

    def spread_couples(self, points, couples):
        """½ ∇_h × Σ_p N_p δ_c(x − X_p) (the couple term of eq. 98)."""
        if self.couple_form == "curl":
            return 0.5 * self.grid.curl(self.spread(points, couples))
        csupp = self.couple_support(points)
        return self._scatter(csupp[0], self._couple_values(csupp, couples))

    def interpolate_rotation(self, u, points, csupp=None):
        """Ω_p = Σ_x ½(∇_h × u) δ_c(x − X_p) h³ (eq. 95); in the gradient form ½ Σ_x u × G_p, by
        summation by parts (Σ_x (D_j g) φ = −Σ_x g D_j φ for the central difference D_j)."""
        if self.couple_form == "curl":
            return self.interpolate(0.5 * self.grid.curl(u), points)
        i, G = self.couple_support(points) if csupp is None else csupp
        M = np.einsum("cps,pjs->pcj", u.reshape(3, -1)[:, i], G)  # Σ_x u_c G_j
        return 0.5 * np.stack([M[:, 1, 2] - M[:, 2, 1], M[:, 2, 0] - M[:, 0, 2], M[:, 0, 1] - M[:, 1, 0]], -1)

    # ---- coupling ----

    def forcing(self, X, D):
        """`(f, τ, supports)`: the force density on the fluid of eq. (98) (the forces only without
        couples), τ, and the supports of X and of the triad points for the interpolation back. In the
        gradient form forces and couples go into the grid in one scatter."""
        gX, tau = self.loads(X, D)
        sX = self.support(X)
        idx, vals = [sX[0].ravel()], [self._spread_values(sX, -gX).reshape(3, -1)]
        sQ = None
        if self.couples and self.couple_form == "gradient":
            sQ = self.couple_support(triad_points(X, self.closed))
            idx.append(sQ[0].ravel())
            vals.append(self._couple_values(sQ, -tau).reshape(3, -1))
        f = self._scatter(np.concatenate(idx), np.concatenate(vals, axis=1))
        if self.couples and self.couple_form == "curl":
            f = f + self.spread_couples(triad_points(X, self.closed), -tau)
        return f, tau, (sX, sQ)

    def rod_rates(self, u, X, tau, mu, supports=(None, None)):
        """(U, Ω): the interpolated velocity (eq. 93) and the interpolated ½∇_h × u (eq. 95), or without
        couples the local rotational drag response −τ/(8πμ a_r³)."""
        U = self.interpolate(u, X, supports[0])
        if self.couples:
            return U, self.interpolate_rotation(u, triad_points(X, self.closed), supports[1])
        return U, -tau / (8 * np.pi * mu * self.a_r**3)


class StokesIB(ReferenceIB):
    """`jaxrod.step` for a `Stokes(grid, mu)` scene: `StokesIB(n, length, mu, a, b, kappa, ds,
    cells=1, *, closed, couples, rotational_radius, couple_form)`."""

    def __init__(self, n, length, mu, a, b, kappa, ds, cells=1, **kw):
        super().__init__(n, length, a, b, kappa, ds, cells, **kw)
        self.mu = float(mu)

    def rates(self, X, D):
        """(U, Ω) of the rod in quasi-static Stokes flow: one Stokes solve."""
        f, tau, supports = self.forcing(X, D)
        return self.rod_rates(self.grid.stokes(f, self.mu), X, tau, self.mu, supports)

    def step(self, X, D, dt):
        """The explicit midpoint rule with rotations: rates at (Xⁿ, Dⁿ), the half step, rates there."""
        U0, W0 = self.rates(X, D)
        U, W = self.rates(X + 0.5 * dt * U0, rotate(D, 0.5 * dt * W0))
        return X + dt * U, rotate(D, dt * W)

    def run(self, X, D, dt, steps):
        for _ in range(steps):
            X, D = self.step(X, D, dt)
        return X, D


class NavierStokesIB(ReferenceIB):
    """`jaxrod.step` for a `NavierStokes(grid, rho, mu, advect=advect)` scene:
    `NavierStokesIB(n, length, rho, mu, a, b, kappa, ds, cells=1, *, advect, closed, couples,
    rotational_radius, couple_form)`."""

    def __init__(self, n, length, rho, mu, a, b, kappa, ds, cells=1, *, advect=True, **kw):
        super().__init__(n, length, a, b, kappa, ds, cells, **kw)
        self.rho, self.mu, self.advect = float(rho), float(mu), bool(advect)

    def step(self, X, D, u, dt):
        """(Xⁿ, Dⁿ, uⁿ) → (Xⁿ⁺¹, Dⁿ⁺¹, uⁿ⁺¹): the rod to the midpoint with the rates of uⁿ, the force at
        the midpoint configuration, one fluid step, the rod over Δt with the rates of ½(uⁿ + uⁿ⁺¹) at the
        midpoint configuration."""
        tau0 = None if self.couples else self.loads(X, D)[1]
        U0, W0 = self.rod_rates(u, X, tau0, self.mu)
        Xh, Dh = X + 0.5 * dt * U0, rotate(D, 0.5 * dt * W0)
        f, tau, supports = self.forcing(Xh, Dh)
        u1 = self.grid.navier_stokes_step(u, f, self.rho, self.mu, dt, self.advect)
        U, W = self.rod_rates(0.5 * (u + u1), Xh, tau, self.mu, supports)
        return X + dt * U, rotate(D, dt * W), u1

    def run(self, X, D, u, dt, steps):
        for _ in range(steps):
            X, D, u = self.step(X, D, u, dt)
        return X, D, u


# The name `scripts/bench/bench_peers.py` times (closed rod, couples, gradient-of-delta form).
NumpyStokesIB = StokesIB
