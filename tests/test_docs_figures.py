"""The figures of README.md and the docs pages are those of the results files (issue 27).

README.md is README.in.md rendered by scripts/tools/render_readme.py, its `{{ ... }}` figures read from
scripts/results/*.json; the docs pages use the same syntax and are rendered by docs/hooks.py when the
site is built. This test runs the tool's `--check` in a subprocess: it fails when README.md differs from
what the results files give (a results file was re-measured, or README.md was edited by hand), or when a
figure of README.in.md or of a page names a file or key that the results files lack.
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_and_pages_figures_match_results_files():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "tools" / "render_readme.py"), "--check"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr + proc.stdout
