"""Named physical parameters of a `Scene`: the vocabulary shared by `jaxrod.fit` and `jaxrod.ensemble`.

| name | what | shape | positive |
|---|---|---|---|
| `"a"`, `"b"`, `"kappa"` | the vectors (a₁, a₂, a₃), (b₁, b₂, b₃), (κ₁, κ₂, κ₃) of eq. (70) | `(3,)` | a, b |
| `"a1"`, `"a2"`, `"a3"`, `"b1"`, … `"kappa3"` | one component | `()` | a, b |
| `"a12"`, `"b12"` | a₁ = a₂ (bend) or b₁ = b₂ (shear) tied: one value sets both | `()` | yes |
| `"mu"`, `"rho"` | the fluid's viscosity and density (`Stokes`, `NavierStokes`) | `()` | yes |
| `"drag"`, `"rotational_drag"` | the `Dry` drag coefficients | `()` | yes |
| `"<field>"` | a parameter a fluid model of your own declares (`jaxrod.Parameter`) | declared | declared |
| `"rod"` | the initial configuration (a `jaxrod.Rod`; a tuple of rods for several) | — | — |
| `"moduli[i].a3"`, `"moduli[i].a"`, … | a moduli name above, for rod i alone | as above | a, b |
| `"rod[i]"` | the initial configuration of rod i (a `jaxrod.Rod`) | — | — |
| `"terms[k].stiffness"`, `"terms[k].rate"`, … | a declared parameter of term k | declared | declared |

**Several rods.** In a scene of a tuple of rods (`Scene((rod0, rod1), ...)`), `"moduli[i].<name>"`
addresses rod i's moduli alone (`"moduli[1].a12"`: the bend modulus of rod 1), following `scene.moduli[i]`;
a bare moduli name (`"a12"`) addresses every rod's together: it sets the one value on every rod, and
reads the mean over the rods (like a tied pair). `"rod[i]"` is rod i's initial configuration. In a
single-rod scene `"moduli[0].<name>"` and `"rod[0]"` are the bare names.

**Terms.** `"terms[k].<field>"` follows `scene.terms[k].<field>`: an array parameter of the k-th energy
term (`jaxrod.Tether`: `stiffness`, `rotational_stiffness`, `targets`; `jaxrod.Motor`: `rate`,
`stiffness`; `jaxrod.BodyForce`: `force`; `jaxrod.Contact`: `distance`, `stiffness` and `sharpness` when
it was given; a term of your own: every floating array field). Its shape is that of the term's value
(`()` for a stiffness, `(3,)` for a force, `(P, 3)` for targets). The fields named `stiffness`,
`rotational_stiffness`, `distance` and `sharpness` are positive; the others (a rate, a force, targets)
only finite. A concrete new value is also checked against the rods by the term's own `check` (a
`Contact` distance that its `exclude` no longer clears raises).

`get_parameter(scene, name)` reads one (for a tied pair, the mean of the two); `set_parameter(scene, name,
value)` returns the scene with it replaced (`eqx.tree_at`, so it works on traced values inside `jit`, `grad`
and `vmap`). `jaxrod.fit` optimizes the positive moduli a, b and the declared parameters with
`Parameter.fit_log` (by default the positive ones: the fluid coefficients, the terms' stiffnesses and
distances) as logarithms. `names(scene)` lists every name a scene accepts.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import _checks
from .._declare import Parameter, find, present
from ..rod.rod import Rod
from ..scene import Dry, NavierStokes, Scene, Stokes
from ..scene.fluids import AbstractFluid

_VECTORS = ("a", "b", "kappa")


def _component(name: str):
    """("a", 2) for "a3"; ("a", (0, 1)) for "a12"; ("a", None) for "a" (also for "moduli[1].a3")."""
    p = _parse(name)
    if p is None or p.kind != "moduli":
        return None
    name = p.key
    for vec in _VECTORS:
        if name == vec:
            return vec, None
        if name.startswith(vec) and name[len(vec) :] in ("1", "2", "3"):
            return vec, int(name[len(vec) :]) - 1
    if name in ("a12", "b12"):
        return name[0], (0, 1)
    return None


_MODULI = ("a", "b", "kappa", "a1", "a2", "a3", "b1", "b2", "b3", "kappa1", "kappa2", "kappa3", "a12", "b12")
NAMES = (
    _MODULI
    + tuple(dict.fromkeys(p.field for m in (Stokes, NavierStokes, Dry) for p in m.parameters))
    + ("rod",)
)
"""Every name of a single-rod scene of the built-in fluid models without terms (see the module
docstring); `names(scene)` gives those of a scene: its fluid model's declared names, and the indexed
names of its rods and terms."""

_INDEXED = re.compile(r"(moduli|rod|terms)\[(\d+)\](?:\.([A-Za-z_]\w*))?")


class _Name(NamedTuple):
    """A parsed name: `kind` "moduli", "fluid", "rod" or "term"; `index` the rod (moduli, rod) or term
    (None: every rod, or the scene's rod as it is); `key` the moduli name, fluid field or term field."""

    kind: str
    index: int | None
    key: str | None


def _parse(name) -> _Name | None:
    """The parsed name, or None when it follows none of the forms. The scene is not consulted: a bare
    identifier that is no moduli name nor `"rod"` parses as a fluid parameter, which `check_name` then
    looks up in the scene's fluid model's declaration."""
    if not isinstance(name, str):
        return None
    if name in _MODULI:
        return _Name("moduli", None, name)
    if name == "rod":
        return _Name("rod", None, None)
    if name.isidentifier():
        return _Name("fluid", None, name)
    m = _INDEXED.fullmatch(name)
    if m is None:
        return None
    kind, index, key = m.group(1), int(m.group(2)), m.group(3)
    if kind == "moduli" and key in _MODULI:
        return _Name("moduli", index, key)
    if kind == "rod" and key is None:
        return _Name("rod", index, None)
    if kind == "terms" and key is not None:
        return _Name("term", index, key)
    return None


def _fluid_names(fluid) -> tuple[str, ...]:
    """The names of the declared parameters of a fluid model that hold a value."""
    return tuple(p.field for p in present(fluid))


def term_fields(term) -> tuple[str, ...]:
    """The names of the parameters of an energy term that `"terms[k].<field>"` addresses: those its class
    declares (`AbstractTerm.parameters`) that hold a value (a `Contact`'s `sharpness` only when given)."""
    return tuple(p.field for p in present(term))


def _declaring(field: str) -> list[type]:
    """The fluid model classes defined so far that declare `field` themselves (not by inheritance), for
    the messages and for the scene-less queries (`is_positive`, `shape`)."""
    out, todo = [], list(AbstractFluid.__subclasses__())
    while todo:  # depth first, in the order of definition: Stokes, Dry, NavierStokes, ...
        cls = todo.pop(0)
        todo[:0] = cls.__subclasses__()
        own = cls.__dict__.get("parameters", ())
        if any(p.field == field for p in own) and not any(
            find(b, field) for b in cls.__bases__ if hasattr(b, "parameters")
        ):
            out.append(cls)
    return list(dict.fromkeys(out))


def _declaration(name: str, scene: Scene | None, where: str) -> Parameter | None:
    """The `Parameter` declaration behind a fluid or term name (`None` for the moduli and rod names).
    Without a scene a fluid name is looked up among the fluid classes that declare it (they must agree);
    a term name needs the scene."""
    p = _parse(name)
    if p is None or p.kind in ("moduli", "rod"):
        return None
    if scene is not None:
        return find(scene.fluid, p.key) if p.kind == "fluid" else find(scene.terms[p.index], p.key)
    if p.kind == "term":
        raise ValueError(
            f"{where}: the term parameter {name!r} is declared by the term's class; give the scene."
        )
    decls = {find(cls, p.key) for cls in _declaring(p.key)}
    if len(decls) != 1:
        raise ValueError(
            f"{where}: parameter {name!r} is declared by {len(decls)} different fluid models; give the scene."
        )
    return decls.pop()


def names(scene: Scene) -> tuple[str, ...]:
    """Every parameter name `scene` accepts: the moduli names, its fluid model's declared parameters and
    `"rod"`, and for several rods `"moduli[i].<name>"` and `"rod[i]"` of each rod, and `"terms[k].<field>"`
    of each term."""
    out = [*_MODULI, *_fluid_names(scene.fluid), "rod"]
    if scene.several:
        for i in range(len(scene.rods)):
            out += [f"moduli[{i}].{n}" for n in _MODULI] + [f"rod[{i}]"]
    for k, term in enumerate(scene.terms):
        out += [f"terms[{k}].{f}" for f in term_fields(term)]
    return tuple(out)


def _accepted_names(scene) -> str:
    """The accepted names for an error message: the bare names, and the scene's indexed names in short."""
    if not isinstance(scene, Scene):
        return ", ".join(NAMES)
    text = ", ".join([*_MODULI, *_fluid_names(scene.fluid), "rod"])
    if scene.several:
        n = len(scene.rods)
        text += (
            f"; for one of the {n} rods moduli[i].<one of {', '.join(_MODULI)}> and rod[i], i in 0..{n - 1}"
        )
    terms = [f"terms[{k}].{f}" for k, term in enumerate(scene.terms) for f in term_fields(term)]
    if terms:
        text += f"; of the scene's terms {', '.join(terms)}"
    return text


def _did_you_mean(scene, name: str) -> str:
    """`", did you mean 'a3'?"`: the accepted names closest to `name` (difflib), or `""`."""
    import difflib

    pool = names(scene) if isinstance(scene, Scene) else NAMES
    close = difflib.get_close_matches(name, pool, n=3, cutoff=0.5)
    return f": did you mean {' or '.join(repr(c) for c in close)}?" if close else "."


def check_name(scene: Scene, name: str, *, where: str = "parameter", what: str | None = None) -> None:
    """`ValueError` unless `name` names a parameter of this scene (`TypeError` unless it is a string);
    `what` says where the name was given (`"params = ('a4',)"`; default `"name = 'a4'"`)."""
    what = f"name = {name!r}" if what is None else what
    if not isinstance(name, str):
        raise TypeError(f"{where}: a parameter name must be a string; got {_checks.show(name)} (in {what}).")
    p = _parse(name)
    if p is not None and p.kind == "fluid":
        _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
        own = _fluid_names(scene.fluid)
        if name in own:
            return
        kind = type(scene.fluid).__name__
        others = [c.__name__ for c in _declaring(name)]
        has = f"whose parameters are {', '.join(own)}" if own else "which declares no parameters"
        if others:
            raise ValueError(
                f"{where}: parameter {name!r} belongs to {' or '.join(others)} scenes; this scene's fluid is "
                f"{kind}, {has}."
            )
        p = None  # a name no fluid model declares
    if p is None:
        raise ValueError(
            f"{where}: unknown parameter {name!r}; accepted names: {_accepted_names(scene)}; "
            f"{what}{_did_you_mean(scene, name)}"
        )
    if p.index is not None and p.kind in ("moduli", "rod"):
        _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
        n = len(scene.rods)
        if p.index >= n:
            raise ValueError(
                f"{where}: parameter {name!r} names rod {p.index}, but the scene has {n} rod"
                f"{'s' if n > 1 else ''} (indices 0..{n - 1})."
            )
    elif p.kind == "term":
        _checks.instance(where, "scene", scene, Scene, "jaxrod.Scene")
        K = len(scene.terms)
        if p.index >= K:
            has = f"{K} terms (indices 0..{K - 1})" if K else "no terms"
            raise ValueError(f"{where}: parameter {name!r} names term {p.index}, but the scene has {has}.")
        term = scene.terms[p.index]
        fields = term_fields(term)
        if p.key not in fields:
            raise ValueError(
                f"{where}: parameter {name!r}: terms[{p.index}] is a {type(term).__name__}, whose array "
                f"parameters are {', '.join(fields) or 'none'}; got {p.key!r}."
            )


def _value(scene: Scene, p: _Name):
    return getattr(scene.fluid, p.key) if p.kind == "fluid" else getattr(scene.terms[p.index], p.key)


def shape(name: str, scene: Scene | None = None) -> tuple:
    """The shape of one (unbatched) value of parameter `name`: `(3,)` for a moduli vector, `()` for a
    component; for a fluid's or a term's parameter the declared shape (`jaxrod.Parameter`), or that of
    its value in `scene` where the declaration leaves it open. A term's parameter needs the scene."""
    p = _parse(name)
    if p is None or p.kind in ("moduli", "rod"):
        return (3,) if p is not None and p.kind == "moduli" and p.key in _VECTORS else ()
    decl = _declaration(name, scene, "shape")
    if decl is not None and decl.shape is not None:
        return tuple(decl.shape)
    if scene is None:
        raise ValueError(f"shape: the shape of parameter {name!r} is that of its value; give the scene.")
    return tuple(np.shape(_value(scene, p)))


def _is_vector(name: str) -> bool:
    p = _parse(name)
    return p is not None and p.kind == "moduli" and p.key in _VECTORS


def accepted(name: str, scene: Scene | None = None) -> str:
    """What parameter `name` accepts, in words (for error messages; a term's parameter needs `scene`)."""
    what = "positive, finite" if is_positive(name, scene) else "finite"
    if _is_vector(name):
        return f"a {what} vector (3 components, or one for all three)"
    s = shape(name, scene)
    if s == ():
        return f"a {what} scalar"
    if s == (3,):
        return f"a {what} vector (3 components)"
    return f"a {what} array of shape {s}"


def check_value(scene: Scene, name: str, value, *, where: str = "set_parameter", batched: bool = False):
    """`value` as an array of the scene's dtype, checked for parameter `name`: its shape (`shape`, after a
    leading batch axis when `batched`), finiteness and, for the positive parameters (moduli a, b, fluid
    coefficients, the terms' stiffnesses and distances), positivity.

    Concrete values raise `ValueError` (`TypeError` for non-numbers) naming the parameter, the value and
    what is accepted, and for a batch the first bad member; traced values are checked inside `jit` with
    `eqx.error_if`."""
    p = _parse(name)
    if p is not None and p.kind == "rod":
        raise ValueError(f"{where}: {name!r} takes a jaxrod.Rod, not an array.")
    dtype = scene.rods[0].X.dtype
    v = _checks.float_array(where, name, value, dtype)
    lead = v.shape[:1] if batched else ()
    want = shape(name, scene)
    vector = _is_vector(name)
    ok = v.shape[len(lead) :] == want or (vector and v.shape[len(lead) :] in ((), (1,)))
    if batched and v.ndim == 0:
        raise ValueError(
            f"{where}: batch[{name!r}] needs a leading batch axis; got the scalar {_checks.show(v)}."
        )
    if not ok:
        per = "each member's value" if batched else "the value"
        raise ValueError(
            f"{where}: parameter {name!r} takes {accepted(name, scene)}; {per} has shape "
            f"{v.shape[len(lead) :]} (got {_checks.show(value)})."
        )
    positive = is_positive(name, scene)
    bad = ~jnp.isfinite(v) | ((v <= 0) if positive else False)
    if _checks.is_traced(v):
        msg = f"{where}: parameter {name!r} must be {accepted(name, scene)}."
        return _checks.traced_check(v, jnp.any(bad), msg)
    bad = np.asarray(bad)
    if np.any(bad):
        if batched:
            i = int(np.argwhere(bad)[0][0])
            raise ValueError(
                f"{where}: batch[{name!r}] member {i} is {_checks.show(np.asarray(v)[i])}; parameter "
                f"{name!r} must be {accepted(name, scene)}."
            )
        raise ValueError(
            f"{where}: parameter {name!r} must be {accepted(name, scene)}; got {_checks.show(value)}."
        )
    return v


def is_positive(name: str, scene: Scene | None = None) -> bool:
    """Whether the parameter must stay positive: the moduli a, b, and the fluid's and terms' parameters
    declared `positive` (`jaxrod.Parameter`; the built-in fluid coefficients, the terms' stiffnesses and
    `Contact`'s distance and sharpness). A term's parameter needs the scene."""
    p = _parse(name)
    if p is None or p.kind == "rod":
        return False
    if p.kind == "moduli":
        comp = _component(name)
        return comp is not None and comp[0] in ("a", "b")
    decl = _declaration(name, scene, "is_positive")
    return decl is not None and decl.positive


def _fit_log(scene: Scene, name: str) -> bool:
    """Whether `jaxrod.fit` optimizes parameter `name` as its logarithm: the positive moduli a, b, and the
    declared parameters with `Parameter.fit_log` (by default the positive ones)."""
    p = _parse(name)
    if p is not None and p.kind in ("fluid", "term"):
        decl = _declaration(name, scene, "fit")
        return decl is not None and decl.fit_log
    return is_positive(name, scene)


def get_parameter(scene: Scene, name: str):
    """The value of parameter `name` of `scene` (see the module table; a bare moduli name of a several-rod
    scene reads the mean over the rods)."""
    check_name(scene, name, where="get_parameter")
    p = _parse(name)
    if p.kind == "rod":
        return scene.rod if p.index is None else scene.rods[p.index]
    if p.kind in ("fluid", "term"):
        return _value(scene, p)
    mods = scene.moduli_list if p.index is None else (scene.moduli_list[p.index],)
    values = [_read(m, p.key) for m in mods]
    xp = np if all(isinstance(v, np.ndarray) for v in values) else jnp  # a host scene: on the host
    return values[0] if len(values) == 1 else xp.mean(xp.stack(values), axis=0)


def _read(moduli, key: str):
    vec, idx = _component(key)
    v = getattr(moduli, vec)
    if idx is None:
        return v
    if isinstance(idx, tuple):
        return 0.5 * (v[..., 0] + v[..., 1])
    return v[..., idx]


def _rod_layout(where: str, what: str, old: Rod, value) -> None:
    _checks.instance(where, what, value, Rod, "jaxrod.Rod")
    if value.X.shape != old.X.shape or value.D.shape != old.D.shape or value.closed != old.closed:
        kind = lambda r: "closed" if r.closed else "open"
        raise ValueError(
            f"{where}: the new rod must have the scene's layout ({kind(old)}, X {old.X.shape}, "
            f"D {old.D.shape}); got {kind(value)}, X {value.X.shape}, D {value.D.shape}."
        )


def set_parameter(scene: Scene, name: str, value) -> Scene:
    """`scene` with parameter `name` replaced by `value` (converted to the scene's dtype).

    The value goes through the checks of the constructors (`check_value`): a vector parameter takes 3
    components or one for all three, a component a scalar, a fluid's or a term's parameter its declared
    shape (`jaxrod.Parameter`; that of its value where the declaration leaves it open); moduli a, b and
    the declared positive parameters (the fluid coefficients, the terms' stiffnesses and distances) must
    be positive and finite, κ, rates, forces and targets finite. Concrete values raise `ValueError`
    naming the parameter (and for a term's parameter the term's own check against the rods); traced
    values (inside `jit`) are checked with `eqx.error_if`. `"rod"` takes a `jaxrod.Rod` of the scene's
    rod's shape and kind (for a several-rod scene a tuple of them), `"rod[i]"` one of rod i's; a bare
    moduli name sets every rod's."""
    check_name(scene, name, where="set_parameter")
    p = _parse(name)
    if p.kind == "rod":
        if p.index is not None:
            _rod_layout("set_parameter", f"the value of {name!r}", scene.rods[p.index], value)
        elif scene.several:
            n = len(scene.rods)
            if not isinstance(value, (tuple, list)) or len(value) != n:
                raise TypeError(
                    f"set_parameter: the value of 'rod' in a scene of {n} rods must be a tuple of {n} "
                    f"jaxrod.Rod; got {_checks.show(value)}."
                )
            value = tuple(value)
            for i, (old, new) in enumerate(zip(scene.rods, value)):
                _rod_layout("set_parameter", f"the value of 'rod'[{i}]", old, new)
        else:
            _rod_layout("set_parameter", "the value of 'rod'", scene.rod, value)
        return _set(scene, name, value)
    new = _set(scene, name, check_value(scene, name, value))
    if p.kind == "term":
        _check_term(new, p.index, "set_parameter")
    return new


def _check_term(scene: Scene, k: int, where: str) -> None:
    """The term's own check (`AbstractTerm.check`) of term k against the scene's rods, on concrete
    values (a batch of values is checked at its extremes, as the terms do)."""
    term = scene.terms[k]
    if not _checks.is_traced(term, scene.rods):
        term.check(scene.rods, where)


def _set(scene: Scene, name: str, value) -> Scene:
    """`set_parameter` without the checks: for values already checked (`jaxrod.ensemble`'s batches) or
    positive by construction (`jaxrod.fit`'s exp of log-parameters)."""
    p = _parse(name)
    if p.kind == "rod":
        if p.index is None:  # the value in the form of `scene.rod`: one Rod, or a tuple of them
            return eqx.tree_at(lambda s: s.rod, scene, value)
        return eqx.tree_at(lambda s: s.rods[p.index], scene, value)
    if p.kind in ("fluid", "term"):
        old = _value(scene, p)
        where = lambda s: _value(s, p)
        return eqx.tree_at(where, scene, jnp.asarray(value, old.dtype))
    vec, idx = _component(p.key)
    rods = range(len(scene.rods)) if p.index is None else (p.index,)
    for i in rods:
        where = lambda s, i=i: getattr(s.moduli_list[i], vec)
        old = where(scene)
        v = jnp.asarray(value, old.dtype)
        if idx is None:
            new = jnp.broadcast_to(v, old.shape)
        elif isinstance(idx, tuple):
            new = old.at[..., 0].set(v).at[..., 1].set(v)
        else:
            new = old.at[..., idx].set(v)
        scene = eqx.tree_at(where, scene, new)
    return scene
