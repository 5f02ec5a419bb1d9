"""The discrete rod (eq. 90) and its moduli (eq. 70), with constructors for rings, straight rods and
helices.

**Layout.** Triads sit at integer nodes s_k = kΔs, centerline points at half-integer nodes.

* Closed rod (`closed=True`): M triads `D[k]` at s_k and M points `X[k] = X⁰(s_k + Δs/2)`, both periodic.
  Triad k sees the edge `X[k] − X[k−1]` (indices mod M) and the link k+½ joins triads k and k+1.
* Open rod (`closed=False`): M triads and **M + 1** points, `X[j] = X⁰(s_j − Δs/2)` for j = 0..M, so the
  rod's material is s ∈ (−Δs/2, (M − ½)Δs), both ends are centerline points, every triad k sees its own
  edge `X[k+1] − X[k]`, and the M − 1 links k+½ (k = 0..M−2) join neighbouring triads. See
  `jaxrod.energy` for the exact terms this gives at the free ends (eqs. 46 and 56).

In both cases `Rod.edges()` returns the (M, 3) edge vectors seen by the triads and `Rod.triad_points()`
the positions X(s_k) of the triads (midpoints of their edges), where couples are exchanged with a fluid.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import _checks
from .rotation import expmap, rotate_triads

_ORTHO_TOL = 1e-8  # float64; lower precisions use 100 machine epsilons


def _ortho_tol(dtype) -> float:
    return max(_ORTHO_TOL, 100 * float(np.finfo(dtype).eps))


def _is_concrete(*xs) -> bool:
    return not _checks.is_traced(*xs)


class Rod(eqx.Module):
    """Configuration of a generalized Kirchhoff rod (eq. 90): centerline points and material triads.

    **Arguments:**

    - `X`: `(M, 3)` centerline points X⁰(s_k + Δs/2) for a closed rod; `(M + 1, 3)` points
      X⁰(s_j − Δs/2), j = 0..M, for an open rod (see the module docstring).
    - `D`: `(M, 3, 3)` triads, `D[k, i]` the director Dⁱ⁺¹(s_k) (rows), orthonormal and right-handed.
    - `ds`: the reference (unstressed) spacing Δs, a positive scalar (an array leaf).
    - `closed`: static; periodic rod or open rod with free ends.

    **Raises:** `ValueError` when shapes disagree, `ds ≤ 0`, or a triad is not orthonormal and
    right-handed to 1e-8 (float64; 100 machine epsilons for lower precisions; the message names the
    node and the defect). The checks run on concrete
    values; inside `jit`/`vmap` they are skipped. Leading batch axes (a stacked ensemble) are allowed.
    """

    X: Float[Array, "*batch Mx 3"]
    D: Float[Array, "*batch M 3 3"]
    ds: Float[Array, "*batch"]
    closed: bool = eqx.field(static=True, default=True)

    def __init__(self, X, D, ds, closed: bool = True):
        X = _checks.float_array("Rod", "X", X)
        self.X = X
        self.D = _checks.float_array("Rod", "D", D, X.dtype)
        self.ds = _checks.float_array("Rod", "ds", ds, X.dtype)
        self.closed = _checks.boolean("Rod", "closed", closed)

    def __check_init__(self):
        X, D, ds = self.X, self.D, self.ds
        if X.ndim < 2 or X.shape[-1] != 3:
            raise ValueError(f"Rod: X must have shape (M, 3) or (M+1, 3); got {X.shape}.")
        if D.ndim < 3 or D.shape[-2:] != (3, 3):
            raise ValueError(f"Rod: D must have shape (M, 3, 3); got {D.shape}.")
        M = D.shape[-3]
        want = M if self.closed else M + 1
        kind = "closed" if self.closed else "open"
        if X.shape[-2] != want:
            raise ValueError(
                f"Rod: a {kind} rod with M = {M} triads needs {want} centerline points; "
                f"got X with shape {X.shape}."
            )
        if M < (3 if self.closed else 1):
            raise ValueError(f"Rod: need at least {3 if self.closed else 1} triads; got M = {M}.")
        if ds.shape not in ((), X.shape[:-2]):
            raise ValueError(
                f"Rod: ds must be a positive scalar (one spacing per rod; or one per member of a batch "
                f"{X.shape[:-2]}); got {_checks.show(ds)} (shape {ds.shape})."
            )
        if not _is_concrete(X, D, ds):
            return
        if np.any(~(np.asarray(ds) > 0)):
            raise ValueError(f"Rod: ds must be a positive spacing; got {np.asarray(ds)}.")
        _checks.finite_values("Rod", "X", X)
        _checks.finite_values("Rod", "D", D)
        tol = _ortho_tol(D.dtype)
        Dn = np.asarray(D, dtype=np.float64).reshape(-1, 3, 3)
        gram = np.einsum("kij,klj->kil", Dn, Dn) - np.eye(3)
        err = np.abs(gram).max(axis=(1, 2))
        bad = np.flatnonzero(~(err <= tol))
        if bad.size:
            k = int(bad[0])
            raise ValueError(
                f"Rod: D: triad at node {k % M} is not orthonormal: max |DᵢDⱼᵀ − δᵢⱼ| = {err[k]:.3e} "
                f"(tolerance {tol:g})."
            )
        det = np.linalg.det(Dn)
        bad = np.flatnonzero(det < 0)
        if bad.size:
            k = int(bad[0])
            raise ValueError(
                f"Rod: D: triad at node {k % M} is left-handed (det = {det[k]:.3f}); need D¹ × D² = D³."
            )

    @property
    def n_triads(self) -> int:
        """M, the number of triads."""
        return self.D.shape[-3]

    @property
    def length(self) -> Float[Array, ""]:
        """The unstressed length: M Δs (closed) or M Δs (open, material from −Δs/2 to (M−½)Δs)."""
        return self.n_triads * self.ds

    def edges(self) -> Float[Array, "M 3"]:
        """Edge vectors seen by the triads: `X[k] − X[k−1]` (closed) or `X[k+1] − X[k]` (open)."""
        if self.closed:
            return self.X - jnp.roll(self.X, 1, axis=-2)
        return self.X[..., 1:, :] - self.X[..., :-1, :]

    def triad_points(self) -> Float[Array, "M 3"]:
        """Positions X(s_k) of the triads: midpoints of the two neighbouring centerline points."""
        if self.closed:
            return 0.5 * (self.X + jnp.roll(self.X, 1, axis=-2))
        return 0.5 * (self.X[..., 1:, :] + self.X[..., :-1, :])

    def link_triads(self):
        """Pairs `(D[k], D[k+1])` for the links k+½: M links (closed) or M − 1 (open)."""
        if self.closed:
            return self.D, jnp.roll(self.D, -1, axis=-3)
        return self.D[..., :-1, :, :], self.D[..., 1:, :, :]

    # --- copies: moved, turned, replaced ----------------------------------------------------------

    def replace(self, *, X=None, D=None, ds=None, closed=None) -> Rod:
        """A copy with the given fields replaced (the others kept), checked like a new `Rod`: e.g.
        `rod.replace(ds=1.01 * rod.ds)` for a pre-stretched copy. The arrays are shared, not copied
        (JAX arrays are immutable)."""
        return Rod(
            self.X if X is None else X,
            self.D if D is None else D,
            self.ds if ds is None else ds,
            closed=self.closed if closed is None else closed,
        )

    def translated(self, v) -> Rod:
        """The rod moved rigidly by the vector `v` `(3,)`: X + v, the triads unchanged."""
        v = _checks.float_array("Rod.translated", "v", v, self.X.dtype)
        if v.shape != (3,):
            raise ValueError(f"Rod.translated: v must be a vector of 3 components; got {_checks.show(v)}.")
        _checks.finite_values("Rod.translated", "v", v)
        return Rod(self.X + v, self.D, self.ds, closed=self.closed)

    def rotated(self, rotation, about=None) -> Rod:
        """The rod turned rigidly by `rotation` about the point `about` (default: the centroid of the
        centerline points, which stays in place).

        `rotation` is a rotation matrix R `(3, 3)` (orthonormal, det = +1) or a rotation vector θ `(3,)`
        (R = exp(θ×): the angle |θ| about θ/|θ|, right-handed). The points become
        X' = about + R (X − about) and each director D'ⁱ = R Dⁱ (rows: D' = D Rᵀ), so the triads stay
        orthonormal and right-handed (to round-off) and every strain of eq. (68), hence the elastic
        energy (eq. 70), is unchanged: it is invariant under rigid motions.
        """
        w = "Rod.rotated"
        dtype = self.X.dtype
        r = _checks.float_array(w, "rotation", rotation, dtype)
        if r.shape == (3,):
            _checks.finite_values(w, "rotation", r)
            R = expmap(r)
        elif r.shape == (3, 3):
            _checks.finite_values(w, "rotation", r)
            R = r
            if not _checks.is_traced(R):
                Rn = np.asarray(R, np.float64)
                err = float(np.abs(Rn @ Rn.T - np.eye(3)).max())
                if err > _ortho_tol(dtype):
                    raise ValueError(
                        f"{w}: rotation must be a rotation matrix (orthonormal) or a rotation vector (3,); "
                        f"got {_checks.show(rotation)} with max |RRᵀ − I| = {err:.3g}."
                    )
                if np.linalg.det(Rn) < 0:
                    raise ValueError(
                        f"{w}: rotation is a reflection (det = {np.linalg.det(Rn):.3g}), not a rotation; it "
                        "would make the triads left-handed. Give a rotation matrix with det = +1."
                    )
        else:
            raise ValueError(
                f"{w}: rotation must be a rotation matrix (3, 3) or a rotation vector (3,); got "
                f"{_checks.show(rotation)} (shape {tuple(r.shape)})."
            )
        if about is None:
            c = jnp.mean(self.X, axis=-2)
        else:
            c = _checks.float_array(w, "about", about, dtype)
            if c.shape != (3,):
                raise ValueError(f"{w}: about must be a point (3 components); got {_checks.show(about)}.")
            _checks.finite_values(w, "about", c)
        X = c + (self.X - c) @ R.T
        D = self.D @ R.T
        return Rod(X, D, self.ds, closed=self.closed)


class Moduli(eqx.Module):
    """Elastic moduli of eq. (70), generalized to intrinsic curvature and twist.

    The energy density is ½ Σᵢ aᵢ (Kᵢ − κᵢ)² + ½ Σᵢ bᵢ (Dⁱ·X′ − δ₃ᵢ)² (κ = 0 is exactly eq. 70).

    **Arguments:**

    - `a`: `(3,)` bend (a₁, a₂) and twist (a₃) moduli, or a scalar for a₁ = a₂ = a₃. Positive.
    - `b`: `(3,)` shear (b₁, b₂) and stretch (b₃) penalties, or a scalar. Positive.
    - `kappa`: `(3,)` intrinsic curvatures κ₁, κ₂ and intrinsic twist κ₃ (per unit reference length).

    All three are array leaves: `jax.grad`, `jax.vmap` and optax act on them, and changing them does not
    recompile. **Raises:** `ValueError` if any aᵢ or bᵢ is not positive (concrete values only).
    """

    a: Float[Array, "*batch 3"]
    b: Float[Array, "*batch 3"]
    kappa: Float[Array, "*batch 3"]

    def __init__(self, a, b, kappa=(0.0, 0.0, 0.0)):
        # Arrays passed in set the dtype; Python numbers and lists follow them.
        args = (a, b, kappa)
        a, b, kappa = (_checks.float_array("Moduli", n, v) for n, v in (("a", a), ("b", b), ("kappa", kappa)))
        typed = [v for v, given in zip((a, b, kappa), args) if hasattr(given, "dtype")]
        dtype = jnp.result_type(*typed) if typed else jnp.result_type(float)
        if not jnp.issubdtype(dtype, jnp.floating):
            dtype = jnp.result_type(float)
        out = []
        for name, v in (("a", a), ("b", b), ("kappa", kappa)):
            if v.ndim and v.shape[-1] not in (1, 3):
                raise ValueError(f"Moduli: {name} must have 3 components; got shape {v.shape}.")
            out.append(jnp.broadcast_to(v, v.shape[:-1] + (3,) if v.ndim else (3,)).astype(dtype))
        self.a, self.b, self.kappa = out

    def __check_init__(self):
        for name, v in (("a", self.a), ("b", self.b), ("kappa", self.kappa)):
            if v.shape[-1:] != (3,):
                raise ValueError(f"Moduli: {name} must have 3 components; got shape {v.shape}.")
        _checks.finite_values("Moduli", "a", self.a, positive=True)
        _checks.finite_values("Moduli", "b", self.b, positive=True)
        _checks.finite_values("Moduli", "kappa", self.kappa)


# --------------------------------------------------------------------------------------------------
# Constructors
# --------------------------------------------------------------------------------------------------


def _host(dtype):
    """The NumPy dtype that `dtype` (or JAX's default float, when `None`) builds on: the rods of `ring`,
    `straight` and `helix` are computed on the host in it (in JAX, op by op, each operation compiled a
    small program: ~50 of them for a preset's rods, `scripts/bench/bench_compile.py`)."""
    return np.dtype(jnp.result_type(float) if dtype is None else dtype)


def _frame_about(t, u, angle):
    """Right-handed triad with D³ = t and D¹ = cos(angle) u + sin(angle) (t × u); rows D¹, D², D³
    (NumPy arrays)."""
    v = np.cross(t, u)
    d1 = np.cos(angle)[..., None] * u + np.sin(angle)[..., None] * v
    d2 = np.cross(t, d1)
    return np.stack([d1, d2, t], axis=-2)


def _minimal_rotation(D, t_new):
    """Rotate each triad by the smallest rotation taking its D³ onto the unit vector `t_new` (NumPy
    arrays; `rotate_triads` computes concrete arrays in NumPy)."""
    t_old = D[..., 2, :]
    axis = np.cross(t_old, t_new)
    s = np.linalg.norm(axis, axis=-1)
    c = np.sum(t_old * t_new, axis=-1)
    angle = np.arctan2(s, c)
    safe = np.where(s > 0, s, 1.0)
    theta = np.where((s > 0)[..., None], axis / safe[..., None] * angle[..., None], 0.0).astype(D.dtype)
    return np.asarray(rotate_triads(D, theta))


def _perturbation_pairs(perturbation):
    """`[(mode, amplitude), ...]` from one pair or a sequence of pairs."""
    bad = TypeError(
        f"ring: perturbation must be a (mode, amplitude) pair or a sequence of such pairs; got "
        f"{_checks.show(perturbation)}."
    )
    try:
        if len(perturbation) == 2 and np.ndim(perturbation[0]) == 0:
            return [tuple(perturbation)]
        pairs = [tuple(p) for p in perturbation]
    except TypeError:
        raise bad from None
    if not pairs or any(len(p) != 2 for p in pairs):
        raise bad
    return pairs


def _check_turns(where: str, name: str, turns: float, n: int) -> None:
    """`ValueError` unless `turns` turns over `n` triads turn neighbours by less than π (|turns| < n/2):
    eq. (68) sees a turn φ between neighbouring triads as sin φ/Δs, so a turn of π or more aliases to a
    smaller twist of the other sign (π itself to none)."""
    if not abs(turns) < n / 2:
        raise ValueError(
            f"{where}: {name} must be less than n/2 = {n / 2:g} turns in magnitude for n = {n} triads (a "
            f"neighbouring pair then turns by less than π; more aliases to a lower twist); got {turns:g}."
        )


def ring(n: int, radius: float, twist: int, *, perturbation=None, dtype=None) -> Rod:
    """A closed circular rod of `n` triads in the xy-plane, counter-clockwise about +z.

    Centerline points X[k] = R(cos θ, sin θ, 0) at θ = (k + ½)·2π/n; triads at θ_k = 2πk/n with D³ the
    tangent t = (−sin θ_k, cos θ_k, 0) and D¹ = cos ψ_k r + sin ψ_k (t × r), r the outward radial
    direction and ψ_k = 2π·twist·k/n: `twist` full right-handed turns of D¹ about D³ per loop, so the
    continuum twist is K₃ = twist/R. Δs = 2πR/n.

    **Arguments:**

    - `n`: number of triads (integer ≥ 3).
    - `radius`: R > 0.
    - `twist`: integer number of turns (the triads must be periodic; for a non-integer excess twist use an
      intrinsic twist κ₃ in `Moduli`).
    - `perturbation`: optional `(mode, amplitude)` or a sequence of such pairs: the centerline is displaced
      out of plane by z = amplitude·cos(mode·θ); each triad is then rotated minimally so that D³ follows
      the new tangent (the twist is kept).
    - `dtype`: floating dtype of the arrays (default: JAX's default float).

    **Returns:** a closed `Rod`.
    """
    n = _checks.integer("ring", "n", n, 3)
    R = _checks.real("ring", "radius", radius, positive=True)
    twist = _checks.integer(
        "ring",
        "twist",
        twist,
        hint=" (Whole turns, so that the triads close; give a fractional excess as an intrinsic twist, "
        "Moduli(kappa=(0, 0, κ₃)).)",
    )
    _check_turns("ring", "twist", twist, n)
    dtype = _checks.float_dtype("ring", dtype)
    k = np.arange(n)
    th_x = 2 * np.pi * (k + 0.5) / n
    th_d = 2 * np.pi * k / n
    X = np.stack([R * np.cos(th_x), R * np.sin(th_x), np.zeros(n)], -1)
    r = np.stack([np.cos(th_d), np.sin(th_d), np.zeros(n)], -1)
    t = np.stack([-np.sin(th_d), np.cos(th_d), np.zeros(n)], -1)
    h = _host(dtype)
    D = _frame_about(t.astype(h), r.astype(h), (twist * th_d).astype(h))
    X = X.astype(h)
    if perturbation is not None:
        pairs = _perturbation_pairs(perturbation)
        z = np.zeros(n)
        dz = np.zeros(n)  # dz/dθ at the triads, for the tangent
        for mode, amp in pairs:
            mode = _checks.integer("ring", "perturbation mode", mode, 1)
            if mode > (n - 1) // 2:
                raise ValueError(
                    f"ring: perturbation mode must be an integer in [1, {(n - 1) // 2}]; got {mode}. "
                    f"(n = {n} triads resolve the modes below n/2; a higher mode aliases to a lower one.)"
                )
            amp = _checks.real("ring", "perturbation amplitude", amp)
            z = z + amp * np.cos(mode * th_x)
            dz = dz - amp * mode * np.sin(mode * th_d)
        X[:, 2] = z
        tan = R * t + np.array([0.0, 0.0, 1.0]) * dz[:, None]
        tan = tan / np.linalg.norm(tan, axis=-1, keepdims=True)
        D = _minimal_rotation(D, tan.astype(h))
    return Rod(
        jnp.asarray(X, dtype), jnp.asarray(D, dtype), jnp.asarray(2 * np.pi * R / n, dtype), closed=True
    )


def straight(n: int, length: float, *, twist: float = 0.0, dtype=None) -> Rod:
    """An open straight rod along +z with `n` triads, Δs = length/n.

    Points X[j] = (0, 0, jΔs), j = 0..n, so the rod spans z ∈ [0, length]; triads at z = (k + ½)Δs
    with D³ = e_z and D¹ = (cos ψ_k, sin ψ_k, 0), ψ_k = 2π·twist·(k + ½)/n
    (`twist` turns over the length, any real number for an open rod).
    """
    n = _checks.integer("straight", "n", n, 1)
    Ln = _checks.real("straight", "length", length, positive=True)
    twist = _checks.real("straight", "twist", twist)
    _check_turns("straight", "twist", twist, n)
    dtype = _checks.float_dtype("straight", dtype)
    ds = Ln / n
    j = np.arange(n + 1)
    X = np.stack([np.zeros(n + 1), np.zeros(n + 1), j * ds], -1)
    psi = 2 * np.pi * float(twist) * (np.arange(n) + 0.5) / n
    t = np.tile([0.0, 0.0, 1.0], (n, 1))
    u = np.tile([1.0, 0.0, 0.0], (n, 1))
    h = _host(dtype)
    D = _frame_about(t.astype(h), u.astype(h), psi.astype(h))
    return Rod(jnp.asarray(X, dtype), jnp.asarray(D, dtype), jnp.asarray(ds, dtype), closed=False)


def helix(
    n: int, radius: float, pitch: float, length: float, *, dtype=None, natural: bool = False
) -> Rod | tuple[Rod, Float[Array, " 3"]]:
    """An open rod of `n` triads lying on the helix (r cos φ, r sin φ, c φ), c = pitch/(2π), Δs = length/n.

    A right-handed helix has pitch > 0 (pitch = 0 winds the rod on a circle).

    **`natural=False`** (default): the points X[j] sit on the helix at arclength s = jΔs (j = 0..n) and
    the triads at the edge midpoints are the Frenet frames D¹ = normal, D² = binormal, D³ = tangent, so
    the continuum curvatures are K = (0, κ, τ) with κ = r/(r² + c²) and τ = c/(r² + c²)
    (`jaxrod.analytic.helix_curvatures`). Returns the `Rod`.

    **`natural=True`**: a helix that is exactly stress-free in the discrete energy (eq. 70), for a rod
    whose rest shape is this helix. Returns `(rod, kappa)`; give `kappa` to the moduli,
    `jaxrod.Moduli(a, b, kappa)`, since a rod's intrinsic curvature and twist live there. Here the points
    sit on the helix at equal angles δ chosen so that every chord |X[j+1] − X[j]| is exactly Δs, each
    triad has D³ along its chord and D¹ the inward normal (perpendicular to the chord), so the
    shear/stretch strains are Γ = (0, 0, 1) exactly; the helix's screw symmetry maps every triad onto the
    next by the same rotation, so the curvatures of eq. (68) are one vector on every link, and
    `kappa` = that vector makes the bending term zero too: E = 0, every force and couple vanishes (to
    round-off), whatever a and b. `kappa` equals (0, κ, τ) of the continuum helix to O(Δs²): it is
    the discrete rest state of that helix (the CLI's `natural = true`, which uses the continuum
    (0, κ, τ), leaves an O(Δs²) residual stress).

    **Raises:** `ValueError` for n < 1, radius ≤ 0, length ≤ 0, a non-finite pitch, or a helix too
    coarse for its triads (neighbouring triads turning by π or more, Δs √(κ² + τ²) ≥ π, which eq. (68)
    cannot tell from a smaller turn).
    """
    n = _checks.integer("helix", "n", n, 1)
    r = _checks.real("helix", "radius", radius, positive=True)
    Ln = _checks.real("helix", "length", length, positive=True)
    c = _checks.real("helix", "pitch", pitch) / (2 * np.pi)
    natural = _checks.boolean("helix", "natural", natural)
    dtype = _checks.float_dtype("helix", dtype)
    ds = Ln / n
    w = np.sqrt(r * r + c * c)
    if not ds / w < np.pi:
        raise ValueError(
            f"helix: n must resolve the helix: its triads turn by Δs√(κ² + τ²) = {ds / w:.3g} rad ≥ π "
            f"between neighbours (Δs = length/n = {ds:.3g}); got n = {n}. Use n > {int(Ln / (np.pi * w))}."
        )
    if not natural:
        phi_x = np.arange(n + 1) * ds / w
        phi_d = (np.arange(n) + 0.5) * ds / w
        X = np.stack([r * np.cos(phi_x), r * np.sin(phi_x), c * phi_x], -1)
        t = np.stack([-r * np.sin(phi_d), r * np.cos(phi_d), c * np.ones(n)], -1) / w
        nrm = np.stack([-np.cos(phi_d), -np.sin(phi_d), np.zeros(n)], -1)
        bnm = np.cross(t, nrm)
        D = np.stack([nrm, bnm, t], axis=-2)
        return Rod(jnp.asarray(X, dtype), jnp.asarray(D, dtype), jnp.asarray(ds, dtype), closed=False)
    # δ with chord² = 4r² sin²(δ/2) + c²δ² = Δs²: increasing in δ on (0, π], Newton from the arc's δ
    # (the chord is shorter than the arc, so δ grows; a few steps reach round-off).
    delta = ds / w
    for _ in range(50):
        f = 4 * r * r * np.sin(delta / 2) ** 2 + c * c * delta * delta - ds * ds
        step = f / (2 * r * r * np.sin(delta) + 2 * c * c * delta)
        delta -= step
        if abs(step) <= 1e-16 * delta:
            break
    # n + 1 triads: the extra one, which the helix would have next, gives the link of a rod of one triad
    phi_x = np.arange(n + 2) * delta
    phi_d = (np.arange(n + 1) + 0.5) * delta
    X = np.stack([r * np.cos(phi_x), r * np.sin(phi_x), c * phi_x], -1)
    chord = X[1:] - X[:-1]
    t = chord / np.linalg.norm(chord, axis=-1, keepdims=True)
    nrm = np.stack([-np.cos(phi_d), -np.sin(phi_d), np.zeros(n + 1)], -1)  # ⟂ the chord (no radial part)
    D = np.stack([nrm, np.cross(t, nrm), t], axis=-2)
    # eq. (68) on the first link; every link has the same, by the screw symmetry. (i, j, k) cyclic.
    kappa = np.array(
        [D[1, (i + 1) % 3] @ D[0, (i + 2) % 3] - D[0, (i + 1) % 3] @ D[1, (i + 2) % 3] for i in range(3)]
    )
    kappa = kappa / (2 * ds)
    rod = Rod(jnp.asarray(X[: n + 1], dtype), jnp.asarray(D[:n], dtype), jnp.asarray(ds, dtype), closed=False)
    return rod, jnp.asarray(kappa, dtype)
