"""The notebooks run from top to bottom (CI size) without errors."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))
# One to two minutes each on 2 CPUs (01: the relaxations and threshold scans of the homework; 02: NS and
# Stokes runs of the Michell ring; 03: a
# 300-iteration fit plus L-BFGS fits; 04: an 8-member, 4000-step ensemble; 05: Levenberg–Marquardt fits
# through RKC in Stokes flow, 3 min alone; 06: linked rings with contact and a driven rod; 07: a helix
# swimming in open water and a cilium on a wall, ~75 s; 08: thermal seed ensembles of a ring, a filament
# and a DNA minicircle, ~85 s, 145 s at a load of 8; 09: a projected, noisy "movie" of a buckling ring
# in Stokes flow, a fit with the twist unknown (a scan over Lk) and one with it known, 619 s at a load
# of 9 on 2 cores, its unknown-twist fit cell alone 352-491 s, hence the cell timeout of 1200 s as in
# scripts/tools/run_notebooks.py): run with the slow studies, which CI runs after `make test`.
SLOW = {
    "01_ring_equilibria.ipynb",
    "02_michell_instability.ipynb",
    "03_fit_moduli.ipynb",
    "04_twist_ensemble.ipynb",
    "05_fit_in_fluid.ipynb",
    "06_contact_and_motors.ipynb",
    "07_open_water.ipynb",
    "08_thermal_rods.ipynb",
    "09_fit_from_a_microscope.ipynb",
}
PARAMS = [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW else p for p in NOTEBOOKS]


@pytest.mark.parametrize("path", PARAMS, ids=lambda p: p.name)
def test_notebook_runs(path):
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute()  # raises CellExecutionError with the failing cell's traceback
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"
    ]
    assert not errors
