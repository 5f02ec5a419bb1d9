"""Scenes and measurements of the contact study (`scripts/validation/validate_contact.py`, whose
docstring states it), shared with `tests/loads/test_contact_dynamics.py`: the 10-turn ring and the Hopf
link of two twisted rings in Stokes, with or without `jaxrod.Contact`, and the series of linking numbers,
writhe, distances, link angles and energy along a trajectory. And an independent NumPy evaluation of the
contact energy (`gauss_nodes`, `numpy_contact_energy`), for `tests/loads/test_contact.py` and
`tests/loads/test_contact_smooth.py`.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

import jaxrod
from jaxrod.scene import centered

L = 10.0
EX4 = jaxrod.Moduli([0.3, 0.3, 0.2], 54.0)
DISTANCE, STIFFNESS = 0.6, 10.0  # d ≈ h = 0.625 of the n = 16 grid; overlap F/(2k) ≪ d for F ~ 1


def fluid():
    return jaxrod.Stokes(jaxrod.Grid(16, L), 0.01)


def self_contact_scene(nodes: int = 144, contact: bool = True):
    """The 10-turn ring of test_stress.py (R = 2.5, mode-2 perturbation 0.01) with `nodes` triads."""
    rod = centered(jaxrod.ring(nodes, 2.5, 10, perturbation=(2, 0.01)), L)
    terms = (jaxrod.Contact(DISTANCE, STIFFNESS),) if contact else ()
    return jaxrod.Scene(rod, EX4, fluid(), terms=terms)


def hopf_scene(nodes: int = 72, radius: float = 2.0, twist: int = 5, contact: bool = True):
    """Two rings of radius R, each with `twist` turns (Michell's threshold for these moduli is 2.6), linked
    once: ring A in the xy-plane, ring B in the xz-plane through A's circle, its centre displaced by R."""
    a = jaxrod.ring(nodes, radius, twist, perturbation=(2, 0.01))
    b = jaxrod.ring(nodes, radius, twist, perturbation=(3, 0.01))
    Rx = jnp.asarray([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # 90° about x
    c = jnp.asarray([L / 2 - radius / 2, L / 2, L / 2])
    A = jaxrod.Rod(a.X + c, a.D, a.ds)
    B = jaxrod.Rod(b.X @ Rx.T + c + jnp.asarray([radius, 0.0, 0.0]), b.D @ Rx.T, b.ds)
    terms = (jaxrod.Contact(DISTANCE, STIFFNESS),) if contact else ()
    return jaxrod.Scene((A, B), EX4, fluid(), terms=terms)


def run(scene, t1: float, frames: int = 30):
    """`simulate` at half the explicit limit (which includes contact's largest spring) to about t1."""
    dt = 0.5 * jaxrod.stable_dt(scene)
    steps = round(t1 / dt / frames) * frames
    return jaxrod.simulate(scene, steps * dt, dt, save_every=steps // frames, progress=False)


def min_gap(X, skip: int) -> float:
    """The smallest distance between points of one closed rod more than `skip` apart along it."""
    X = np.asarray(X)
    M = len(X)
    d = np.linalg.norm(X[:, None] - X[None], axis=-1)
    k = np.abs(np.arange(M)[:, None] - np.arange(M)[None])
    return float(d[np.minimum(k, M - k) > skip].min())


def link_angle(rod) -> float:
    """The largest rotation angle (degrees) between neighbouring triads."""
    D0, D1 = rod.link_triads()
    R = jnp.einsum("kij,klj->kil", D1, D0)
    c = jnp.clip((jnp.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1)
    return float(jnp.degrees(jnp.max(jnp.arccos(c))))


def ring_series(tr, skip: int):
    out = {"t": [], "Lk": [], "writhe": [], "min_gap": [], "max_link_angle_deg": [], "energy": []}
    for i in range(len(tr)):
        r = tr.rod(i)
        out["t"].append(float(tr.t[i]))
        out["Lk"].append(float(jaxrod.topology.rod_linking_number(r)))
        out["writhe"].append(float(jaxrod.topology.writhe(r.X)))
        out["min_gap"].append(min_gap(r.X, skip))
        out["max_link_angle_deg"].append(link_angle(r))
        out["energy"].append(float(tr.energy[i]))
    return out


def hopf_series(tr):
    out = {"t": [], "mutual_Lk": [], "writhe": [], "Lk": [], "min_distance": [], "energy": []}
    for i in range(len(tr)):
        A, B = tr.rod(i)
        out["t"].append(float(tr.t[i]))
        out["mutual_Lk"].append(float(jaxrod.topology.linking_number(A.X, B.X)))
        out["writhe"].append([float(jaxrod.topology.writhe(r.X)) for r in (A, B)])
        out["Lk"].append([float(jaxrod.topology.rod_linking_number(r)) for r in (A, B)])
        out["min_distance"].append(
            float(np.linalg.norm(np.asarray(A.X)[:, None] - np.asarray(B.X)[None], axis=-1).min())
        )
        out["energy"].append(float(tr.energy[i]))
    return out


# --------------------------------------------------------------------------------------------------
# The contact energy, independently (NumPy, loops)
# --------------------------------------------------------------------------------------------------


def gauss_nodes(n: int):
    """The n-point Gauss–Legendre rule on [0, 1], nodes and weights summing to 1, by Golub & Welsch
    (Math. Comp. 23 (1969) 221): the nodes are the eigenvalues of the Jacobi matrix of the Legendre
    polynomials (off-diagonal k/√(4k² − 1)), the weights the squared first components of its
    eigenvectors (not NumPy's `leggauss`, which the library uses)."""
    k = np.arange(1, n)
    J = np.diag(k / np.sqrt(4.0 * k * k - 1), 1)
    x, V = np.linalg.eigh(J + J.T)
    return 0.5 * (x + 1), V[0] ** 2


def numpy_contact_energy(rods, d, k, beta, exclude, quadrature, eps=float(np.finfo(np.float64).eps)):
    """E = k Σ over pairs of segments (a, b), a before b, not neighbours within `exclude` on one rod, of
    Σ_p Σ_q w_p w_q φ(|A(s_p) − B(s_q)|), φ(ρ) = softplus(β(d − ρ))²/β², point pairs at ρ ≥ r =
    d + ln(1/(√ε β d))/β dropped (`jaxrod.loads.contact`, The energy): plain loops over segments and
    points."""
    segs = []
    for ir, rod in enumerate(rods):
        X = np.asarray(rod.X)
        M = rod.D.shape[0]
        for kk in range(M):
            a, b = (X[kk - 1], X[kk]) if rod.closed else (X[kk], X[kk + 1])
            segs.append((ir, kk, M, rod.closed, a, b))
    r = d + max(0.0, math.log(1 / (math.sqrt(eps) * beta * d))) / beta
    s, w = gauss_nodes(quadrature)
    E = 0.0
    for p in range(len(segs)):
        for q in range(p + 1, len(segs)):
            ra, ka, Ma, ca, a0, a1 = segs[p]
            rb, kb, _, _, b0, b1 = segs[q]
            if ra == rb:
                dk = abs(ka - kb)
                dk = min(dk, Ma - dk) if ca else dk
                if dk <= exclude:
                    continue
            for sp, wp in zip(s, w):
                for sq, wq in zip(s, w):
                    rho = np.linalg.norm(a0 + sp * (a1 - a0) - b0 - sq * (b1 - b0))
                    if rho < r:
                        E += k * wp * wq * (np.logaddexp(0.0, beta * (d - rho)) / beta) ** 2
    return E
