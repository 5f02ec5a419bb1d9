"""Named physical parameters of a `Scene`: the vocabulary shared by `jaxrod.fit` and `jaxrod.ensemble`.

| name | what | shape | positive |
|---|---|---|---|
| `"a"`, `"b"`, `"kappa"` | the vectors (a₁, a₂, a₃), (b₁, b₂, b₃), (κ₁, κ₂, κ₃) of eq. (70) | `(3,)` | a, b |
| `"a1"`, `"a2"`, `"a3"`, `"b1"`, … `"kappa3"` | one component | `()` | a, b |
| `"a12"`, `"b12"` | a₁ = a₂ (bend) or b₁ = b₂ (shear) tied: one value sets both | `()` | yes |
| `"mu"`, `"rho"` | the fluid's viscosity and density (`Stokes`, `NavierStokes`) | `()` | yes |
| `"drag"`, `"rotational_drag"` | the `Dry` drag coefficients | `()` | yes |
| `"rod"` | the initial configuration (a `jaxrod.Rod`) | — | — |

`get_parameter(scene, name)` reads one (for a tied pair, the mean of the two); `set_parameter(scene, name,
value)` returns the scene with it replaced (`eqx.tree_at`, so it works on traced values inside `jit`, `grad`
and `vmap`). The moduli a, b and the fluid coefficients are positive: `jaxrod.fit` optimizes their logarithms.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .rod import Rod
from .scene import Scene

_VECTORS = ("a", "b", "kappa")
_FLUID = {"mu": ("Stokes", "NavierStokes"), "rho": ("NavierStokes",), "drag": ("Dry",)}
_FLUID["rotational_drag"] = ("Dry",)


def _component(name: str):
    """("a", 2) for "a3"; ("a", (0, 1)) for "a12"; ("a", None) for "a"."""
    for vec in _VECTORS:
        if name == vec:
            return vec, None
        if name.startswith(vec) and name[len(vec) :] in ("1", "2", "3"):
            return vec, int(name[len(vec) :]) - 1
    if name in ("a12", "b12"):
        return name[0], (0, 1)
    return None


NAMES = (
    "a", "b", "kappa", "a1", "a2", "a3", "b1", "b2", "b3", "kappa1", "kappa2", "kappa3", "a12", "b12",
    "mu", "rho", "drag", "rotational_drag", "rod",
)  # fmt: skip
"""Every accepted parameter name (see the module docstring)."""


def check_name(scene: Scene, name: str, *, where: str = "parameter") -> None:
    """`ValueError` unless `name` names a parameter of this scene."""
    if name not in NAMES:
        raise ValueError(f"{where}: unknown parameter {name!r}; accepted names: {', '.join(NAMES)}.")
    if name in _FLUID:
        kind = type(scene.fluid).__name__
        if kind not in _FLUID[name]:
            raise ValueError(
                f"{where}: parameter {name!r} belongs to {' or '.join(_FLUID[name])} scenes; this scene's "
                f"fluid is {kind}."
            )


def is_positive(name: str) -> bool:
    """Whether the parameter must stay positive (moduli a, b and the fluid coefficients)."""
    comp = _component(name)
    return name in _FLUID or (comp is not None and comp[0] in ("a", "b"))


def get_parameter(scene: Scene, name: str):
    """The value of parameter `name` of `scene` (see the module table)."""
    check_name(scene, name, where="get_parameter")
    if name == "rod":
        return scene.rod
    if name in _FLUID:
        return getattr(scene.fluid, name)
    vec, idx = _component(name)
    v = getattr(scene.moduli, vec)
    if idx is None:
        return v
    if isinstance(idx, tuple):
        return 0.5 * (v[..., 0] + v[..., 1])
    return v[..., idx]


def set_parameter(scene: Scene, name: str, value) -> Scene:
    """`scene` with parameter `name` replaced by `value` (same dtype as the scene's arrays)."""
    check_name(scene, name, where="set_parameter")
    if name == "rod":
        if not isinstance(value, Rod):
            raise ValueError(f"set_parameter: 'rod' takes a jaxrod.Rod; got {type(value).__name__}.")
        return eqx.tree_at(lambda s: s.rod, scene, value)
    if name in _FLUID:
        old = getattr(scene.fluid, name)
        return eqx.tree_at(lambda s: getattr(s.fluid, name), scene, jnp.asarray(value, old.dtype))
    vec, idx = _component(name)
    old = getattr(scene.moduli, vec)
    value = jnp.asarray(value, old.dtype)
    if idx is None:
        new = jnp.broadcast_to(value, old.shape) if value.ndim == 0 else value
    elif isinstance(idx, tuple):
        new = old.at[..., 0].set(value).at[..., 1].set(value)
    else:
        new = old.at[..., idx].set(value)
    return eqx.tree_at(lambda s: getattr(s.moduli, vec), scene, new)
