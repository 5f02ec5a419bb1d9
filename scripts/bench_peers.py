"""Against peers (issue 6 §5): jaxrod's step next to a plain NumPy implementation of the same Stokes IB
step, and jaxrod's dry rod mechanics next to PyElastica, in one run.

**1. NumPy, same method.** `NumpyStokesIB` below is a from-scratch NumPy implementation of
`jaxrod.step.step` for a `Stokes` scene with `couples=True`: the explicit midpoint rule with the triads
turned by exact rotations (Rodrigues); the forces ∂E/∂X and couples τ = Σᵢ Dⁱ × ∂E/∂Dⁱ of the energy of
eq. (70), written analytically from eqs. (84)–(89) (F of eq. 86 at the triads, N of eqs. 87–89 on the
links: ∂E/∂X[k] = F_k − F_{k+1}, τ_k = F_k × e_k + N_{k−½} − N_{k+½}) where jaxrod differentiates the
energy automatically; Peskin's 4-point delta with c = h; −∂E/∂X spread at the centerline points and −τ at
the triad points with the gradient-of-delta weights of `jaxrod.ib.CoupleSupport`, in one scatter
(`np.bincount` per component); the FFT Stokes solve with the central-difference symbols
(`numpy.fft.rfftn`/`irfftn`); interpolation of U and of Ω = ½ Σ_x u × ∇_h δ_c h³. Vectorized over
points, no Python loop over them. It is validated against jaxrod (one and ten steps, X and D) before it
is timed.

Scene: IBAMR ex4's ring (as `scripts/bench_scenes.py`): `Grid(n, 10)`, `Stokes(grid, 0.01)`, a 200-node
ring of radius 2.5 with 5 turns of twist and a mode-2 out-of-plane perturbation of 0.01, centred in the
box, `Moduli([0.3, 0.3, 0.2], 54)`, Δt = 0.0002 (64/n)² (`stokes_dt`: the explicit step needs Δt ∝ h²;
at 0.002 this ring blows up within 20 steps at n = 64). jaxrod: a jitted `lax.fori_loop` of `--steps`
steps of `jaxrod.step.step`, timed after compilation; NumPy: the same steps in a Python loop.

**2. PyElastica (optional, `pip install -e .[bench]`).** The same ring (centerline and twisted triads of
`jaxrod.ring`, each triad turned by the smallest rotation that puts D³ on its chord, as PyElastica's
`CosseratRod.ring_rod` requires) with 200 and 2 000 nodes, rod only (no fluid), with uniform
`AnalyticalLinearDamper` damping, stepped by `PositionVerlet`; next to jaxrod's `Dry(1, 1)` scene on the
same rings (jitted `fori_loop` of `--dry-steps` steps). The radius, E and G of the PyElastica rod are
chosen so that its bend and twist stiffnesses (EI = 0.3, GJ = 0.2) and its stretch stiffness (EA = 54)
are jaxrod's; its shear stiffness is set to b₁ = b₂ = 54 as well. **The two models differ:** PyElastica
integrates the second-order Cosserat rod dynamics (mass and rotational inertia, position Verlet), jaxrod's
`Dry` is first-order gradient flow with local drag (explicit midpoint). The comparison is therefore the
cost per step per node of the rod mechanics, not the same physics, and each uses its own stable Δt. Without
PyElastica installed this part is skipped (and recorded as "skipped").

Timing: every competitor is called once first (compile / numba JIT), then the competitors of a table are
interleaved repeat by repeat (`bench_fluid.timeit_many`) and the median per step is reported with the
paired ratio (median over repeats of the ratio within a repeat). Writes `scripts/results/bench_peers.json`.

Usage: `python scripts/bench_peers.py [--n 32 64] [--steps 10] [--nodes 200 2000] [--dry-steps 500]
[--repeats 15]`.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import time
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from bench_fluid import paired, timeit_many  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.scene import centered  # noqa: E402
from jaxrod.step import State, step  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
L, MU = 10.0, 0.01
A, B = [0.3, 0.3, 0.2], 54.0


def stokes_dt(n):
    """Δt of the Stokes scene on an n³ grid: 0.0002 (64/n)². The explicit step is stable only below a
    limit that falls like h² (measured: 300 steps stay bounded at Δt = 0.001 for n = 32 and 0.0002 for
    n = 64; at Δt = 0.002 the ring blows up within 50 steps at n = 32 and within 20 at n = 64)."""
    return 0.0002 * (64 / n) ** 2


# --------------------------------------------------------------------------------------------------
# The NumPy implementation (float64 throughout)
# --------------------------------------------------------------------------------------------------

_J, _K = [1, 2, 0], [2, 0, 1]  # (i, j, k) cyclic: j = J[i], k = K[i]
_E3 = np.array([0.0, 0.0, 1.0])


def _cross(u, v):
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
    """Rodrigues: exp(θ×) `(M, 3, 3)`, with the Taylor branch below |θ|² = 1e-8."""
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


class NumpyStokesIB:
    """`jaxrod.step.step` for a closed rod in quasi-static Stokes flow with couples, in NumPy.

    **Arguments:** `n` grid points per side, `length` L of the periodic box, `mu` viscosity, `a`, `b`,
    `kappa` the moduli of eq. (70) (3 each), `ds` the reference spacing, `cells` = c/h of the delta.
    Layout as `jaxrod.Rod` (closed): `X` `(M, 3)` at s_k + Δs/2, `D` `(M, 3, 3)` rows Dⁱ at s_k, triad k
    seeing the edge X[k] − X[k−1].
    """

    def __init__(self, n, length, mu, a, b, kappa, ds, cells=1):
        self.n, self.h, self.r = n, length / n, cells
        self.a, self.b, self.kappa = (np.broadcast_to(np.asarray(v, float), (3,)) for v in (a, b, kappa))
        self.ds = float(ds)
        h = self.h
        m = np.fft.fftfreq(n, d=1.0 / n)
        k = 2 * np.pi / length
        ks = (k * m[:, None, None], k * m[None, :, None], k * np.arange(n // 2 + 1.0)[None, None, :])
        self.d = [np.sin(q * h) / h for q in ks]  # ∇_h ↔ i d
        lap = -(4 / h**2) * sum(np.sin(0.5 * q * h) ** 2 for q in ks)  # Δ_h ↔ lap
        dd = sum(x**2 for x in self.d)
        self.inv_dd = np.where(dd > 0, 1.0 / np.where(dd > 0, dd, 1.0), 0.0)
        self.scale = np.where(lap < 0, -1.0 / np.where(lap < 0, lap, -1.0), 0.0) / mu  # −1/(μ lap), 0 at k=0

    # ---- elastic loads (eqs. 84–89) ----

    def loads(self, X, D):
        """`(∂E/∂X, τ)`, both `(M, 3)`: F_k − F_{k+1} and F_k × e_k + N_{k−½} − N_{k+½}."""
        ds = self.ds
        e = X - np.roll(X, 1, axis=0)
        gamma = np.einsum("kic,kc->ki", D, e) / ds
        F = np.einsum("ki,kic->kc", self.b * (gamma - _E3), D)  # eq. (86)
        D1 = np.roll(D, -1, axis=0)
        K = (np.sum(D1[:, _J] * D[:, _K], -1) - np.sum(D[:, _J] * D1[:, _K], -1)) / (2 * ds)  # eq. (88)
        Dt = 0.5 * (_cross(D1[:, _J], D[:, _K]) + _cross(D[:, _J], D1[:, _K]))  # eq. (89)
        N = np.einsum("ki,kic->kc", self.a * (K - self.kappa), Dt)  # eq. (87)
        return F - np.roll(F, -1, axis=0), _cross(F, e) + np.roll(N, 1, axis=0) - N

    # ---- delta supports ----

    def _stencil(self, points, widen):
        """Flat indices `(P, s³)` and 1D weights `(P, 3, s)` of δ_c around each point; `widen` adds one
        point on each side (for the central difference of the weights)."""
        r, n = self.r, self.n
        xi = points / self.h
        s = 4 * r + 2 * widen
        base = np.floor(xi - 2 * r).astype(np.int64) + (1 - widen)
        idx = base[:, :, None] + np.arange(s)
        w = peskin4((idx - xi[:, :, None]) / r) / r
        idx %= n
        lin = (idx[:, 0, :, None, None] * n + idx[:, 1, None, :, None]) * n + idx[:, 2, None, None, :]
        return lin.reshape(len(points), -1), w

    @staticmethod
    def _outer(wx, wy, wz):
        return (wx[:, :, None, None] * wy[:, None, :, None] * wz[:, None, None, :]).reshape(len(wx), -1)

    def support(self, points):
        """δ_c(x − X_p) h³ at the supports: `(index, weight)` both `(P, (4c/h)³)`."""
        lin, w = self._stencil(points, 0)
        return lin, self._outer(w[:, 0], w[:, 1], w[:, 2])

    def couple_support(self, points):
        """h³ ∇_h δ_c(x − X_p) at the widened supports: `(index (P, S), grad (P, 3, S))`."""
        lin, w = self._stencil(points, 1)
        pad = np.pad(w, ((0, 0), (0, 0), (1, 1)))
        dw = (pad[..., 2:] - pad[..., :-2]) / (2 * self.h)
        wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
        G = [self._outer(dw[:, 0], wy, wz), self._outer(wx, dw[:, 1], wz), self._outer(wx, wy, dw[:, 2])]
        return lin, np.stack(G, axis=1)

    # ---- fluid ----

    def stokes(self, f):
        """μ Δ_h u − ∇_h p + f = 0, ∇_h·u = 0: û = −(f̂ − d (d·f̂)/|d|²)/(μ lap), û(0) = 0."""
        n, d = self.n, self.d
        fh = np.fft.rfftn(f, axes=(1, 2, 3))
        ratio = (d[0] * fh[0] + d[1] * fh[1] + d[2] * fh[2]) * self.inv_dd
        uh = np.stack([(fh[i] - d[i] * ratio) * self.scale for i in range(3)])
        return np.fft.irfftn(uh, s=(n, n, n), axes=(1, 2, 3))

    def rates(self, X, D):
        """(U, Ω) of the rod: forces and couples spread in one scatter, one Stokes solve, interpolation."""
        n, h3 = self.n, self.h**3
        gX, tau = self.loads(X, D)
        iX, wX = self.support(X)
        iQ, G = self.couple_support(0.5 * (X + np.roll(X, 1, axis=0)))
        vX = -gX.T[:, :, None] * wX / h3  # (3, P, S): −∂E/∂X δ_c
        Gt, Nt = np.swapaxes(G, 0, 1), -tau.T[:, :, None]  # ½ G × (−τ) / h³
        vQ = (0.5 / h3) * np.stack(
            [Gt[1] * Nt[2] - Gt[2] * Nt[1], Gt[2] * Nt[0] - Gt[0] * Nt[2], Gt[0] * Nt[1] - Gt[1] * Nt[0]]
        )
        idx = np.concatenate([iX.ravel(), iQ.ravel()])
        vals = np.concatenate([vX.reshape(3, -1), vQ.reshape(3, -1)], axis=1)
        f = np.stack([np.bincount(idx, vals[c], minlength=n**3) for c in range(3)]).reshape(3, n, n, n)
        u = self.stokes(f).reshape(3, -1)
        U = np.einsum("cps,ps->pc", u[:, iX], wX)
        Mq = np.swapaxes(u[:, iQ], 0, 1) @ np.swapaxes(G, 1, 2)  # (P, 3, 3): Σ_x u_i G_j
        curl = [Mq[:, 1, 2] - Mq[:, 2, 1], Mq[:, 2, 0] - Mq[:, 0, 2], Mq[:, 0, 1] - Mq[:, 1, 0]]
        W = 0.5 * np.stack(curl, -1)
        return U, W

    def step(self, X, D, dt):
        """The explicit midpoint rule with rotations (RKMK2), as `jaxrod.step.step` for `Stokes`."""
        U0, W0 = self.rates(X, D)
        U, W = self.rates(X + 0.5 * dt * U0, rotate(D, 0.5 * dt * W0))
        return X + dt * U, rotate(D, dt * W)

    def run(self, X, D, dt, steps):
        for _ in range(steps):
            X, D = self.step(X, D, dt)
        return X, D


# --------------------------------------------------------------------------------------------------
# jaxrod
# --------------------------------------------------------------------------------------------------


def ex4_ring(nodes):
    return centered(jaxrod.ring(nodes, 2.5, 5, perturbation=(2, 0.01)), L)


def runner(scene, steps, dt):
    """A jitted `lax.fori_loop` of `steps` steps from the scene's initial state (as `bench_scenes`)."""

    @eqx.filter_jit
    def run(scene, state):
        return jax.lax.fori_loop(0, steps, lambda i, s: step(scene, s, dt), state)

    return lambda: run(scene, State(scene.rod, scene.u))


def first_call(fn):
    t0 = time.perf_counter()
    jax.block_until_ready(fn())
    return time.perf_counter() - t0


def validate(n, nodes=200):
    """Max differences NumPy − jaxrod of X and D after 1 and 10 steps, and of the loads."""
    rod = ex4_ring(nodes)
    moduli = jaxrod.Moduli(A, B)
    scene = jaxrod.Scene(rod, moduli, jaxrod.Stokes(jaxrod.Grid(n, L), MU))
    npib = NumpyStokesIB(n, L, MU, A, B, 0.0, float(rod.ds))
    X0, D0 = np.asarray(rod.X), np.asarray(rod.D)
    gX, tau = (np.asarray(v) for v in jaxrod.energy_gradient(rod, moduli))
    hX, htau = npib.loads(X0, D0)
    out = {
        "loads_max_abs_diff": {"dE_dX": float(np.abs(hX - gX).max()), "tau": float(np.abs(htau - tau).max())},
        "loads_scale": {"dE_dX": float(np.abs(gX).max()), "tau": float(np.abs(tau).max())},
    }
    dt = stokes_dt(n)
    jstep = eqx.filter_jit(lambda st: step(scene, st, dt))
    state, X, D = State(rod), X0, D0
    for k in range(1, 11):
        state = jstep(state)
        X, D = npib.step(X, D, dt)
        if k in (1, 10):
            jX, jD = np.asarray(state.rod.X), np.asarray(state.rod.D)
            dX, dD = float(np.abs(X - jX).max()), float(np.abs(D - jD).max())
            out[f"{k}_step{'s' if k > 1 else ''}"] = {
                "X_max_abs_diff": dX,
                "D_max_abs_diff": dD,
                "X_rel_diff": dX / float(np.abs(jX).max()),
                "D_rel_diff": dD / float(np.abs(jD).max()),
                "X_displacement": float(np.abs(jX - X0).max()),
            }
    return out


def bench_stokes(n, steps, repeats, nodes=200):
    rod = ex4_ring(nodes)
    scene = jaxrod.Scene(rod, jaxrod.Moduli(A, B), jaxrod.Stokes(jaxrod.Grid(n, L), MU))
    npib = NumpyStokesIB(n, L, MU, A, B, 0.0, float(rod.ds))
    X0, D0 = np.asarray(rod.X), np.asarray(rod.D)
    dt = stokes_dt(n)
    fns = {"jaxrod": runner(scene, steps, dt), "numpy": lambda: npib.run(X0, D0, dt, steps)}
    first = {k: first_call(f) for k, f in fns.items()}
    med, samples = timeit_many(list(fns.values()), [()] * len(fns), repeats)
    S = dict(zip(fns, samples))
    return {
        "n": n,
        "nodes": nodes,
        "dt": dt,
        "steps_per_call": steps,
        "jaxrod_step_s": med[0] / steps,
        "numpy_step_s": med[1] / steps,
        "numpy_over_jaxrod": paired(S["numpy"], S["jaxrod"]),
        "first_call_s": first,
    }


# --------------------------------------------------------------------------------------------------
# PyElastica
# --------------------------------------------------------------------------------------------------


def pyelastica_version():
    try:
        import elastica  # noqa: F401
    except ImportError:
        return None
    return importlib.metadata.version("pyelastica")


def chord_triads(rod):
    """PyElastica's `(3, n)` positions and `(3, 3, n)` directors of the jaxrod ring: element i joins
    nodes i and i+1, i.e. jaxrod's triad i+1, turned minimally so that D³ is along the chord."""
    X, D = np.asarray(rod.X), np.roll(np.asarray(rod.D), -1, axis=0)
    chord = np.roll(X, -1, axis=0) - X
    chord /= np.linalg.norm(chord, axis=-1, keepdims=True)
    axis = _cross(D[:, 2], chord)
    s, c = np.linalg.norm(axis, axis=-1), np.sum(D[:, 2] * chord, -1)
    theta = axis / np.where(s > 0, s, 1.0)[:, None] * np.arctan2(s, c)[:, None]
    return X.T.copy(), np.transpose(rotate(D, theta), (1, 2, 0)).copy()


def pyelastica_runner(rod, steps):
    """`steps` PositionVerlet steps of a damped PyElastica ring (continuing on each call), and its Δt."""
    import elastica as ea

    class Ring(ea.BaseSystemCollection, ea.Constraints, ea.Damping):
        pass

    nodes = rod.n_triads
    position, directors = chord_triads(rod)
    radius = np.sqrt(4 * A[0] / B)  # E I / (E A) = r²/4
    E = B / (np.pi * radius**2)  # E A = b₃
    sim = Ring()
    pe = ea.CosseratRod.ring_rod(
        nodes,
        position.mean(axis=1),
        np.array([1.0, 0.0, 0.0]),
        np.array([0.0, 0.0, 1.0]),
        float(rod.length),
        radius,
        1.0,
        youngs_modulus=E,
        shear_modulus=E / 3,  # G J = E I · 2/3 = a₃
        position=position,
        directors=directors,
    )
    pe.shear_matrix[0, 0, :] = pe.shear_matrix[1, 1, :] = B
    sim.append(pe)
    dt = 0.01 * float(rod.ds)  # CFL number ≈ 0.28 for the wave speed √(E/ρ)
    sim.dampen(pe).using(ea.AnalyticalLinearDamper, uniform_damping_constant=1.0, time_step=dt)
    sim.finalize()
    stepper = ea.PositionVerlet()
    clock = [0.0]

    def run():
        t = clock[0]
        for _ in range(steps):
            t = stepper.step(sim, t, dt)
        clock[0] = t
        return pe.position_collection

    return run, dt, pe


def bench_dry(nodes, steps, repeats, with_pyelastica):
    rod = ex4_ring(nodes)
    scene = jaxrod.Scene(rod, jaxrod.Moduli(A, B), jaxrod.Dry(1.0, 1.0))
    dt = 0.2 * float(rod.ds) ** 2 / B  # explicit midpoint: stable below 0.5 ζ Δs²/b
    fns = {"jaxrod_dry": runner(scene, steps, dt)}
    row = {"nodes": nodes, "steps_per_call": steps, "jaxrod_dry_dt": dt}
    pe = None
    if with_pyelastica:
        fns["pyelastica"], row["pyelastica_dt"], pe = pyelastica_runner(rod, steps)
    row["first_call_s"] = {k: first_call(f) for k, f in fns.items()}
    med, samples = timeit_many(list(fns.values()), [()] * len(fns), repeats)
    S = dict(zip(fns, samples))
    final = fns["jaxrod_dry"]().rod.X
    row["jaxrod_dry_finite"] = bool(jnp.all(jnp.isfinite(final)))
    row["jaxrod_dry_step_s"] = med[0] / steps
    row["jaxrod_dry_step_per_node_s"] = med[0] / steps / nodes
    if pe is None:
        row["pyelastica"] = "skipped"
        return row
    row["pyelastica_finite"] = bool(np.all(np.isfinite(pe.position_collection)))
    row["pyelastica_step_s"] = med[1] / steps
    row["pyelastica_step_per_node_s"] = med[1] / steps / nodes
    row["pyelastica_over_jaxrod_dry"] = paired(S["pyelastica"], S["jaxrod_dry"])
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[32, 64], help="grid sizes of the Stokes comparison")
    p.add_argument("--steps", type=int, default=10, help="Stokes steps per timed call")
    p.add_argument("--nodes", type=int, nargs="+", default=[200, 2000], help="ring sizes, dry comparison")
    p.add_argument("--dry-steps", type=int, default=500, help="rod-only steps per timed call")
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_peers.json")
    args = p.parse_args()

    validation = {}
    for n in args.n:
        v = validation[str(n)] = validate(n)
        print(f"validation n = {n}: NumPy − jaxrod (max abs; relative to max |X|, max |D|)")
        lo = v["loads_max_abs_diff"]
        print(f"  loads   ∂E/∂X {lo['dE_dX']:.2e} (of {v['loads_scale']['dE_dX']:.2e})  τ {lo['tau']:.2e}")
        for k in ("1_step", "10_steps"):
            d = v[k]
            print(
                f"  {k:8s} X {d['X_max_abs_diff']:.2e} (rel {d['X_rel_diff']:.2e})  "
                f"D {d['D_max_abs_diff']:.2e} (rel {d['D_rel_diff']:.2e})  moved {d['X_displacement']:.2e}"
            )

    stokes = []
    print(f"\nStokes step, 200 nodes, couples (per step, median of {args.repeats}; paired ratio)")
    for n in args.n:
        r = bench_stokes(n, args.steps, args.repeats)
        stokes.append(r)
        print(
            f"  n = {n:3d}  jaxrod {r['jaxrod_step_s'] * 1e3:8.3f} ms  "
            f"numpy {r['numpy_step_s'] * 1e3:8.3f} ms  "
            f"numpy/jaxrod {r['numpy_over_jaxrod']:6.2f}"
        )

    pe_version = pyelastica_version()
    if pe_version is None:
        print("\npyelastica is not installed (pip install -e .[bench]): skipping the PyElastica comparison")
    dry = []
    print(f"\nRod only, per step (per node), median of {args.repeats}; PyElastica {pe_version or 'skipped'}")
    for nodes in args.nodes:
        r = bench_dry(nodes, args.dry_steps, args.repeats, pe_version is not None)
        dry.append(r)
        line = (
            f"  {nodes:5d} nodes  jaxrod Dry {r['jaxrod_dry_step_s'] * 1e6:9.1f} µs "
            f"({r['jaxrod_dry_step_per_node_s'] * 1e9:7.1f} ns/node)"
        )
        if pe_version is not None:
            line += (
                f"  PyElastica {r['pyelastica_step_s'] * 1e6:9.1f} µs "
                f"({r['pyelastica_step_per_node_s'] * 1e9:7.1f} ns/node)  "
                f"PyElastica/jaxrod {r['pyelastica_over_jaxrod_dry']:6.2f}"
            )
        print(line)

    out = {
        "machine": machine_info(),
        "dtype": str(jnp.result_type(float)),
        "method": (
            f"first call (compile / numba JIT) excluded; {args.repeats} interleaved repeats; medians per "
            "step and paired ratios (bench_fluid.timeit_many, paired)"
        ),
        "numpy_vs_jaxrod": {
            "what": (
                "jaxrod.step.step (Stokes, couples=True; jitted lax.fori_loop) against a from-scratch NumPy "
                "implementation of the same method (analytic eqs. 84-89 loads, Peskin 4-point delta c = h, "
                "gradient-of-delta couples, numpy.fft Stokes solve, explicit midpoint with Rodrigues "
                "rotations)"
            ),
            "scene": "ex4 ring: 200 nodes, R = 2.5, twist 5, perturbation (2, 0.01), L = 10, mu = 0.01, "
            "Moduli([0.3, 0.3, 0.2], 54), "
            "dt = 0.0002 (64/n)^2 (stable; 0.002 blows up within 20 steps at n = 64)",
            "validation": validation,
            "results": stokes,
        },
        "pyelastica_vs_jaxrod_dry": {
            "pyelastica": pe_version or "skipped",
            "numba": importlib.metadata.version("numba") if pe_version else None,
            "models_differ": (
                "PyElastica integrates second-order Cosserat rod dynamics (mass, rotational inertia) with "
                "position Verlet; jaxrod's Dry is first-order gradient flow with local drag (explicit "
                "midpoint). Compared: cost per step per node of the rod mechanics, not the same physics; "
                "each runs at its own stable dt."
            ),
            "setup": (
                "the ex4 ring's centerline and twisted triads (PyElastica: D3 turned onto the chords), "
                "EI = 0.3, GJ = 0.2, EA = shear = 54, density 1, radius sqrt(4*0.3/54), uniform "
                "AnalyticalLinearDamper 1.0, PositionVerlet; jaxrod Dry(1, 1), Moduli([0.3, 0.3, 0.2], 54)"
            ),
            "results": dry,
        },
    }
    write_json(args.out, out)


if __name__ == "__main__":
    main()
