"""Tests and scripts apart (issue 27): the repository's layout rules, read from the source with `ast`.

- no test loads a script by its path (`importlib.util.spec_from_file_location`, `SourceFileLoader`,
  `runpy`, `exec` of a file's text) or imports a script by name: what a test and a script share lives in
  `jaxrod/_reference/`;
- no script edits `sys.path` (a script's own folder is `sys.path[0]` when it runs, so the scripts of one
  folder import each other; the rest comes from the installed `jaxrod`);
- the library never imports `jaxrod._reference` (it is for the tests and the scripts only);
- every path to a file of the repository in the docs and the docstrings exists
  (`scripts/tools/check_paths.py`).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = sorted((ROOT / "tests").rglob("*.py"))
SCRIPTS = sorted((ROOT / "scripts").rglob("*.py"))
LIBRARY = sorted(p for p in (ROOT / "jaxrod").rglob("*.py") if "_reference" not in p.parts)

# The calls that run a file's code given its path.
LOADERS = {"spec_from_file_location", "SourceFileLoader", "run_path", "run_module", "load_source"}
SYS_PATH_EDITS = {"insert", "append", "extend", "remove", "pop", "clear", "__setitem__", "__iadd__"}


def rel(path):
    return str(path.relative_to(ROOT))


def dotted(node) -> str:
    """`a.b.c` for a chain of attributes on a name, else ''."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return ""


def imported(tree) -> set[str]:
    """The module names imported in `tree` (absolute, as written)."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module)
    return names


def script_loads(tree) -> list[str]:
    """What in `tree` loads code by path: loader calls, `runpy`, `exec`, `importlib.machinery`."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = dotted(node.func)
            if name.split(".")[-1] in LOADERS or name in ("exec", "execfile"):
                found.append(f"line {node.lineno}: {name}(...)")
    found += [
        f"imports {m}" for m in imported(tree) if m.split(".")[0] == "runpy" or m == "importlib.machinery"
    ]
    return found


def sys_path_edits(tree) -> list[str]:
    """The statements of `tree` that change `sys.path` (a call of one of its methods, an assignment to
    it or to an item or slice of it, `site.addsitedir`)."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = dotted(node.func)
            if (
                name.startswith("sys.path.")
                and name.split(".")[-1] in SYS_PATH_EDITS
                or name == "site.addsitedir"
            ):
                found.append(f"line {node.lineno}: {name}(...)")
        elif isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                base = t.value if isinstance(t, ast.Subscript) else t
                if dotted(base) == "sys.path":
                    found.append(f"line {node.lineno}: assignment to sys.path")
    return found


def parse(path):
    return ast.parse(path.read_text(), filename=str(path))


def test_the_rules_see_what_they_forbid():
    """The three detectors on the forms that the tests and scripts used before issue 27 (and a few
    more): each is found, and the allowed forms are not."""
    bad_test = ast.parse(
        "import importlib.util, runpy\n"
        "spec = importlib.util.spec_from_file_location('v', 'scripts/<name>.py')\n"
        "runpy.run_path('scripts/<name>.py')\n"
        "exec(open('scripts/<name>.py').read())\n"
    )
    assert len(script_loads(bad_test)) == 4
    bad_script = ast.parse(
        "import sys\nsys.path.insert(0, 'tests')\nsys.path.append('x')\nsys.path[:0] = ['y']\n"
        "sys.path = ['z']\nsys.path += ['w']\n"
    )
    assert len(sys_path_edits(bad_script)) == 5
    fine = ast.parse("import sys, importlib\nprint(sys.path[0])\nimportlib.import_module('jaxrod.io')\n")
    assert script_loads(fine) == [] and sys_path_edits(fine) == []


def test_no_test_loads_a_script():
    scripts = {p.stem for p in SCRIPTS}
    offenders = {}
    for path in TESTS:
        tree = parse(path)
        found = script_loads(tree)
        found += [f"imports {m}" for m in imported(tree) if m.split(".")[0] in scripts | {"scripts"}]
        if found:
            offenders[rel(path)] = found
    assert offenders == {}, f"tests that load scripts (import from jaxrod._reference instead): {offenders}"


def test_no_script_edits_sys_path():
    tests = {p.stem for p in TESTS}
    offenders = {}
    for path in SCRIPTS:
        tree = parse(path)
        found = sys_path_edits(tree)
        found += [f"imports {m}" for m in imported(tree) if m.split(".")[0] in tests | {"tests"}]
        if found:
            offenders[rel(path)] = found
    assert offenders == {}, f"scripts that edit sys.path or import tests (use jaxrod._reference): {offenders}"


def test_the_library_never_imports_the_references():
    users = []
    for path in LIBRARY:
        tree = parse(path)
        names = imported(tree)
        relative = {
            node.module or ""
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and node.level > 0
        }
        if any(m.startswith("jaxrod._reference") for m in names) or any(
            m.startswith("_reference") for m in relative
        ):
            users.append(rel(path))
    assert users == []


def test_every_path_named_in_the_docs_exists():
    """`scripts/tools/check_paths.py` finds no path to a missing file of the repository in the pages,
    the docstrings and the notebooks' text (it needs no jax: a subprocess costs a fraction of a second)."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "tools" / "check_paths.py")], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout
