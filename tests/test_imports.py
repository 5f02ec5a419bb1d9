"""The import structure of the package (issues 27, 28): `import jaxrod` loads none of jaxrod's modules (nor
JAX), each public name loads on first use, and jaxrod's modules import one another without a cycle.

Every public name and module of `jaxrod` loads on first use (`jaxrod.__getattr__`, PEP 562, from the
tables `_NAMES` and `_MODULES`; a finder for `import jaxrod.io`, `import jaxrod.presets`, ...). Whether a
module is loaded depends on what the process imported before, so those checks run each in a fresh
interpreter. The import graph is read from
the source with `ast`: an import at module level (also inside a top-level `if` or `try`, or a class body)
runs when the module is imported and counts; one inside a function runs when the function is called (a
lazy import) and does not.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "jaxrod"


def _fresh(code: str):
    """The JSON that `code`, run in a new interpreter with this repository's jaxrod, prints last."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "PYTHONPATH": path, "JAX_PLATFORMS": "cpu"}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_jaxrod_loads_no_front_end():
    loaded, file, same = _fresh(
        "import json, sys, jaxrod\n"
        "front = lambda m: m.startswith('jaxrod.frontends') or m == 'jaxrod.presets'\n"
        "loaded = sorted(filter(front, sys.modules))\n"
        "p = jaxrod.presets\n"  # the first use loads it
        "same = p is sys.modules['jaxrod.frontends.presets'] is sys.modules['jaxrod.presets']\n"
        "print(json.dumps([loaded, jaxrod.__file__, same]))"
    )
    assert Path(file).resolve() == PACKAGE / "__init__.py"  # this repository's package, not an install
    assert loaded == [], f"`import jaxrod` loaded {loaded}"
    assert same


def test_import_jaxrod_loads_nothing_until_used():
    """`import jaxrod` imports no module of jaxrod and neither JAX nor NumPy; `dir(jaxrod)` lists every
    public name anyway, and using one loads its module (and what that needs), not the others."""
    before, listed, after = _fresh(
        "import json, sys, jaxrod\n"
        "heavy = lambda: sorted(m for m in sys.modules if m.split('.')[0] in ('jax', 'numpy') or "
        "m.startswith('jaxrod.'))\n"
        "before = heavy()\n"
        "listed = set(jaxrod._NAMES) | set(jaxrod._MODULES) <= set(dir(jaxrod))\n"
        "jaxrod.Grid\n"
        "print(json.dumps([before, listed, 'jaxrod.statics.relax' in sys.modules]))"
    )
    assert before == [] and listed and not after


def _lazy_imports() -> dict[str, str]:
    """The `if TYPE_CHECKING:` imports of `jaxrod/__init__.py` (for type checkers and the API reference),
    as `{name: (module, name there)}`, the module relative as `_NAMES` and `_MODULES` write it."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If) and _type_checking(n))
    out = {}
    for node in block.body:
        base = "." * node.level + (node.module or "")
        for alias in node.names:
            out[alias.asname or alias.name] = (base, alias.name)
    return out


def test_the_lazy_table_and_the_static_imports_agree():
    """Each public name of `_NAMES` is imported from the same module in the `TYPE_CHECKING` block, and
    each module of `_MODULES` too, and the block imports nothing else: a name added to one place only
    fails here."""
    import jaxrod

    static = _lazy_imports()
    table = {n: (m, n) for n, m in jaxrod._NAMES.items()}
    for short, module in jaxrod._MODULES.items():
        package, _, leaf = module.rpartition(".")
        table[short] = (package or ".", leaf)
    assert len(table) > 90  # the tables were read
    assert static == table


@pytest.mark.parametrize(
    "form",
    [
        "import jaxrod.presets\nm = jaxrod.presets",
        "from jaxrod import presets as m",
        "from jaxrod.presets import KEYS\nimport jaxrod.presets as m",
        "import importlib\nm = importlib.import_module('jaxrod.presets')",
    ],
)
def test_presets_importable_in_every_form(form):
    """Each form, as the first import of the process, gives the one module `jaxrod.frontends.presets`."""
    same, keys = _fresh(
        f"import json, sys\n{form}\nimport jaxrod\n"
        "real = sys.modules['jaxrod.frontends.presets']\n"
        "print(json.dumps([m is real and jaxrod.presets is real and sys.modules['jaxrod.presets'] is real, "
        "'KEYS' in vars(m)]))"
    )
    assert same and keys


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _type_checking(node) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"


def import_graph() -> tuple[dict[str, set[str]], list[tuple[str, str, int]]]:
    """`(graph, lazy)`: for each module of jaxrod the jaxrod modules it imports at module level, and every
    import inside a function as `(module, imported, line)`. `from X import name` counts as an import of
    the module `X.name` when there is one, else of `X`."""
    modules = _modules()
    graph, lazy = {}, []
    for name, path in modules.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        graph[name] = set()

        def visit(node, in_function: bool):
            for child in ast.iter_child_nodes(node):
                if _type_checking(child):
                    continue
                deferred = in_function or isinstance(
                    child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
                )
                targets = []
                if isinstance(child, ast.Import):
                    targets = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom):
                    if child.level:
                        base = package[: len(package) - child.level + 1] + (
                            [child.module] if child.module else []
                        )
                        base = ".".join(base)
                    else:
                        base = child.module
                    targets = [
                        f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in child.names
                    ]
                for target in targets:
                    if target in modules and target != name:
                        if deferred:
                            lazy.append((name, target, child.lineno))
                        else:
                            graph[name].add(target)
                visit(child, deferred)

        visit(ast.parse(path.read_text(encoding="utf-8")), False)
    return graph, sorted(set(lazy))


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of `graph` (its modules in order, the first repeated at the end), or `None`."""
    state, stack = {}, []

    def dfs(u):
        state[u] = "open"
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == "open":
                return stack[stack.index(v) :] + [v]
            if v not in state and (found := dfs(v)):
                return found
        stack.pop()
        state[u] = "done"
        return None

    for u in sorted(graph):
        if u not in state and (found := dfs(u)):
            return found
    return None


def test_cycle_finder_finds_a_cycle():
    """The check below can fail: a cycle of three modules is found, a chain is not one."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_module_level_imports_have_no_cycle():
    graph, _ = import_graph()
    assert len(graph) > 50 and graph["jaxrod.fluid.grid"] >= {"jaxrod._checks"}  # the graph was read
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_checks_import_nothing_of_jaxrod():
    """`_checks` is the bottom floor: it imports no jaxrod module, not even in a function (it once
    imported `fluid.grid` inside `grid_field`, the check now in `fluid/grid.py`)."""
    graph, lazy = import_graph()
    assert graph["jaxrod._checks"] == set()
    assert [(m, t) for m, t, _ in lazy if m == "jaxrod._checks"] == []
