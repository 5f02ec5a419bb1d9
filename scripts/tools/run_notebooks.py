"""Execute the example notebooks in place, keeping their outputs (`make notebooks`).

The notebooks are committed executed, as diffrax and equinox do, so that a reader on the web or in the
documentation site (mkdocs-jupyter renders them without executing) sees every figure. This script
re-executes them from top to bottom with the project's kernel and writes them back; the tests execute
them too (`tests/test_notebooks.py`, with the slow studies).

Usage: `python scripts/tools/run_notebooks.py [NOTEBOOK ...]` (default: every `notebooks/*.ipynb`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]


def run(path: Path) -> float:
    nb = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    NotebookClient(
        nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    ).execute()
    for cell in nb.cells:  # execution timestamps only make the diffs noisy
        cell.get("metadata", {}).pop("execution", None)
    nbformat.write(nb, path)
    return time.perf_counter() - start


def main(argv: list[str]) -> int:
    paths = [Path(a) for a in argv] or sorted((ROOT / "notebooks").glob("*.ipynb"))
    for p in paths:
        print(f"{p.name}: {run(p):.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
