"""List the paths to files of the repository that the docs and the docstrings name but that do not exist.

A path is a word that starts with one of the repository's top folders (`tests/`, `scripts/`, `jaxrod/`,
`notebooks/`, `docs/`), e.g. `tests/loads/test_energy.py` or `scripts/results/validate_whirl.json`, in:

- the pages `docs/**/*.md` and `README.md`;
- the text of every Python file under `jaxrod/`, `tests/` and `scripts/` (docstrings, comments);
- the shell scripts `scripts/**/*.sh`, the `Makefile` and the CI entry point `.ci/run`;
- the Markdown cells of `notebooks/*.ipynb`.

Patterns (`scripts/bench/bench_*.py`, `scripts/results/<name>.json`, `{name}`) are not paths and are
skipped. Prints each missing path with the file and line that names it; exits 1 if there is one, 0
otherwise. With `--fix`, a missing path whose file name belongs to exactly one file under the same top
folder (a file that moved, e.g. `tests/<name>.py` → `tests/<folder>/<name>.py`) is
rewritten in place (not in notebooks); the others are listed.

    python scripts/tools/check_paths.py [--fix]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOPS = ("tests", "scripts", "jaxrod", "notebooks", "docs")
# A path: a top folder, then path characters, ending in a word character or a slash (so that a
# sentence's full stop or a closing quote is not part of it). Not preceded by a path character: in
# `shared/seed/x.md` or `https://.../docs/x`, `docs/` is not a repository path. The characters of a
# pattern (*, <, {, ...) are taken in too, so that a pattern is seen whole and skipped.
PATH = re.compile(r"(?<![\w./~-])(?:" + "|".join(TOPS) + r")/[\w./*<>{}\[\]-]*[\w/*>}\]]")
NOT_A_PATH = re.compile(r"[*<>{}\[\]]")


def sources():
    """`(file, text)` for every file whose text is checked."""
    for path in sorted([*(ROOT / "docs").rglob("*.md"), ROOT / "README.md"]):
        yield path, path.read_text()
    for top in ("jaxrod", "tests", "scripts"):
        for path in sorted((ROOT / top).rglob("*.py")):
            yield path, path.read_text()
    for path in [*sorted((ROOT / "scripts").rglob("*.sh")), ROOT / "Makefile", ROOT / ".ci" / "run"]:
        if path.exists():
            yield path, path.read_text()
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        yield path, "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")


def missing():
    """`(file, line number, path)` for each path named that does not exist."""
    out = []
    for file, text in sources():
        for number, line in enumerate(text.splitlines(), 1):
            for m in PATH.finditer(line):
                # A pattern such as scripts/bench/bench_*.py or scripts/results/<name>.json is not a path.
                if NOT_A_PATH.search(m.group()):
                    continue
                if not (ROOT / m.group()).exists():
                    out.append((file.relative_to(ROOT), number, m.group()))
    return out


def moved_to(path: str) -> str | None:
    """The one file under `path`'s top folder with `path`'s file name, or None (none, or several)."""
    top, name = path.split("/", 1)[0], Path(path).name
    found = [p for p in (ROOT / top).rglob(name) if p.is_file() and ".venv" not in p.parts]
    return str(found[0].relative_to(ROOT)) if len(found) == 1 else None


def fix(rows):
    """Rewrite the moved paths of `rows` in their files; return the rows left."""
    left, edits = [], {}
    for file, number, path in rows:
        new = moved_to(path) if file.suffix != ".ipynb" else None
        if new is None:
            left.append((file, number, path))
        else:
            edits.setdefault(file, {})[(number, path)] = new
    for file, subs in edits.items():
        lines = (ROOT / file).read_text().splitlines(keepends=True)
        for (number, path), new in subs.items():
            exact = r"(?<![\w./~-])" + re.escape(path) + r"(?![\w/-])"
            lines[number - 1] = re.sub(exact, new, lines[number - 1])
            print(f"{file}:{number}: {path} -> {new}")
        (ROOT / file).write_text("".join(lines))
    return left


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fix", action="store_true", help="rewrite the paths of files that moved")
    args = p.parse_args(argv)
    rows = missing()
    if args.fix:
        rows = fix(rows)
    for file, number, path in rows:
        print(f"{file}:{number}: {path}")
    print(f"{len(rows)} missing path(s)" if rows else "every path named exists")
    return 1 if rows else 0


if __name__ == "__main__":
    sys.exit(main())
