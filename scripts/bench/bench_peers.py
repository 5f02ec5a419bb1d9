"""Against peers (issue 6 §5): jaxrod's step next to a plain NumPy implementation of the same Stokes IB
step, and jaxrod's dry rod mechanics next to PyElastica, in one run.

**1. NumPy, same method.** `NumpyStokesIB` (`jaxrod/_reference/reference_ib.py`: the independent
implementation that `tests/integrate/test_reference_ib.py` checks the coupled step against) is a from-scratch
NumPy implementation of `jaxrod.step` for a `Stokes` scene, here with `couples=True`: the explicit
midpoint rule with the triads turned by exact rotations (Rodrigues); the forces ∂E/∂X and couples
τ = Σᵢ Dⁱ × ∂E/∂Dⁱ of the energy of eq. (70), written analytically from eqs. (84)–(89) (F of eq. 86 at
the triads, N of eqs. 87–89 on the links: ∂E/∂X[k] = F_k − F_{k+1}, τ_k = F_k × e_k + N_{k−½} − N_{k+½})
where jaxrod differentiates the energy automatically; Peskin's 4-point delta with c = h; −∂E/∂X spread
at the centerline points and −τ at the triad points with the gradient-of-delta weights h³ ∇_h δ_c, in
one scatter (`np.bincount` per component); the FFT Stokes solve with the central-difference symbols
(`numpy.fft.rfftn`/`irfftn`); interpolation of U and of Ω = ½ Σ_x u × ∇_h δ_c h³. Vectorized over
points, no Python loop over them. It is validated against jaxrod (one and ten steps, X and D) before it
is timed.

Scene: IBAMR ex4's ring (as `scripts/bench/bench_scenes.py`): `Grid(n, 10)`, `Stokes(grid, 0.01)`, a 200-node
ring of radius 2.5 with 5 turns of twist and a mode-2 out-of-plane perturbation of 0.01, centred in the
box, `Moduli([0.3, 0.3, 0.2], 54)`, Δt = 0.0002 (64/n)² (`stokes_dt`: the explicit step needs Δt ∝ h²;
at 0.002 this ring blows up within 20 steps at n = 64). jaxrod: a jitted `lax.fori_loop` of `--steps`
steps of `jaxrod.step`, timed after compilation; NumPy: the same steps in a Python loop.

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

**3. PyElastica with self-contact** (issue 31). The same two rings and steppers, jaxrod's `Dry` scene with
`Contact(d, 10)` and PyElastica's rod with `RodSelfContact(k=20, nu=0)` on itself
(`simulator.detect_contact_between(rod, rod).using(RodSelfContact, k=..., nu=...)`, the simulator class with
the `Contact` mixin), each at the Δt of part 2 (jaxrod 0.2 Δs²/b, below the contact scene's `stable_dt`;
PyElastica 0.01 Δs), `--contact-steps` steps per call (jaxrod through `jaxrod.solve`, the driver, which
keeps the run's contact neighbour list, as a user runs it; each call pays the run's start and the list's
first build once), each call from the initial ring (as jaxrod's runner always does; PyElastica's 2 000-node
ring otherwise turns non-finite, see `pyelastica_runner`).
The contact sizes agree:
PyElastica's contact distance is the sum of the two elements' radii, 2r = 2√(4a/b) = 0.298, and jaxrod's
d is set to it (at both sizes: the same rod). The stiffnesses agree in full contact: PyElastica's force
on a pair is k(2r − Δ), jaxrod's 2k(d − Δ) (φ ≈ (d − Δ)², `jaxrod/loads/contact.py`), hence k = 20
against 10. What differs: `CONTACT_MODELS_DIFFER` (recorded in the JSON). The ring is the circular ex4
ring, so jaxrod finds no pair within its range: the rows measure what contact costs a rod that is not
(yet) in contact, the search and the pairs near the cutoff.

**Installing PyElastica** without changing the project's packages: `pip install --dry-run "pyelastica>=1.0"`
in the project's `.venv` (2026-12-24: it adds pyelastica 1.0.0, numba 0.68.1, llvmlite 0.50.0 and cma
4.6.0 and changes nothing installed, numpy 2.4.6, scipy 1.17.1, jax 0.10.2 staying), then
`.venv/bin/pip install "pyelastica>=1.0"` (the `bench` extra, `pip install -e '.[bench]'`). Where the
dry run would up- or downgrade a package, use a separate venv instead: `python3 -m venv /tmp/peers &&
/tmp/peers/bin/pip install "pyelastica>=1.0" jax==0.10.2 jaxlib==0.10.2 equinox jaxtyping h5py &&
/tmp/peers/bin/pip install -e . --no-deps`, and run this script with `/tmp/peers/bin/python`. numba
compiles PyElastica's kernels on the first run (about 2 minutes on 2 loaded CPUs) and caches them in
the package's `__pycache__`; later runs load them.

Timing: every competitor is called once first (compile / numba JIT), then the competitors of a table are
interleaved repeat by repeat (`bench_fluid.timeit_many`) and the median per step is reported with the
paired ratio (median over repeats of the ratio within a repeat). Writes `scripts/results/bench_peers.json`.

Usage: `python scripts/bench/bench_peers.py [--parts numpy dry contact] [--n 32 64] [--steps 10]
[--nodes 200 2000] [--dry-steps 500] [--repeats 15] [--contact-nodes 200 2000] [--contact-steps 100]
[--contact-repeats 7]`; a run of some parts keeps the others' results in the JSON. The contact part
alone: `python scripts/bench/bench_peers.py --parts contact`.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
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
from jaxrod.integrate.step import State, step  # noqa: E402
from jaxrod.scene import centered  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

from jaxrod._reference.reference_ib import NumpyStokesIB, cross, rotate  # noqa: E402

L, MU = 10.0, 0.01
A, B = [0.3, 0.3, 0.2], 54.0
K_CONTACT = 10.0  # jaxrod's contact stiffness k (2k: a pair's spring constant in full contact)
CONTACT_MODELS_DIFFER = (
    "Contact: jaxrod's Contact is an energy, the IMC softplus-squared barrier integrated along both "
    "segments (2 Gauss-Legendre points on each; smooth, range about 1.75 d, forces by automatic "
    "differentiation), over a run's neighbour list (every partner below 512 segments, the candidates of "
    "a cell list above), the evaluation skipped while the list holds no pair; PyElastica's "
    "RodSelfContact is a force, a "
    "linear spring k (2r - distance) on the overlap of two elements (onset exactly at 2r, plus a damping "
    "nu on the approach velocity, 0 here), put equally on the two nodes of each element, found by a "
    "double loop over all element pairs (numba) with a bounding-sphere test. PyElastica skips 1 + "
    "ceil(0.8 pi r / l) neighbours (6 at 200 nodes, 49 at 2000), jaxrod excludes ceil(range/ds) + 1 (8 and "
    "68). PyElastica's self-contact does not know that a ring closes: it drops the last element and "
    "does not skip neighbours across the seam, so elements a few apart there are in contact (6 pairs at "
    "200 nodes, 703 at 2000 in the initial ring: spurious forces at the seam, no extra cost)."
)


def stokes_dt(n):
    """Δt of the Stokes scene on an n³ grid: 0.0002 (64/n)². The explicit step is stable only below a
    limit that falls like h² (measured: 300 steps stay bounded at Δt = 0.001 for n = 32 and 0.0002 for
    n = 64; at Δt = 0.002 the ring blows up within 50 steps at n = 32 and within 20 at n = 64)."""
    return 0.0002 * (64 / n) ** 2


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


def driver_runner(scene, steps, dt):
    """`jaxrod.solve` of `steps` steps (one frame at the end): the driver's loop, which keeps a run's
    contact neighbour list (`jaxrod.Contact.refresh`) where a bare loop of `jaxrod.step` searches
    afresh at every evaluation. Returns the final positions."""
    return lambda: jaxrod.solve(scene, steps * dt, dt, save_every=steps).X[-1]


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
    med, samples, _ = timeit_many(list(fns.values()), [()] * len(fns), repeats)  # (medians, samples, faults)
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
    axis = cross(D[:, 2], chord)
    s, c = np.linalg.norm(axis, axis=-1), np.sum(D[:, 2] * chord, -1)
    theta = axis / np.where(s > 0, s, 1.0)[:, None] * np.arctan2(s, c)[:, None]
    return X.T.copy(), np.transpose(rotate(D, theta), (1, 2, 0)).copy()


def pyelastica_radius():
    """The PyElastica rod's radius: E I / (E A) = r²/4 = a/b."""
    return float(np.sqrt(4 * A[0] / B))


def pyelastica_runner(rod, steps, contact_k=None):
    """`steps` PositionVerlet steps of a damped PyElastica ring (continuing on each call), its Δt and the
    rod; with `contact_k`, with `RodSelfContact(k=contact_k, nu=0)` (needs the `Contact` mixin), each
    call from the initial ring."""
    import elastica as ea

    mixins = (ea.BaseSystemCollection, ea.Constraints, ea.Damping)
    Ring = type("Ring", mixins + ((ea.Contact,) if contact_k is not None else ()), {})

    nodes = rod.n_triads
    position, directors = chord_triads(rod)
    radius = pyelastica_radius()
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
    if contact_k is not None:
        sim.detect_contact_between(pe, pe).using(ea.RodSelfContact, k=contact_k, nu=0.0)
    sim.finalize()
    stepper = ea.PositionVerlet()
    clock = [0.0]
    # With contact every call starts again from the initial ring: PyElastica's self-contact pushes the
    # ring apart at its seam (CONTACT_MODELS_DIFFER), and the 2 000-node ring turns non-finite after some
    # hundred steps, after which every pair passes the bounding test (NaN comparisons) and the step costs
    # more than that of a finite rod.
    fields = ("position_collection", "velocity_collection", "omega_collection", "director_collection")
    start = {k: getattr(pe, k).copy() for k in fields} if contact_k is not None else None

    def run():
        if start is not None:
            for k, v in start.items():
                getattr(pe, k)[...] = v
            clock[0] = 0.0
        t = clock[0]
        for _ in range(steps):
            t = stepper.step(sim, t, dt)
        clock[0] = t
        return pe.position_collection

    return run, dt, pe


def bench_dry(nodes, steps, repeats, with_pyelastica, contact=False):
    """One row of the rod-only comparison; with `contact`, jaxrod's scene has `Contact(d, K_CONTACT)` with
    d = 2 × the PyElastica rod's radius and PyElastica's rod `RodSelfContact(k = 2 K_CONTACT, nu = 0)`."""
    rod = ex4_ring(nodes)
    d = 2 * pyelastica_radius()
    terms = (jaxrod.Contact(d, K_CONTACT),) if contact else ()
    scene = jaxrod.Scene(rod, jaxrod.Moduli(A, B), jaxrod.Dry(1.0, 1.0), terms=terms)
    dt = 0.2 * float(rod.ds) ** 2 / B  # explicit midpoint: stable below 0.5 ζ Δs²/b
    # with contact through the driver (`jaxrod.solve`), which keeps the run's neighbour list, as a user
    # runs it; the rod alone as before (a bare loop of `jaxrod.step`, which the driver matches)
    fns = {"jaxrod_dry": (driver_runner if contact else runner)(scene, steps, dt)}
    row = {"nodes": nodes, "steps_per_call": steps, "jaxrod_dry_dt": dt}
    if contact:
        row["jaxrod_driver"] = "jaxrod.solve(scene, steps dt, dt, save_every=steps)"
    if contact:
        term = scene.terms[0]
        row["jaxrod_contact"] = {
            "distance": d,
            "stiffness": K_CONTACT,
            "exclude": term.exclude,
            "capacity": term.capacity,
            "method": term.method,
            "stable_dt": jaxrod.stable_dt(scene),
        }
        row["pyelastica_contact"] = {
            "k": 2 * K_CONTACT,
            "nu": 0.0,
            "radius": pyelastica_radius(),
            "skip": int(1 + np.ceil(0.8 * np.pi * pyelastica_radius() / float(rod.ds))),
        }
    pe = None
    if with_pyelastica:
        fns["pyelastica"], row["pyelastica_dt"], pe = pyelastica_runner(
            rod, steps, 2 * K_CONTACT if contact else None
        )
    row["first_call_s"] = {k: first_call(f) for k, f in fns.items()}
    med, samples, _ = timeit_many(list(fns.values()), [()] * len(fns), repeats)  # (medians, samples, faults)
    S = dict(zip(fns, samples))
    final = fns["jaxrod_dry"]()
    final = final if contact else final.rod.X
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
    ratios = [a / b for a, b in zip(S["pyelastica"], S["jaxrod_dry"])]
    row["pyelastica_over_jaxrod_dry_min"], row["pyelastica_over_jaxrod_dry_max"] = min(ratios), max(ratios)
    return row


def print_dry(r, pe_version):
    line = (
        f"  {r['nodes']:5d} nodes  jaxrod Dry {r['jaxrod_dry_step_s'] * 1e6:9.1f} µs "
        f"({r['jaxrod_dry_step_per_node_s'] * 1e9:7.1f} ns/node)"
    )
    if pe_version is not None:
        line += (
            f"  PyElastica {r['pyelastica_step_s'] * 1e6:9.1f} µs "
            f"({r['pyelastica_step_per_node_s'] * 1e9:7.1f} ns/node)  "
            f"PyElastica/jaxrod {r['pyelastica_over_jaxrod_dry']:6.2f} "
            f"[{r['pyelastica_over_jaxrod_dry_min']:.2f}–{r['pyelastica_over_jaxrod_dry_max']:.2f}]"
        )
    print(line, flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--parts",
        nargs="+",
        default=["numpy", "dry", "contact"],
        choices=["numpy", "dry", "contact"],
        help="which comparisons (a run of some keeps the others in the JSON)",
    )
    p.add_argument("--n", type=int, nargs="+", default=[32, 64], help="grid sizes of the Stokes comparison")
    p.add_argument("--steps", type=int, default=10, help="Stokes steps per timed call")
    p.add_argument("--nodes", type=int, nargs="+", default=[200, 2000], help="ring sizes, dry comparison")
    p.add_argument("--dry-steps", type=int, default=500, help="rod-only steps per timed call")
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--contact-nodes", type=int, nargs="+", default=[200, 2000], help="ring sizes, contact")
    p.add_argument("--contact-steps", type=int, default=100, help="steps per timed call, with contact")
    p.add_argument("--contact-repeats", type=int, default=7)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_peers.json")
    args = p.parse_args()
    out = json.loads(args.out.read_text()) if args.out.exists() else {}
    out.update(
        {
            "machine": machine_info(),
            "dtype": str(jnp.result_type(float)),
            "method": (
                f"first call (compile / numba JIT) excluded; {args.repeats} interleaved repeats; medians "
                "per step and paired ratios (bench_fluid.timeit_many, paired)"
            ),
        }
    )

    if "numpy" in args.parts:
        validation = {}
        for n in args.n:
            v = validation[str(n)] = validate(n)
            print(f"validation n = {n}: NumPy − jaxrod (max abs; relative to max |X|, max |D|)")
            lo = v["loads_max_abs_diff"]
            print(
                f"  loads   ∂E/∂X {lo['dE_dX']:.2e} (of {v['loads_scale']['dE_dX']:.2e})  τ {lo['tau']:.2e}"
            )
            for k in ("1_step", "10_steps"):
                d = v[k]
                print(
                    f"  {k:8s} X {d['X_max_abs_diff']:.2e} (rel {d['X_rel_diff']:.2e})  "
                    f"D {d['D_max_abs_diff']:.2e} (rel {d['D_rel_diff']:.2e})  "
                    f"moved {d['X_displacement']:.2e}"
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
        out["numpy_vs_jaxrod"] = {
            "what": (
                "jaxrod.step (Stokes, couples=True; jitted lax.fori_loop) against a from-scratch NumPy "
                "implementation of the same method (analytic eqs. 84-89 loads, Peskin 4-point delta c = h, "
                "gradient-of-delta couples, numpy.fft Stokes solve, explicit midpoint with Rodrigues "
                "rotations)"
            ),
            "scene": "ex4 ring: 200 nodes, R = 2.5, twist 5, perturbation (2, 0.01), L = 10, mu = 0.01, "
            "Moduli([0.3, 0.3, 0.2], 54), "
            "dt = 0.0002 (64/n)^2 (stable; 0.002 blows up within 20 steps at n = 64)",
            "validation": validation,
            "results": stokes,
        }

    pe_version = pyelastica_version()
    if pe_version is None and ("dry" in args.parts or "contact" in args.parts):
        print("\npyelastica is not installed (pip install -e .[bench]): skipping the PyElastica comparison")
    setup = (
        "the ex4 ring's centerline and twisted triads (PyElastica: D3 turned onto the chords), "
        "EI = 0.3, GJ = 0.2, EA = shear = 54, density 1, radius sqrt(4*0.3/54), uniform "
        "AnalyticalLinearDamper 1.0, PositionVerlet; jaxrod Dry(1, 1), Moduli([0.3, 0.3, 0.2], 54)"
    )
    models_differ = (
        "PyElastica integrates second-order Cosserat rod dynamics (mass, rotational inertia) with "
        "position Verlet; jaxrod's Dry is first-order gradient flow with local drag (explicit "
        "midpoint). Compared: cost per step per node of the rod mechanics, not the same physics; "
        "each runs at its own stable dt."
    )
    if "dry" in args.parts:
        dry = []
        print(
            f"\nRod only, per step (per node), median of {args.repeats}; PyElastica {pe_version or 'skipped'}"
        )
        for nodes in args.nodes:
            r = bench_dry(nodes, args.dry_steps, args.repeats, pe_version is not None)
            dry.append(r)
            print_dry(r, pe_version)
        out["pyelastica_vs_jaxrod_dry"] = {
            "pyelastica": pe_version or "skipped",
            "numba": importlib.metadata.version("numba") if pe_version else None,
            "models_differ": models_differ,
            "setup": setup,
            "results": dry,
        }
    if "contact" in args.parts:
        rows = []
        load_before = [round(x, 2) for x in os.getloadavg()]
        print(
            f"\nRod only with self-contact, per step (per node), median of {args.contact_repeats}; "
            f"PyElastica {pe_version or 'skipped'}"
        )
        for nodes in args.contact_nodes:
            r = bench_dry(
                nodes, args.contact_steps, args.contact_repeats, pe_version is not None, contact=True
            )
            r["load_after"] = [round(x, 2) for x in os.getloadavg()]
            rows.append(r)
            print_dry(r, pe_version)
        out["pyelastica_vs_jaxrod_dry_contact"] = {
            "pyelastica": pe_version or "skipped",
            "numba": importlib.metadata.version("numba") if pe_version else None,
            "models_differ": models_differ + " " + CONTACT_MODELS_DIFFER,
            "setup": setup
            + "; jaxrod Contact(d = 2 radius = 0.298, k = 10), PyElastica RodSelfContact(k = 20, "
            "nu = 0) on the rod with itself; the ring circular (no pair in contact in jaxrod's range)",
            "repeats": args.contact_repeats,
            "load_before": load_before,
            "results": rows,
        }
    write_json(args.out, out)


if __name__ == "__main__":
    main()
