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

2. **Figures from the results files** (`docs/results/*.json`, written by the scripts), so that no
   figure is copied by hand. `{{ EXPR }}` anywhere in a page (and in `README.in.md`, which
   `scripts/tools/render_readme.py` renders into `README.md`) is replaced by the value of EXPR, a Python
   expression over these names:

   - each results file by its stem, e.g. `bench_fit`: `bench_fit("rkc.fit.wall_s", ".0f")` formats a
     value; `bench_fit.v("rkc.fit.wall_s")` is the raw value, for arithmetic; `bench_fit.measured` is the
     sentence "measured on MACHINE, DATE (`SCRIPT`)" to show once per table or figure;
   - `result("bench_fit.json", PATH, FMT)`, the same by file name; `f(x, FMT)` formats a computed number;
     `sources(bench_fit, bench_grad, ...)` is one sentence for a table from several files, each machine
     named once, each script with its date; `down(x, 3)` and `up(x, 3)` round a bound the safe way
     ("≥ 0.625" for 0.62589).

   PATH is a dotted path into the JSON: `cases.Hopf link, contact.min_distance`, `results[0].n`,
   `results[n=64,dtype=float64].stokes_s` (the element of a list whose fields match, compared as text:
   `[offset_h=[0.0, 0.0]]`, `[variant=stokes, no couples]`),
   `results[*].ratio`, `results[model=dry,*].ratio` or `groups.*.none.median` (every element or
   every match: a list), `["a.b"]` for a key with a dot.
   A list-valued path takes `agg=`: "min", "max", "median", "range" (min–max), "last", "first", or
   "maxabs" (a list of lists is flattened first); `median` is also a name of the expressions.
   FMT is a format spec (`.3g`, keeping its zeros: 0.530; `.2f`; `.1e`; `,.0f` with thin-space
   thousands), optionally followed by a unit that scales the value: `".3g ms"` (×10³, "ms" appended),
   `µs`, `ns`, `s`, `MiB`, `%` (×100), `×`.
   The machine is the file's `machine` field (its `cpu_model` and core count, the jax version, the
   backend); the date is the git commit date of the results file (`git log -1 --format=%cs`), or its
   modification date when it is not committed; the script is found under `scripts/` by the file's stem.
   A missing file, key or list element, or an expression that fails, fails the build with its page,
   its expression and what is there.

3. **Paths that exist.** Every path of a repository file that a page names in a code span or a link
   (`tests/....py`, `scripts/....py`, `jaxrod/....py`, `notebooks/....ipynb`, `docs/...`,
   `scripts/results/...`) must exist: the missing ones are listed in one warning, which fails the strict
   build.

4. **README.md is rendered.** The build fails when `README.md` differs from `README.in.md` rendered
   with the results files (`scripts/tools/render_readme.py` writes it).

5. **API coverage.** Every name that `jaxrod/__init__.py` exports (`from .x import y as y`) must appear as
   `::: jaxrod.NAME` in one of `docs/api/*.md`; a missing one is a warning, which fails the strict
   build, and the warning names the missing ones.

The hooks import jaxrod from the repository this file belongs to (its parent folder is put first on
`sys.path`), whether or not the package is installed; an import error stops the build with its message.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import importlib
import io
import json
import logging
import math
import os
import re
import statistics
import sys
from pathlib import Path

from mkdocs.exceptions import PluginError

log = logging.getLogger("mkdocs.hooks.jaxrod")

ROOT = Path(__file__).resolve().parent.parent  # the repository: docs/hooks.py -> .
CLI_COMMANDS = ("main", "run", "resume", "fit", "plot", "info", "presets")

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


# --- figures from the results files -----------------------------------------------------------------

RESULTS = ROOT / "scripts" / "results"
_EXPR = re.compile(r"\{\{(.+?)\}\}", re.DOTALL)
_UNITS = {"s": 1.0, "ms": 1e3, "µs": 1e6, "us": 1e6, "ns": 1e9, "MiB": 2.0**-20, "%": 100.0, "×": 1.0}
_AGG = {
    "median": statistics.median,
    "min": min,
    "max": max,
    "first": lambda xs: xs[0],
    "last": lambda xs: xs[-1],
    "maxabs": lambda xs: max(abs(x) for x in xs),
}


class FigureError(Exception):
    """A figure that cannot be read: its message says which file, path and what is there."""


def _segments(path: str) -> list[str]:
    """`a.b[0].c["d.e"]` -> ["a", "b", "[0]", "c", "d.e"]."""
    out, i, key = [], 0, ""
    while i < len(path):
        ch = path[i]
        if ch == ".":
            if key:
                out.append(key)
            key, i = "", i + 1
        elif ch == "[":
            if key:
                out.append(key)
            key = ""
            depth, j = 0, i
            for j in range(i, len(path)):  # the matching bracket: a value may be a list, [0.0, 0.0]
                depth += {"[": 1, "]": -1}.get(path[j], 0)
                if depth == 0:
                    break
            inner = path[i + 1 : j]
            if inner[:1] in "\"'":
                out.append(inner[1:-1])
            else:
                out.append(f"[{inner}]")
            i = j + 1
        else:
            key += ch
            i += 1
    if key:
        out.append(key)
    return out


def _show(node) -> str:
    if isinstance(node, dict):
        keys = list(node)
        return "keys " + ", ".join(repr(k) for k in keys[:30]) + (" ..." if len(keys) > 30 else "")
    if isinstance(node, list):
        return f"a list of {len(node)}"
    return repr(node)


def _lookup(node, segments: list[str], where: str):
    for n, seg in enumerate(segments):
        here = f"{where}: after {'.'.join(segments[:n]) or 'the top'}"
        if seg in ("*", "[*]"):
            items = list(node.values()) if isinstance(node, dict) else node
            if not isinstance(items, list):
                raise FigureError(f"{here}: '*' needs a list or an object, found {_show(node)}")
            return [_lookup(x, segments[n + 1 :], where) for x in items]
        if seg.startswith("[") and seg.endswith("]") and isinstance(node, list):
            inner = seg[1:-1]
            if re.fullmatch(r"-?\d+", inner):
                k = int(inner)
                if not -len(node) <= k < len(node):
                    raise FigureError(f"{here}: index {k} outside {_show(node)}")
                node = node[k]
                continue
            parts: list[str] = []
            for piece in inner.split(","):  # a value may hold a comma: "variant=stokes, no couples"
                if parts and "=" not in piece and piece != "*":
                    parts[-1] += "," + piece
                else:
                    parts.append(piece)
            every = "*" in parts
            wanted = dict(kv.split("=", 1) for kv in parts if kv != "*")
            hits = [
                x
                for x in node
                if isinstance(x, dict) and all(k in x and str(x[k]) == v for k, v in wanted.items())
            ]
            if every:
                return [_lookup(x, segments[n + 1 :], where) for x in hits]
            if len(hits) != 1:
                raise FigureError(f"{here}: {len(hits)} elements match [{inner}] (need 1) in {_show(node)}")
            node = hits[0]
            continue
        if isinstance(node, dict) and seg in node:
            node = node[seg]
            continue
        raise FigureError(f"{here}: no {seg!r}; there are {_show(node)}")
    return node


def _number(x, spec: str) -> str:
    if not isinstance(x, (int, float)) or isinstance(x, bool):
        raise FigureError(f"format {spec!r} needs a number, found {x!r:.80}")
    if x == 0 and spec[-1:] in "eEgG":  # an exact zero, not 0e0 or 0.00
        return "0"
    if re.search(r"\.\d+g$", spec) and "#" not in spec:  # significant figures keep their zeros: 0.530, 34.0
        spec = "#" + spec
    text = format(x, spec).replace(",", "\u2009")
    if spec.endswith("g") and text.endswith("."):  # 204., the alternate form's point without digits
        text = text[:-1]
    if text.startswith("-"):  # the minus sign of the pages, not a hyphen
        text = "\u2212" + text[1:]
    if "e" in text and "e" in spec.lower():  # 2.5e-15, not 2.5e-015 or 2.5e+00
        m, _, e = text.partition("e")
        text = f"{m}e{int(e)}"
    return text


def fmt(x, spec: str | None = None) -> str:
    """`x` formatted by `spec`: a format spec, then optionally a space and a unit (see the module doc).
    A pair `(lo, hi)` (what `agg="range"` gives) is written "lo–hi unit", or once when both agree."""
    if spec is None:
        return str(x)
    spec, _, unit = spec.partition(" ")
    if unit and unit not in _UNITS:
        raise FigureError(
            f"unknown unit {unit!r} in format {spec + ' ' + unit!r} (known: {', '.join(_UNITS)})"
        )
    if isinstance(x, list):
        raise FigureError(f"a list {x!r:.80} needs agg= (min, max, range, first, last, maxabs)")
    values = x if isinstance(x, tuple) else (x,)
    texts = [_number(v * _UNITS.get(unit, 1.0), spec) for v in values]
    text = texts[0] if len(set(texts)) == 1 else "–".join(texts)
    if unit in ("%", "×"):
        return text + unit
    return f"{text} {unit}" if unit else text


def _machine(meta) -> str:
    m = meta.get("machine")
    jax = meta.get("jax")
    if isinstance(m, dict):
        cpu = m.get("cpu_model") or m.get("processor") or m.get("platform") or m.get("machine") or "a CPU"
        cores = m.get("nproc") or m.get("cpu_count")
        kind = m.get("device_kind") or m.get("backend") or "cpu"
        jax = m.get("jax") or jax
        text = f"{cpu}, {cores} cores" if cores else cpu
        text += f", {kind}" if kind != "cpu" else ""
        env = m.get("environment")
        if env:
            text += ", " + ", ".join(f"{k} set" for k in env)
    elif isinstance(m, str) and m:
        text = m
    else:
        text = "a machine the file does not record"
    return text + (f", jax {jax}" if jax else "")


def _git_date(path: Path) -> str | None:
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        stamp = None
    return _git_date_cached(str(path), stamp)


@functools.cache
def _git_date_cached(path: str, stamp) -> str | None:
    import subprocess

    try:
        out = subprocess.run(
            ["git", "log", "-1", "--format=%cs", "--", path],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return out or None


def _script_of(stem: str) -> str | None:
    """The script under scripts/ that writes `stem`.json: the longest `_`-prefix of the stem that names
    one (bench_scenes_issue20 -> bench_scenes.py)."""
    parts = stem.split("_")
    for k in range(len(parts), 0, -1):
        name = "_".join(parts[:k]) + ".py"
        hits = sorted(p for p in (ROOT / "scripts").rglob(name) if "results" not in p.parts)
        if hits:
            return hits[0].relative_to(ROOT).as_posix()
    return None


class ResultsFile:
    """One `scripts/results/NAME.json`: `F(path, fmt, agg=)` formats, `F.v(path)` is the raw value."""

    def __init__(self, path: Path):
        self.path = path
        self.name = path.name
        self.stem = path.stem
        self._data = None

    @property
    def data(self):
        if self._data is None:
            try:
                self._data = json.loads(self.path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as e:
                raise FigureError(f"cannot read scripts/results/{self.name}: {e}") from e
        return self._data

    def v(self, path: str, agg: str | None = None):
        value = _lookup(self.data, _segments(path), f"scripts/results/{self.name} [{path}]")
        if agg is None:
            return value
        if not isinstance(value, list):
            raise FigureError(
                f"scripts/results/{self.name} [{path}]: agg={agg!r} needs a list, found {value!r:.80}"
            )
        flat = []
        for x in value:
            flat += x if isinstance(x, list) else [x]
        if agg == "range":
            return (min(flat), max(flat))
        if agg not in _AGG:
            raise FigureError(f"unknown agg={agg!r} (known: range, {', '.join(_AGG)})")
        return _AGG[agg](flat)

    def __call__(self, path: str, spec: str | None = None, agg: str | None = None) -> str:
        value = self.v(path, agg)
        try:
            return fmt(value, spec)
        except FigureError as e:
            raise FigureError(f"scripts/results/{self.name} [{path}]: {e}") from None

    @property
    def date(self) -> str:
        d = _git_date(self.path)
        if d is None:
            import datetime

            d = datetime.date.fromtimestamp(self.path.stat().st_mtime).isoformat() + " (not committed)"
        return d

    @property
    def machine(self) -> str:
        return _machine(self.data)

    @property
    def script(self) -> str:
        s = _script_of(self.stem)
        if s is None:
            raise FigureError(
                f"no script under scripts/ writes scripts/results/{self.name} (looked for {self.stem}.py "
                "and the names its prefixes make)"
            )
        return s

    @property
    def measured(self) -> str:
        return f"measured on {self.machine}, {self.date} (`{self.script}` → `scripts/results/{self.name}`)"


def down(x: float, digits: int) -> float:
    """`x` rounded down to `digits` decimals, for a bound "≥ x" that must stay true when printed."""
    return math.floor(x * 10**digits) / 10**digits


def up(x: float, digits: int) -> float:
    """`x` rounded up to `digits` decimals, for a bound "≤ x"."""
    return math.ceil(x * 10**digits) / 10**digits


def sources(*files: ResultsFile) -> str:
    """One sentence for a table from several results files, each machine named once: "measured on
    M1: `scripts/a.py` (DATE), `scripts/b.py` (DATE); on M2: ..."."""
    groups: dict[str, list[str]] = {}
    for r in files:
        if not isinstance(r, ResultsFile):
            raise FigureError(f"sources() takes results files (their stems), got {r!r:.60}")
        item = f"`{r.script}` ({r.date})"
        if r.stem != Path(r.script).stem:
            item = f"`{r.script}` → `{r.name}` ({r.date})"
        groups.setdefault(r.machine, [])
        if item not in groups[r.machine]:
            groups[r.machine].append(item)
    return "measured on " + "; on ".join(f"{m}: {', '.join(items)}" for m, items in groups.items())


def _namespace() -> dict:
    files = {p.stem: ResultsFile(p) for p in sorted(RESULTS.glob("*.json"))}

    def result(name: str, path: str, spec: str | None = None, agg: str | None = None) -> str:
        stem = name[:-5] if name.endswith(".json") else name
        if stem not in files:
            raise FigureError(
                f"no results file scripts/results/{stem}.json (there are {', '.join(sorted(files))})"
            )
        return files[stem](path, spec, agg)

    return {
        "__builtins__": {
            "min": min,
            "max": max,
            "abs": abs,
            "round": round,
            "len": len,
            "sum": sum,
            "dict": dict,
            "all": all,
            "any": any,
        },
        "median": statistics.median,
        "result": result,
        "sources": sources,
        "down": down,
        "up": up,
        "f": fmt,
        **files,
    }


def render_figures(text: str, where: str) -> str:
    """Every `{{ EXPR }}` of `text` replaced by its value (see the module docstring); FigureError, naming
    `where`, for the first that fails."""
    ns = _namespace()
    errors = []

    def replace(m):
        expr = m.group(1).strip()
        try:
            value = eval(expr, ns)  # noqa: S307 -- the repository's own pages
        except FigureError as e:
            errors.append(f"{where}: {{{{ {expr} }}}}: {e}")
            return m.group(0)
        except NameError as e:
            errors.append(f"{where}: {{{{ {expr} }}}}: {e}: no results file scripts/results/{e.name}.json")
            return m.group(0)
        except Exception as e:
            errors.append(f"{where}: {{{{ {expr} }}}}: {type(e).__name__}: {e}")
            return m.group(0)
        return str(value)

    out = _EXPR.sub(replace, text)
    if errors:
        raise FigureError("figures from scripts/results failed:\n  " + "\n  ".join(errors))
    return out


def render_readme() -> str:
    """README.md as README.in.md renders: its `{{ ... }}` figures read from scripts/results."""
    src = (ROOT / "README.in.md").read_text(encoding="utf-8")
    body = render_figures(src, "README.in.md")
    return README_BANNER + body


README_BANNER = (
    "<!-- Generated from README.in.md by scripts/tools/render_readme.py: edit that file; the figures "
    "are read from scripts/results. -->\n"
)


# --- paths that exist -------------------------------------------------------------------------------

# A repository path in a page: under one of these folders, not inside a longer path or a URL
# (`/work/x/jaxrod/...`, `github.com/.../docs/...`), optionally behind `../` of a relative link.
_PATH = re.compile(r"(?<![\w/.\-])(?:\.\./)*((?:tests|scripts|jaxrod|notebooks|docs)/[\w./\-]*[\w/])")


def missing_paths(text: str) -> list[str]:
    """The repository paths that `text` names and the repository lacks, each once, in order.

    A path may end in `::name` (a test or function in it); a segment in capitals (`scripts/NAME.py`)
    is a placeholder and is not checked."""
    out = []
    for m in _PATH.finditer(text):
        path = m.group(1).rstrip(".")
        if any(re.fullmatch(r"[A-Z_]+(\.\w+)?", seg) for seg in path.split("/")):
            continue
        if not (ROOT / path).exists() and path not in out:
            out.append(path)
    return out


def _warn_missing(where: str, text: str) -> None:
    missing = missing_paths(text)
    if missing:
        log.warning(
            "%s names %d path%s that the repository does not have: %s",
            where,
            len(missing),
            "" if len(missing) == 1 else "s",
            ", ".join(missing),
        )


# --- the hooks --------------------------------------------------------------------------------------


def on_config(config):
    _import("jaxrod")  # fail early, with the import's own message
    try:
        readme = render_readme()
    except (FigureError, OSError) as e:
        raise PluginError(f"docs/hooks.py: README.in.md: {e}") from None
    if _git_date(ROOT / "README.in.md") is None:  # no git history (an export): the dates cannot be read
        log.info("docs/hooks.py: not a git checkout; README.md is not compared with README.in.md")
    elif (ROOT / "README.md").read_text(encoding="utf-8") != readme:
        raise PluginError(
            "docs/hooks.py: README.md is not README.in.md rendered with the results files (a figure "
            "changed, or README.md was edited by hand): edit README.in.md, then run "
            "`.venv/bin/python scripts/tools/render_readme.py`."
        )
    _warn_missing("README.md", readme)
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
    where = f"docs/{page.file.src_uri}"
    if page.file.src_uri.endswith(".md"):
        _warn_missing(where, markdown)
        try:
            markdown = render_figures(markdown, where)
        except FigureError as e:
            raise PluginError(f"docs/hooks.py: {e}") from None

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
