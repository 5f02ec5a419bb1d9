"""No code in jaxrod knows a fluid model, a term or a stepper by its name (issue 27): the objects declare
what they are (`jaxrod.Parameter`, class attributes, methods with defaults), so a user's subclass works
everywhere. This test parses every module of `jaxrod/` (ast) and fails on the signs of a missing
declaration:

- a comparison with a `__name__` (`type(x).__name__ == "Stokes"`, `cls.__name__ in (...)`) or with the
  name of a jaxrod class (`kind == "NavierStokes"`), or a lookup keyed by a `__name__`
  (`table[type(x).__name__]`, `table.get(type(x).__name__)`);
- a comparison of `type(x)` by identity or equality (`type(x) is Tether`, `type(x) in (...)`), or a
  lookup keyed by it (`table.get(type(x))`);
- a dict literal keyed by a jaxrod class (`{Motor: ...}`), and a dict, tuple, list or set literal holding
  the name of a jaxrod class as a string (`{"mu": ("Stokes", "NavierStokes")}`).

The module's own `if __name__ == "__main__"` compares the module's name, not a class's, and `__all__`
lists its names: both pass.
"""

import ast
from pathlib import Path

import pytest

import jaxrod

ROOT = Path(jaxrod.__file__).parent
SOURCES = sorted(ROOT.rglob("*.py"))


def _class_names() -> set[str]:
    names = set()
    for path in SOURCES:
        names |= {n.name for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ClassDef)}
    return names


CLASSES = _class_names()


def _is_name_attribute(node) -> bool:
    """`<anything>.__name__`."""
    return isinstance(node, ast.Attribute) and node.attr == "__name__"


def _is_type_call(node) -> bool:
    """`type(x)` with one argument."""
    return (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "type"
        and len(node.args) == 1
    )


def _keyed_by_class(node) -> bool:
    """A jaxrod class used as a key: `Motor` or `module.Motor`."""
    name = node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute) else None
    return name in CLASSES


def violations(source: str, filename: str = "<string>") -> list[str]:
    """`"file:line: what"` for each sign of a table keyed by a class or a class name in `source`."""
    out = []
    where = lambda node, what: out.append(f"{filename}:{node.lineno}: {what}")
    tree = ast.parse(source)
    exports = {  # `__all__ = [...]` names the module's classes as strings, rightly
        id(n.value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Assign, ast.AugAssign))
        and any(
            isinstance(t, ast.Name) and t.id == "__all__"
            for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
        )
    }
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(_is_name_attribute(s) for s in sides):
                where(node, "a comparison with a __name__")
            if any(isinstance(s, ast.Constant) and s.value in CLASSES for s in sides):
                where(node, "a comparison with a class name")
            if any(_is_type_call(s) for s in sides) and any(
                isinstance(op, (ast.Is, ast.IsNot, ast.Eq, ast.NotEq, ast.In, ast.NotIn)) for op in node.ops
            ):
                where(node, "a comparison of type(x)")
        elif isinstance(node, ast.Subscript) and (
            _is_name_attribute(node.slice) or _is_type_call(node.slice)
        ):
            where(node, "a lookup keyed by a class or its __name__")
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("get", "pop", "setdefault")
            and node.args
            and (_is_name_attribute(node.args[0]) or _is_type_call(node.args[0]))
        ):
            where(node, f"a .{node.func.attr}() keyed by a class or its __name__")
        if isinstance(node, ast.Dict):
            if any(k is not None and _keyed_by_class(k) for k in node.keys):
                where(node, "a dict keyed by a jaxrod class")
        if isinstance(node, (ast.Dict, ast.Tuple, ast.List, ast.Set)) and id(node) not in exports:
            items = [*node.keys, *node.values] if isinstance(node, ast.Dict) else node.elts
            named = [i.value for i in items if isinstance(i, ast.Constant) and i.value in CLASSES]
            if named:
                where(node, f"a literal holding the class name(s) {named}")
    return out


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_table_keyed_by_a_class_or_its_name(path):
    found = violations(path.read_text(), str(path.relative_to(ROOT)))
    assert not found, "a class is known by name (declare it on the class instead):\n" + "\n".join(found)


def test_the_check_finds_what_the_old_tables_did():
    """The patterns of the tables this issue removed are found (so the test above can fail)."""
    old = """
_FLUID = {"mu": ("Stokes", "NavierStokes"), "rho": ("NavierStokes",)}
kind = type(scene.fluid).__name__
if kind == "NavierStokes" or type(scene.fluid).__name__ in ("Dry",):
    pass
if type(term) is Tether:
    pass
known = {Tether: ("stiffness",), Motor: ("rate",)}
fields = known.get(type(term))
scale = SCALES[type(term).__name__]
if __name__ == "__main__":
    pass
"""
    found = [v.split(": ", 1)[1] for v in violations(old)]
    assert found.count("a comparison with a __name__") == 1
    assert "a comparison with a class name" in found
    assert "a comparison of type(x)" in found
    assert "a dict keyed by a jaxrod class" in found
    assert "a .get() keyed by a class or its __name__" in found
    assert "a lookup keyed by a class or its __name__" in found
    assert sum(f.startswith("a literal holding the class name") for f in found) >= 2
    assert len(violations('if __name__ == "__main__":\n    main()\n')) == 0
