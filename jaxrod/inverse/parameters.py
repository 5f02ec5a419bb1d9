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
import numpy as np

from .. import _checks
from ..rod.rod import Rod
from ..scene import Scene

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
    """`ValueError` unless `name` names a parameter of this scene (`TypeError` unless it is a string)."""
    if not isinstance(name, str):
        raise TypeError(f"{where}: a parameter name must be a string; got {_checks.show(name)}.")
    if name not in NAMES:
        raise ValueError(f"{where}: unknown parameter {name!r}; accepted names: {', '.join(NAMES)}.")
    if name in _FLUID:
        kind = type(scene.fluid).__name__
        if kind not in _FLUID[name]:
            raise ValueError(
                f"{where}: parameter {name!r} belongs to {' or '.join(_FLUID[name])} scenes; this scene's "
                f"fluid is {kind}."
            )


def shape(name: str) -> tuple:
    """The shape of one (unbatched) value of parameter `name`: `(3,)` for a vector, `()` otherwise."""
    return (3,) if name in _VECTORS else ()


def accepted(name: str) -> str:
    """What parameter `name` accepts, in words (for error messages)."""
    what = "positive, finite" if is_positive(name) else "finite"
    return f"a {what} {'vector (3 components, or one for all three)' if name in _VECTORS else 'scalar'}"


def check_value(scene: Scene, name: str, value, *, where: str = "set_parameter", batched: bool = False):
    """`value` as an array of the scene's dtype, checked for parameter `name`: its shape (`shape`, after a
    leading batch axis when `batched`), finiteness and, for moduli and fluid coefficients, positivity.

    Concrete values raise `ValueError` (`TypeError` for non-numbers) naming the parameter, the value and
    what is accepted, and for a batch the first bad member; traced values are checked inside `jit` with
    `eqx.error_if`."""
    if name == "rod":
        raise ValueError(f"{where}: 'rod' takes a jaxrod.Rod, not an array.")
    dtype = scene.rod.X.dtype
    v = _checks.float_array(where, name, value, dtype)
    lead = v.shape[:1] if batched else ()
    want = shape(name)
    ok = v.shape[len(lead) :] == want or (name in _VECTORS and v.shape[len(lead) :] in ((), (1,)))
    if batched and v.ndim == 0:
        raise ValueError(
            f"{where}: batch[{name!r}] needs a leading batch axis; got the scalar {_checks.show(v)}."
        )
    if not ok:
        per = "each member's value" if batched else "the value"
        raise ValueError(
            f"{where}: parameter {name!r} takes {accepted(name)}; {per} has shape "
            f"{v.shape[len(lead) :]} (got {_checks.show(value)})."
        )
    positive = is_positive(name)
    bad = ~jnp.isfinite(v) | ((v <= 0) if positive else False)
    if _checks.is_traced(v):
        return _checks.traced_check(v, jnp.any(bad), f"{where}: parameter {name!r} must be {accepted(name)}.")
    bad = np.asarray(bad)
    if np.any(bad):
        if batched:
            i = int(np.argwhere(bad)[0][0])
            raise ValueError(
                f"{where}: batch[{name!r}] member {i} is {_checks.show(np.asarray(v)[i])}; parameter "
                f"{name!r} must be {accepted(name)}."
            )
        raise ValueError(f"{where}: parameter {name!r} must be {accepted(name)}; got {_checks.show(value)}.")
    return v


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
    """`scene` with parameter `name` replaced by `value` (converted to the scene's dtype).

    The value goes through the checks of the constructors (`check_value`): a vector parameter takes 3
    components or one for all three, a component a scalar; moduli a, b and the fluid coefficients must
    be positive and finite, κ finite. Concrete values raise `ValueError` naming the parameter; traced
    values (inside `jit`) are checked with `eqx.error_if`. `"rod"` takes a `jaxrod.Rod` of the scene's
    rod's shape and kind."""
    check_name(scene, name, where="set_parameter")
    if name == "rod":
        _checks.instance("set_parameter", "the value of 'rod'", value, Rod, "jaxrod.Rod")
        old = scene.rod
        if value.X.shape != old.X.shape or value.D.shape != old.D.shape or value.closed != old.closed:
            kind = lambda r: "closed" if r.closed else "open"
            raise ValueError(
                f"set_parameter: the new rod must have the scene's layout ({kind(old)}, X {old.X.shape}, "
                f"D {old.D.shape}); got {kind(value)}, X {value.X.shape}, D {value.D.shape}."
            )
        return _set(scene, name, value)
    return _set(scene, name, check_value(scene, name, value))


def _set(scene: Scene, name: str, value) -> Scene:
    """`set_parameter` without the checks: for values already checked (`jaxrod.ensemble`'s batches) or
    positive by construction (`jaxrod.fit`'s exp of log-parameters)."""
    if name == "rod":
        return eqx.tree_at(lambda s: s.rod, scene, value)
    if name in _FLUID:
        old = getattr(scene.fluid, name)
        return eqx.tree_at(lambda s: getattr(s.fluid, name), scene, jnp.asarray(value, old.dtype))
    vec, idx = _component(name)
    old = getattr(scene.moduli, vec)
    value = jnp.asarray(value, old.dtype)
    if idx is None:
        new = jnp.broadcast_to(value, old.shape)
    elif isinstance(idx, tuple):
        new = old.at[..., 0].set(value).at[..., 1].set(value)
    else:
        new = old.at[..., idx].set(value)
    return eqx.tree_at(lambda s: getattr(s.moduli, vec), scene, new)
