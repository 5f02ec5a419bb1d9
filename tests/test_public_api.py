"""The public API is a contract: `public_api.json` records what it is, and this test fails when the tree
and the record disagree.

The record holds, for every public name of the `jaxrod` namespace, its signature and, for a class, its
public members (fields, properties, methods with their signatures, class attributes); and for each public
module (`jaxrod.io`, `jaxrod.presets`, … `jaxrod.scene`) the signatures of its recorded names. A signature
is a list of parameters written as in Python: `"x"`, `"x="` (with a default), `"*args"`, `"**kwargs"`,
and the markers `"/"` and `"*"`.

- Every public name of `jaxrod` is recorded, and every recorded name is still exported: a new name, a
  name that leaked in from another package (`importlib.metadata.version` once did) or a removed one fails.
- A recorded signature still fits: the recorded parameters come first, unchanged, and every new one has a
  default (so every call written against the record still works).
- A class has the recorded public members, no fewer and no more. The classes of `jaxrod/integrate/`
  (the steppers and the run errors) are recorded by their constructor only: the stepper protocol is being
  redesigned (issue 27).
- Every public name has its own docstring: a class's `__doc__` in its own `__dict__` (neither a base
  class's nor the `Name(field, …)` line that dataclasses write when there is none).

After a deliberate change of the API, record it anew (and review the diff of `public_api.json`):
`PYTHONPATH=. python tests/test_public_api.py`.
"""

import dataclasses
import importlib
import inspect
import json
import types
from pathlib import Path

import pytest

import jaxrod

RECORD = Path(__file__).parent / "public_api.json"
API = json.loads(RECORD.read_text())
MEMBERLESS = "jaxrod.integrate."  # classes defined under this prefix: name and constructor only


def _signature(obj):
    """The parameter list of `obj` in the record's notation, or `None` where it has no signature."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    out, star = [], False
    params = list(sig.parameters.values())
    for i, p in enumerate(params):
        if p.kind is p.KEYWORD_ONLY and not star:
            out.append("*")
        if p.kind is p.VAR_POSITIONAL:
            out.append("*" + p.name)
        elif p.kind is p.VAR_KEYWORD:
            out.append("**" + p.name)
        else:
            out.append(p.name + ("=" if p.default is not p.empty else ""))
        star = star or p.kind in (p.VAR_POSITIONAL, p.KEYWORD_ONLY)
        if p.kind is p.POSITIONAL_ONLY and (
            i + 1 == len(params) or params[i + 1].kind is not p.POSITIONAL_ONLY
        ):
            out.append("/")
    return out


def _compatible(old, new) -> bool:
    """Whether every call written against the recorded parameters `old` still works with `new`."""
    if old is None:
        return True
    if new is None or new[: len(old)] != old:
        return False
    return all(p.endswith("=") or p.startswith("*") or p == "/" for p in new[len(old) :])


def _is_jaxrod(obj) -> bool:
    return (getattr(obj, "__module__", None) or "").split(".")[0] == "jaxrod"


def _members(cls) -> dict:
    """The public members of a jaxrod class: its dataclass fields, and every attribute defined by the
    class or a jaxrod base (not those of `eqx.Module`, `Exception` or `object`)."""
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    out = {}
    for name in sorted(set(dir(cls)) | fields):
        if name.startswith("_"):
            continue
        owner = next((c for c in cls.__mro__ if name in c.__dict__), None)
        if name in fields:
            out[name] = "field"
        elif owner is not None and _is_jaxrod(owner):
            value = owner.__dict__[name]
            if isinstance(value, property):
                out[name] = "property"
            elif callable(value) or isinstance(value, (classmethod, staticmethod)):
                out[name] = _signature(getattr(cls, name))
            else:
                out[name] = "attribute"
    return out


def _public(module) -> dict:
    return {n: getattr(module, n) for n in dir(module) if not n.startswith("_")}


def _exported_names() -> dict:
    """The public names of the `jaxrod` namespace, less its modules (the public modules are recorded
    apart; the subpackages `jaxrod.rod`, `jaxrod.loads`, … are the layout, not names)."""
    return {n: v for n, v in _public(jaxrod).items() if not isinstance(v, types.ModuleType)}


def _entry(obj) -> dict:
    entry = {"signature": _signature(obj)}
    if isinstance(obj, type) and not obj.__module__.startswith(MEMBERLESS):
        entry["members"] = _members(obj)
    return entry


def _own_doc(obj) -> str | None:
    """`obj`'s own docstring: for a class the `__doc__` of its own `__dict__`, and not the `Name(...)`
    line that `dataclasses` (and so `eqx.Module`) writes for a class without one."""
    doc = obj.__dict__.get("__doc__") if isinstance(obj, type) else getattr(obj, "__doc__", None)
    if not isinstance(doc, str) or not doc.strip():
        return None
    if isinstance(obj, type) and dataclasses.is_dataclass(obj) and doc.startswith(f"{obj.__name__}("):
        return None
    return doc


def record(previous: dict) -> dict:
    """The record of the tree as it is: every exported name; for the public modules, the names that
    `previous` lists (a module's new public name is added to the record by hand)."""
    modules = {}
    for module, names in previous["modules"].items():
        mod = importlib.import_module(f"jaxrod.{module}")
        modules[module] = {n: _signature(getattr(mod, n)) for n in sorted(names) if hasattr(mod, n)}
    return {"modules": modules, "names": {n: _entry(v) for n, v in sorted(_exported_names().items())}}


def _dump(api: dict) -> str:
    """JSON with one line per signature, so that a change of the API is a readable diff."""
    line = lambda v: json.dumps(v, ensure_ascii=False)
    blocks = []
    for module, names in api["modules"].items():
        body = ",\n".join(f"   {line(n)}: {line(s)}" for n, s in names.items())
        blocks.append(f"  {line(module)}: {{\n{body}\n  }}")
    entries = []
    for name, entry in api["names"].items():
        parts = [f'   "signature": {line(entry["signature"])}']
        if "members" in entry:
            members = ",\n".join(f"    {line(m)}: {line(s)}" for m, s in entry["members"].items())
            parts.append('   "members": {' + (f"\n{members}\n   " if members else "") + "}")
        entries.append(f"  {line(name)}: {{\n" + ",\n".join(parts) + "\n  }")
    return (
        '{\n "modules": {\n' + ",\n".join(blocks) + '\n },\n "names": {\n' + ",\n".join(entries) + "\n }\n}\n"
    )


def test_every_public_name_is_recorded_and_comes_from_jaxrod():
    exported = _exported_names()
    new, gone = sorted(set(exported) - set(API["names"])), sorted(set(API["names"]) - set(exported))
    assert not new, f"exported but not in public_api.json: {new}"
    assert not gone, f"recorded but no longer exported: {gone}"
    foreign = [n for n, v in exported.items() if not _is_jaxrod(v)]
    assert not foreign, f"names leaked into jaxrod from other packages: {foreign}"


def test_version_without_the_leaked_metadata_names():
    assert "version" not in dir(jaxrod) and "PackageNotFoundError" not in dir(jaxrod)
    from importlib.metadata import version

    assert jaxrod.__version__ == version("jaxrod")  # the editable install of this tree


@pytest.mark.parametrize("name", sorted(API["names"]))
def test_name_keeps_its_signature_and_members(name):
    assert hasattr(jaxrod, name), f"jaxrod.{name} is no longer exported"
    old, new = API["names"][name], _entry(getattr(jaxrod, name))
    assert _compatible(old["signature"], new["signature"]), (
        f"jaxrod.{name}: {old['signature']} -> {new['signature']}"
    )
    assert ("members" in old) == ("members" in new), (
        f"jaxrod.{name}: recorded with members: {'members' in old}"
    )
    if "members" in old:
        gone, added = set(old["members"]) - set(new["members"]), set(new["members"]) - set(old["members"])
        assert not gone and not added, f"jaxrod.{name}: members removed {sorted(gone)}, added {sorted(added)}"
        changed = [
            (m, was, new["members"][m])
            for m, was in old["members"].items()
            if not _compatible_member(was, new["members"][m])
        ]
        assert not changed, f"jaxrod.{name}: members changed (member, recorded, now): {changed}"


def _compatible_member(old, new) -> bool:
    if isinstance(old, str) or isinstance(new, str):
        return old == new
    return _compatible(old, new)


@pytest.mark.parametrize("module", sorted(API["modules"]))
def test_public_module_importable_with_its_names(module):
    mod = importlib.import_module(f"jaxrod.{module}")
    assert getattr(jaxrod, module) is mod  # one module under both names (monkeypatching reaches both)
    assert _own_doc(mod), f"jaxrod.{module} has no module docstring"
    for name, old in API["modules"][module].items():
        assert hasattr(mod, name), f"jaxrod.{module}.{name} is gone"
        new = _signature(getattr(mod, name))
        assert _compatible(old, new), f"jaxrod.{module}.{name}: {old} -> {new}"


def test_every_exported_name_has_its_own_docstring():
    missing = [n for n, v in _exported_names().items() if not _own_doc(v)]
    assert not missing, f"public names without their own docstring: {missing}"


def test_own_docstring_is_not_inherited():
    """The check above can fail for a class: a subclass without a docstring has none of its own, though
    `inspect.getdoc` finds its base's."""

    class Plain(jaxrod.FileFormatError):
        pass

    class Model(jaxrod.Stokes):
        pass

    for cls in (Plain, Model):
        assert inspect.getdoc(cls) and _own_doc(cls) is None, cls
    assert _own_doc(jaxrod.Stokes) == jaxrod.Stokes.__doc__


def test_record_notation():
    """`_signature` writes each parameter as Python does, and `_compatible` accepts only additions with
    defaults at the end."""

    def f(a, b=1, /, c=2, *args, d, e=3, **kw): ...

    def g(a, *, d): ...

    assert _signature(f) == ["a", "b=", "/", "c=", "*args", "d", "e=", "**kw"]
    assert _signature(g) == ["a", "*", "d"]
    assert _compatible(["a", "*", "d"], ["a", "*", "d", "e="])
    assert not _compatible(["a", "*", "d"], ["a", "*", "d", "e"])  # a new parameter without a default
    assert not _compatible(["a", "b="], ["a", "c=", "b="])  # b moved: a positional call changes meaning


if __name__ == "__main__":
    RECORD.write_text(_dump(record(API)))
    print(f"recorded {len(API['names'])} -> {len(record(API)['names'])} names in {RECORD}")
