"""The time-step limit of the explicit schemes of `jaxrod.step`, and the check `simulate` makes.

The elastic forces and couples are explicit in every scheme, so Δt is bounded by the fastest rod mode.
`stable_dt(scene)` estimates that bound; `scripts/stability_limits.py` measures it by bisection (growth
of a 10⁻⁷ perturbation over 400 steps) and the README compares the two.

**Derivation.** Linearize the rod about a smooth state. The stiffest modes are shear/stretch waves
(modulus b) and bend/twist waves (modulus a) along the rod, of wavenumber q. Per unit length their
stiffness is b q² and a q⁴ (eq. 70: E = ½ Σ bᵢ(Γᵢ − δ₃ᵢ)² Δs + ½ Σ aᵢ Kᵢ² Δs, with Γ and K differences of
X and of the triads over Δs).

- **`Dry`** (gradient flow, U = −∂E/∂X/(ζΔs), Ω = −τ/(ζ_r Δs)). The rates are real and negative; the
  largest belongs to the node-alternating mode q = π/Δs. On the discrete energy the shear/stretch
  Hessian of that mode is 4b/Δs per node for translation, coupled to the triad rotations through Γ
  (Hessian bΔs per triad: together the rate 4b/(ζΔs²) + b/ζ_r), and the bend/twist Hessian of the
  alternating rotation is 4a/Δs per triad (rate 4a/(ζ_rΔs²)); the two families decouple at that mode, so

      λ_max = max(4 b/(ζ Δs²) + b/ζ_r, 4 a/(ζ_r Δs²))     (b = max bᵢ, a = max aᵢ).

  The explicit midpoint rule is stable on the negative real axis for λΔt ≤ 2: Δt* = 2/λ_max.
- **`Stokes`**. The rate of a mode is its stiffness times the mobility of the regularized line force,
  m(q) ≈ ĝ(qc)·(log term)/(4πμ), which the delta of width c cuts off for q ≳ 1/c. The fastest rate,
  b q² m(q) at q ~ 1/c, is therefore independent of Δs (for Δs ≲ c) and scales as b/(μc²); the bend
  term a q⁴ m(q) would scale as a/(μc⁴), but the bisection sees no dependence on a (a = 0.3 and 3 give
  the same limit), so it is left out:

      λ_max ≈ C_b b/(μ c²),   Δt* = 2/λ_max = 2μc²/(C_b b),

  with C_b a property of the kernel, fitted to the bisection of `scripts/stability_limits.py` (Peskin
  4-point kernel, `STOKES_CB`).
- **`NavierStokes`**. Without viscous damping at the grid scale (ρc²/μ ≫ Δt) the fast modes are
  oscillations: stiffness b q² against the fluid mass ρ/q² carried by a line of width ~c, frequency
  ω ~ √(b/ρ)/c² at q ~ 1/c. The midpoint IB scheme is stable for ωΔt below a constant:

      Δt* = C_ns c² √(ρ/b)       (C_ns fitted, `NS_C`).

`stable_dt` returns Δt*; the measured limits lie within the tolerances stated next to the constants.
Δt* is the *linear* limit about a smooth ring. Far into a nonlinear run it can be lower: a twisted ring
in Stokes at n = 48 (c = h) blew up at 0.8 Δt* after buckling strongly (`scripts/bench_accuracy.py`),
so the warning suggests 0.5 Δt*.
"""

from __future__ import annotations

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import _checks
from .rod import _is_concrete
from .scene import Dry, NavierStokes, Scene, Stokes
from .step import State, step

# Fitted to scripts/stability_limits.py (Peskin 4-point kernel, c = h and c = 2h; b from 5.4 to 5400,
# a from 0.3 to 3, Δs/h from 0.26 to 1.05, μ 0.01 and 0.1; see scripts/results/stability_limits.json).
# Measured limit / estimate over those cases: Stokes 1.00-1.13 (the limit falls as c^2.1 from n = 16 to
# 32 at c = h, so far finer grids may sit a few per cent below the estimate), NS 1.01-1.05, Dry
# (derived, not fitted) 0.99-1.01.
STOKES_CB = 0.0196
NS_C = 10.0


class StabilityWarning(UserWarning):
    """Δt above the estimated stability limit of the explicit scheme (`jaxrod.stable_dt`)."""


def _max(x) -> float:
    return float(np.max(np.asarray(x)))


def _min(x) -> float:
    return float(np.min(np.asarray(x)))


def _leaves(scene):
    """The parameters `stable_dt` reads."""
    m, fl = scene.moduli, scene.fluid
    names = ("mu", "rho", "drag", "rotational_drag")
    return [m.a, m.b, scene.rod.ds] + [getattr(fl, k) for k in names if hasattr(fl, k)]


def stable_dt(scene) -> float:
    """The estimated largest stable Δt of the explicit step of `scene` (module docstring).

    Uses the largest of the moduli aᵢ and bᵢ and, for batched parameters, the most restrictive member.
    **Raises:** `ValueError` when the parameters are traced (inside `jit`/`grad`): call it outside.
    """
    _checks.instance("stable_dt", "scene", scene, Scene, "jaxrod.Scene")
    if not _is_concrete(*_leaves(scene)):
        raise ValueError("stable_dt: needs concrete parameters; call it outside jit/grad/vmap.")
    fl = scene.fluid
    a, b = _max(scene.moduli.a), _max(scene.moduli.b)
    if isinstance(fl, Dry):
        ds, zeta, zeta_r = _min(scene.rod.ds), _min(fl.drag), _min(fl.rotational_drag)
        return 2.0 / max(4 * b / (zeta * ds**2) + b / zeta_r, 4 * a / (zeta_r * ds**2))
    c = fl.delta.width
    if isinstance(fl, Stokes):
        return 2.0 * _min(fl.mu) * c**2 / (STOKES_CB * b)
    if isinstance(fl, NavierStokes):
        return NS_C * c**2 * math.sqrt(_min(fl.rho) / b)
    raise ValueError(f"stable_dt: unknown fluid model {type(fl).__name__}.")


def perturbation_growth(scene, dt, steps: int = 400) -> float:
    """‖X(perturbed) − X‖ / ‖perturbation‖ after `steps` steps of Δt from `scene.rod` and from it plus a
    random perturbation of 10⁻⁷Δs: the measure of stability of `scripts/stability_limits.py` (stable when
    below 10³, i.e. an amplification per step below 1.017 over 400 steps)."""
    return float(_growth(scene, jnp.asarray(dt, scene.rod.X.dtype), int(steps)))


@eqx.filter_jit
def _growth(scene, dt, steps: int):
    rod = scene.rod
    noise = 1e-7 * rod.ds * jax.random.normal(jax.random.PRNGKey(0), rod.X.shape, rod.X.dtype)

    def run(X):
        s0 = State(eqx.tree_at(lambda r: r.X, rod, X), scene.u)
        return jax.lax.fori_loop(0, steps, lambda i, s: step(scene, s, dt), s0).rod.X

    d = run(rod.X + noise) - run(rod.X)
    return jnp.sqrt(jnp.sum(d**2) / jnp.sum(noise**2))


CHECKS = ("warn", "raise", "off")


def check_dt(scene, dt, check: str = "warn", where: str = "simulate", *, explicit: bool = True):
    """Compare `dt` with `stable_dt(scene)`: above it, warn (`StabilityWarning`) or raise (`ValueError`)
    with the suggested Δt, by `check` ∈ {"warn", "raise", "off"}. `explicit=False` (an adaptive method)
    only validates `check`. Returns the estimate (None when skipped: `check="off"`, not explicit, or
    traced parameters)."""
    _checks.choice(where, "check_dt", check, CHECKS)
    if check == "off" or not explicit or not _is_concrete(*_leaves(scene)):
        return None
    est = stable_dt(scene)
    if dt > est:
        msg = (
            f"{where}: dt = {dt:g} is above the estimated stability limit {est:.3g} of the explicit "
            f"{scene.kind} step (jaxrod.stable_dt); the run will likely blow up. Suggested: "
            f"dt <= {0.5 * est:.3g} (or check_dt='off' to silence this)."
            + (
                " For a stiff Stokes or Dry scene, method='rkc' takes steps of any dt (jaxrod.chebyshev)."
                if scene.kind in ("stokes", "dry")
                else ""
            )
        )
        if check == "raise":
            raise ValueError(msg)
        warnings.warn(msg, StabilityWarning, stacklevel=3)
    return est
