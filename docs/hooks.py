"""MkDocs hooks of the jaxrod documentation (registered in mkdocs.yml under `hooks:`).

1. **Tables from the code**, so that they never go stale. A page may hold these markers, each alone on
   its line:

   - `<!-- jaxrod:key-table -->`: every config key of the command line, as a Markdown table parsed from
     `jaxrod.presets.key_table()` (the table `jaxrod presets` prints), with the printed text itself in a
     collapsed block below it;
   - `<!-- jaxrod:presets -->`: every preset of `jaxrod.presets.PRESETS` with its description
     (`DESCRIPTIONS`) and its full config as a TOML file (`as_toml(config(name))`, what
     `jaxrod presets NAME` prints);
   - `<!-- jaxrod:cli-help COMMAND -->`: the `--help` text of `jaxrod COMMAND` (`jaxrod --help` for
     `main`), from the command line's own argparse parser.

2. **API coverage.** Every name that `jaxrod/__init__.py` exports (`from .x import y as y`) must appear as
   `::: jaxrod.NAME` in one of `docs/api/*.md`; a missing one is a warning, which fails the strict
   build, and the warning names the missing ones.

The hooks import jaxrod from the repository this file belongs to (its parent folder is put first on
`sys.path`), whether or not the package is installed; an import error stops the build with its message.
"""

from __future__ import annotations

import ast
import contextlib
import importlib
import io
import logging
import os
import re
import sys
from pathlib import Path

from mkdocs.exceptions import PluginError

log = logging.getLogger("mkdocs.hooks.jaxrod")

ROOT = Path(__file__).resolve().parent.parent  # the repository: docs/hooks.py -> .
CLI_COMMANDS = ("main", "run", "resume", "plot", "info", "presets")

_MARKER = re.compile(r"^<!--\s*jaxrod:([\w-]+)(?:\s+([\w-]+))?\s*-->[ \t]*$", re.MULTILINE)
_DIRECTIVE = re.compile(r"^:::[ \t]+jaxrod\.([A-Za-z_]\w*)[ \t]*$")


# --- importing jaxrod -------------------------------------------------------------------------------


def _import(name: str):
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    try:
        return importlib.import_module(name)
    except Exception as e:  # any failure of the package's import is the build's failure
        raise PluginError(
            f"docs/hooks.py: cannot import {name} from {ROOT} ({type(e).__name__}: {e}). The generated "
            "tables need the package: build with the project's environment (make docs)."
        ) from e


def _presets():
    return _import("jaxrod").presets


def _cli():
    _import("jaxrod")  # the package itself fails: report that error
    return importlib.import_module("jaxrod.frontends.cli")


def exported_names() -> list[str]:
    """The names `jaxrod/__init__.py` exports: `from .module import name as name` (read, not imported)."""
    tree = ast.parse((ROOT / "jaxrod" / "__init__.py").read_text(encoding="utf-8"))
    names = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names += [a.asname or a.name for a in node.names if not (a.asname or a.name).startswith("_")]
    return sorted(set(names))


# --- generated Markdown -----------------------------------------------------------------------------


def _cell(text: str) -> str:
    return text.strip().replace("|", r"\|")


def key_table_markdown() -> str:
    """`jaxrod.presets.key_table()` as a Markdown table, its printed text in a collapsed block.

    The printed table pads every column to its width and separates columns by two spaces, so each
    column starts where its header starts; the lines after the first blank line are notes."""
    text = _presets().key_table()
    table, _, notes = text.partition("\n\n")
    lines = table.splitlines()
    header = lines[0]
    starts = [m.start() for m in re.finditer(r"(?:^|(?<=  ))\S", header)]
    labels = [header[a:b].strip() for a, b in zip(starts, starts[1:] + [None])]
    out = []
    if len(labels) >= 2 and labels[0] == "KEY":
        rows = [[line[a:b] for a, b in zip(starts, starts[1:] + [None])] for line in lines[1:]]
        out.append("| " + " | ".join(label.capitalize() for label in labels) + " |")
        out.append("|" + "---|" * len(labels))
        for row in rows:
            cells = [_cell(c) for c in row]
            cells[0] = f"`{cells[0]}`"
            out.append("| " + " | ".join(cells) + " |")
        if notes.strip():
            out += ["", " ".join(notes.split())]
    else:  # a format this parser does not know: show the text as it is printed
        log.warning("docs/hooks.py: key_table() has an unexpected header %r; showing it as text", header)
    out += ["", '??? note "The same table as `jaxrod presets` prints it"', "", "    ```text"]
    out += [f"    {line}" if line else "" for line in text.splitlines()]
    out += ["    ```"]
    return "\n".join(out)


def presets_markdown() -> str:
    """Every preset: its description and its full config as TOML (`jaxrod presets NAME`)."""
    p = _presets()
    out = []
    for name in p.PRESETS:
        out += [f"### `{name}`", "", p.DESCRIPTIONS.get(name, ""), ""]
        out += [f'??? example "`jaxrod presets {name}`: the full config"', "", "    ```toml"]
        out += [f"    {line}" for line in p.as_toml(p.config(name)).splitlines()]
        out += ["    ```", ""]
    return "\n".join(out).rstrip()


def cli_help_markdown(command: str | None) -> str:
    """The `--help` text of `jaxrod COMMAND` (of `jaxrod` itself for `main`), as printed in 100 columns;
    the key table in `jaxrod run --help` is replaced by a pointer to the table on the page."""
    command = command or "main"
    if command not in CLI_COMMANDS:
        raise PluginError(f"docs/hooks.py: unknown command {command!r} in jaxrod:cli-help ({CLI_COMMANDS})")
    cli = _cli()
    argv = ["--help"] if command == "main" else [command, "--help"]
    buf = io.StringIO()
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"
    try:
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
            code = cli.main(argv)
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    text = buf.getvalue()
    if code not in (0, None) or not text.strip():
        raise PluginError(f"docs/hooks.py: `jaxrod {' '.join(argv)}` exited with {code!r}")
    keys = _presets().key_table()
    if keys in text:
        text = text.replace(keys, "(every key: see the table under Config keys below)")
    return "```text\n" + text.rstrip() + "\n```"


# --- the hooks --------------------------------------------------------------------------------------


def on_config(config):
    _import("jaxrod")  # fail early, with the import's own message
    return config


def on_files(files, config):
    """API coverage: every exported name documented as `::: jaxrod.NAME` in docs/api/*.md."""
    documented = set()
    for page in sorted((Path(config["docs_dir"]) / "api").glob("*.md")):
        for line in page.read_text(encoding="utf-8").splitlines():
            m = _DIRECTIVE.match(line)
            if m:
                documented.add(m.group(1))
    missing = [n for n in exported_names() if n not in documented]
    if missing:
        log.warning(
            "API reference: jaxrod exports %s but docs/api/*.md has no `::: jaxrod.NAME` for %s; add each "
            "to the page of its topic (docs/api/index.md lists them).",
            ", ".join(missing),
            "it" if len(missing) == 1 else "them",
        )
    return files


def on_page_markdown(markdown, page, config, files):
    def replace(m):
        kind, arg = m.group(1), m.group(2)
        if kind == "key-table":
            return key_table_markdown()
        if kind == "presets":
            return presets_markdown()
        if kind == "cli-help":
            return cli_help_markdown(arg)
        raise PluginError(f"docs/hooks.py: unknown marker jaxrod:{kind} in {page.file.src_uri}")

    return _MARKER.sub(replace, markdown)
