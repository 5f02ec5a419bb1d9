"""Linear stability of rod equilibria: the energy Hessian in (δX, δΩ) coordinates, its symmetry zero
modes, and Michell's instability of a twisted ring."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks
from ..analysis import analytic
from ..rod.rod import Moduli, Rod, ring
from ..rod.tangent import gradient_and_hessian, has_spin_symmetry, symmetry_generators
from .relax import relax


class ZeroModes(eqx.Module):
    """The zero modes set apart by `jaxrod.stability`.

    - `count`: how many (static).
    - `labels`: which symmetry generated each one (static): rigid translations and rotations, and the
      spin of the triads about D³ when the energy has that symmetry.
    - `residuals`: `(count,)` ‖H z‖ / (‖H‖₂ ‖z‖) for each generator z. They were identified as the
      generators of the energy's symmetries (not by thresholding eigenvalues), and these residuals
      confirm that each is a null vector of the Hessian; at an equilibrium they are at round-off.
    - `basis`: `(count, N)` orthonormal basis of the span of the generators.
    """

    count: int = eqx.field(static=True)
    labels: tuple[str, ...] = eqx.field(static=True)
    residuals: Float[Array, " count"]
    basis: Float[Array, "count N"]


class Stability(eqx.Module):
    """Result of `jaxrod.stability`.

    - `eigenvalues`: `(K,)` ascending eigenvalues of the energy Hessian restricted to the orthogonal
      complement of the zero modes, K = N − zero_modes.count, N = 3(Mx + M). Units: energy per unit
      δX² (δX rows) or per radian² (δΩ rows); the Euclidean metric on (δX, δΩ) is used. A negative
      eigenvalue means the equilibrium is unstable.
    - `modes`: `(K, N)` the matching orthonormal eigenvectors as flat (δX, δΩ) perturbations; see
      `Stability.mode`.
    - `zero_modes`: a `ZeroModes`.
    """

    eigenvalues: Float[Array, " K"]
    modes: Float[Array, "K N"]
    zero_modes: ZeroModes
    n_points: int = eqx.field(static=True)
    n_triads: int = eqx.field(static=True)

    def mode(self, k: int):
        """`(δX (Mx, 3), δΩ (M, 3))` of eigenvector k."""
        v = self.modes[..., k, :]
        nx = 3 * self.n_points
        return v[..., :nx].reshape(v.shape[:-1] + (self.n_points, 3)), v[..., nx:].reshape(
            v.shape[:-1] + (self.n_triads, 3)
        )


def _reduced_hessian(rod: Rod, moduli: Moduli, spin: bool):
    _, H = gradient_and_hessian(rod, moduli)
    Z, labels = symmetry_generators(rod, spin=spin)
    G = Z.shape[0]
    # Full QR of the generators: the first G columns span them, the rest is the complement.
    Qfull, _ = jnp.linalg.qr(Z.T, mode="complete")
    Qz, Qc = Qfull[:, :G], Qfull[:, G:]
    Hn = jnp.linalg.norm(H, ord=2)
    res = jnp.linalg.norm(Z @ H, axis=1) / (Hn * jnp.linalg.norm(Z, axis=1))
    Hr = Qc.T @ H @ Qc
    return 0.5 * (Hr + Hr.T), Qc, Qz, res, labels


def stability(rod: Rod, moduli: Moduli, *, spin: bool | None = None) -> Stability:
    """Linear stability of an equilibrium `rod` (e.g. from `jaxrod.relax`).

    The Hessian of E(X + δX, exp(δΩ×)D) at 0 (autodiff, dense `(N, N)`) is projected onto the orthogonal
    complement of the energy's symmetry generators (`jaxrod.rod.tangent.symmetry_generators`: three
    translations, three rotations and, if `spin`, the spin of the triads about D³), and diagonalized.

    **Arguments:**

    - `rod`: an equilibrium configuration (the zero modes are exact null vectors only there).
    - `moduli`: the moduli.
    - `spin`: whether to set apart the spin mode. `None` decides from the moduli (a₁ = a₂, b₁ = b₂ and
      κ₁ = κ₂ = 0), which needs concrete values; inside `jit`/`vmap` pass it explicitly.

    **Returns:** a `Stability` with ascending `eigenvalues`, `modes` and `zero_modes`.
    """
    _checks.instance("stability", "rod", rod, Rod, "jaxrod.Rod")
    _checks.instance("stability", "moduli", moduli, Moduli, "jaxrod.Moduli")
    if spin is not None:
        spin = _checks.boolean("stability", "spin", spin)
    if spin is None:
        try:
            spin = has_spin_symmetry(moduli)
        except (jax.errors.ConcretizationTypeError, jax.errors.TracerArrayConversionError) as e:
            raise ValueError(
                "stability: inside jit/vmap pass spin=True/False explicitly (it decides the static "
                "number of zero modes)."
            ) from e
    return _stability(rod, moduli, bool(spin))


@eqx.filter_jit
def _stability(rod: Rod, moduli: Moduli, spin: bool) -> Stability:
    Hr, Qc, Qz, res, labels = _reduced_hessian(rod, moduli, spin)
    w, V = jnp.linalg.eigh(Hr)
    modes = (Qc @ V).T
    zm = ZeroModes(count=len(labels), labels=labels, residuals=res, basis=Qz.T)
    return Stability(
        eigenvalues=w,
        modes=modes,
        zero_modes=zm,
        n_points=rod.X.shape[-2],
        n_triads=rod.D.shape[-3],
    )


def lowest_eigenvalue(rod: Rod, moduli: Moduli, *, spin: bool) -> Float[Array, ""]:
    """The smallest eigenvalue of the reduced Hessian (no eigenvectors; cheaper than `stability`)."""
    Hr = _reduced_hessian(rod, moduli, spin)[0]
    return jnp.linalg.eigvalsh(Hr)[0]


def fourier_mode(rod: Rod, dX: Float[Array, "M 3"], max_mode: int | None = None) -> int:
    """Dominant Fourier mode number m of a ring perturbation: the harmonic e^{imθ} with the largest
    amplitude |Σₖ δXₖ·e_z e^{−imθₖ}| of the out-of-plane displacement, θₖ the angle of the point
    `rod.X[k]` about the z axis (so the points need not be equally spaced). Modes m = 0 … `max_mode`
    (default M/2) are compared."""
    _checks.instance("fourier_mode", "rod", rod, Rod, "jaxrod.Rod")
    _checks.point_array("fourier_mode", "dX", dX, rod.X.shape[0])
    X = np.asarray(rod.X)
    theta = np.arctan2(X[:, 1], X[:, 0])
    z = np.asarray(dX)[:, 2]
    ms = np.arange((X.shape[0] // 2 if max_mode is None else max_mode) + 1)
    amp = np.abs(np.exp(-1j * np.outer(ms, theta)) @ z)
    return int(ms[np.argmax(amp)])


class MichellThreshold(eqx.Module):
    """Result of `michell_threshold`: the excess twist (turns) at which the discrete ring loses
    stability, the Fourier `mode` that goes unstable, the analytic `michell_twist` for that mode, and
    the scan that bracketed it (`kappa3`, `excess`, `lowest`)."""

    excess_twist: float
    mode: int
    analytic: float
    excess: np.ndarray
    lowest: np.ndarray


@eqx.filter_jit
def _scan(rod0: Rod, moduli: Moduli, kappa3, spin: bool, tol):
    def one(k3):
        m = eqx.tree_at(lambda mm: mm.kappa, moduli, moduli.kappa.at[2].set(k3))
        r = relax(rod0, m, tol=tol, max_steps=60)
        return lowest_eigenvalue(r, m, spin=spin)

    return jax.vmap(one)(kappa3)


def michell_scan(rod0: Rod, moduli: Moduli, kappa3: Float[Array, " B"], *, spin: bool, tol=1e-11):
    """Lowest Hessian eigenvalue of the relaxed circular ring for each intrinsic twist in `kappa3`, in
    one jitted, vmapped call (compiled once per shape). `rod0` is the starting (flat, twisted) ring;
    `moduli.kappa[2]` is replaced by each entry of `kappa3`. Returns `(B,)`."""
    _checks.instance("michell_scan", "rod0", rod0, Rod, "jaxrod.Rod")
    _checks.instance("michell_scan", "moduli", moduli, Moduli, "jaxrod.Moduli")
    kappa3 = _checks.float_array("michell_scan", "kappa3", kappa3, rod0.X.dtype)
    if kappa3.ndim != 1:
        raise ValueError(f"michell_scan: kappa3 must be 1-D (B,); got shape {kappa3.shape}.")
    spin = _checks.boolean("michell_scan", "spin", spin)
    tol = _checks.real("michell_scan", "tol", tol, positive=True)
    return _scan(rod0, moduli, kappa3, spin, tol)


def michell_threshold(
    n: int,
    radius: float,
    a: float,
    a3: float,
    b: float,
    *,
    twist: int = 0,
    batch: int = 8,
    rounds: int = 3,
    width: float = 0.15,
    center: float | None = None,
) -> MichellThreshold:
    """Michell threshold of the discrete unconstrained ring (n triads, a₁ = a₂ = a, b₁ = b₂ = b₃ = b).

    The excess twist Tw − κ₃R is varied through the intrinsic twist κ₃ at the integer `twist` (the
    energy depends on K₃ − κ₃ only, eq. 70 generalized). The default `twist=0` keeps the triads
    untwisted (K₃ ≈ 0) and puts the whole excess into κ₃, which keeps the per-link twist K₃Δs small:
    with `twist=3` and n ≤ 40 the O(Δs²) error is large and a spurious grid-scale twisting instability
    appears. For each value the circular equilibrium is found by `relax` from the flat ring and the
    lowest eigenvalue of the reduced Hessian is computed, a batch of `batch` values per jitted,
    vmapped call (`michell_scan`). The first batch spans ±`width` (relative) around `center` (default
    `analytic.michell_twist(a, a3, 2)`), moved down or up until it holds the first stable → unstable
    crossing; each further round rescans the bracket of the sign change,
    and the threshold is the root of the linear interpolant in the final bracket.

    **Returns:** a `MichellThreshold`.

    **Raises:** `RuntimeError` if no sign change is found after moving the window 8 times.
    """
    where = "michell_threshold"
    n = _checks.integer(where, "n (triads)", n, 3)
    radius = _checks.real(where, "radius", radius, positive=True)
    a, a3, b = (_checks.real(where, k, v, positive=True) for k, v in (("a", a), ("a3", a3), ("b", b)))
    twist = _checks.integer(where, "twist", twist)
    batch = _checks.integer(where, "batch", batch, 3)
    rounds = _checks.integer(where, "rounds", rounds, 1)
    width = _checks.real(
        where, "width (relative half-width of the first window)", width, positive=True, below=1
    )
    if center is not None:
        center = _checks.real(where, "center", center, positive=True)
    moduli = Moduli(a=(a, a, a3), b=b)
    rod0 = ring(n, radius, twist)
    spin = has_spin_symmetry(moduli)
    target = analytic.michell_twist(a, a3, 2) if center is None else float(center)
    lo, hi = target * (1 - width), target * (1 + width)
    to_k3 = lambda ex: (twist - ex) / radius
    scan = lambda ex: np.asarray(michell_scan(rod0, moduli, jnp.asarray(to_k3(ex)), spin=spin))
    # Bracket the first stable -> unstable crossing, moving the window if it lies outside.
    for _ in range(8):
        ex = np.linspace(lo, hi, batch)
        lam = scan(ex)
        if lam[0] < 0:
            lo, hi = lo - (hi - lo), lo
        elif np.all(lam >= 0):
            lo, hi = hi, hi + (hi - lo)
        else:
            break
    else:
        raise RuntimeError(
            f"michell_threshold: no stable→unstable crossing found near excess twist {target:.4g} "
            f"(last window [{lo:.4g}, {hi:.4g}], lowest eigenvalues {lam})."
        )
    for r in range(rounds):
        if r:
            ex = np.linspace(lo, hi, batch)
            lam = scan(ex)
        i = int(np.flatnonzero(lam < 0)[0])
        lo, hi = ex[i - 1], ex[i]
        lam_lo, lam_hi = lam[i - 1], lam[i]
    thr = lo + (hi - lo) * lam_lo / (lam_lo - lam_hi)
    # Identify the unstable mode just past the threshold.
    m = eqx.tree_at(lambda mm: mm.kappa, moduli, moduli.kappa.at[2].set(to_k3(hi)))
    st = stability(relax(rod0, m), m, spin=spin)
    dX, _ = st.mode(0)
    mode = fourier_mode(rod0, dX)
    return MichellThreshold(
        excess_twist=float(thr),
        mode=mode,
        analytic=analytic.michell_twist(a, a3, max(mode, 2)),
        excess=ex,
        lowest=lam,
    )
