"""Render README.md from README.in.md, its figures read from scripts/results (GitHub shows README.md).

`{{ EXPR }}` in README.in.md is a figure of a results file, e.g. `{{ bench_fit("rkc.fit.wall_s", ".0f") }}`
(the syntax is that of the docs pages: docs/hooks.py, "Figures from the results files"). The docs build
(`make docs`) fails when README.md is not what this script writes.

Usage: `.venv/bin/python scripts/tools/render_readme.py` writes README.md; `--check` only compares and
exits with 1, and a message, when README.md differs, or 2 when a figure of README.in.md or of a docs page
(docs/*.md) cannot be read from its results file.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _hooks():
    spec = importlib.util.spec_from_file_location("jaxrod_docs_hooks", ROOT / "docs" / "hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 when README.md differs")
    args = parser.parse_args(argv)
    hooks = _hooks()
    try:
        text = hooks.render_readme()
    except hooks.FigureError as e:
        print(f"render_readme: {e}", file=sys.stderr)
        return 2
    readme = ROOT / "README.md"
    if args.check:
        try:
            for page in sorted((ROOT / "docs").glob("*.md")):
                hooks.render_figures(page.read_text(encoding="utf-8"), f"docs/{page.name}")
        except hooks.FigureError as e:
            print(f"render_readme: {e}", file=sys.stderr)
            return 2
        if readme.read_text(encoding="utf-8") != text:
            print(
                "render_readme: README.md differs from README.in.md rendered with scripts/results; run "
                "`.venv/bin/python scripts/tools/render_readme.py`",
                file=sys.stderr,
            )
            return 1
        print("README.md is up to date")
        return 0
    missing = hooks.missing_paths(text)
    if missing:
        print(f"render_readme: README.in.md names missing paths: {', '.join(missing)}", file=sys.stderr)
    readme.write_text(text, encoding="utf-8")
    print(f"wrote {readme.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
