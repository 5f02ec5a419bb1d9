"""jaxrod: a differentiable JAX solver for generalized Kirchhoff rods with bend and twist in fluid.

The model is that of Lim, Ferent, Wang & Peskin, *Dynamics of a closed rod with twist and bend in
fluid*, SIAM J. Sci. Comput. 31(1):273–302 (2008). The equations that the docstrings cite by number are
stated, with those numbers, on the docs' model page (`docs/model.md`).

The subpackages follow the data flow of one time step, rod → loads → spread → fluid → interpolate →
rod update:

| subpackage | what |
|---|---|
| `jaxrod.rod` | the rod (X at half-integer nodes, triads D at integer nodes), moduli, rotations |
| `jaxrod.loads` | the energy of eq. (70) and the forces and couples from it by AD |
| `jaxrod.coupling` | the regularized delta; spreading and interpolation (eqs. 93–98) |
| `jaxrod.fluid` | the periodic grid and its operators, Stokes and Navier–Stokes (eqs. 99–101) |
| `jaxrod.scene` | the fluid models (each owns its part of the step), `Scene`, `State` |
| `jaxrod.integrate` | `step`, the steppers (`Midpoint`, `RKC`, `Adaptive`), stability, `solve`, `simulate` |
| `jaxrod.statics` | equilibria (`relax`) and their stability (Michell's threshold) |
| `jaxrod.inverse` | named parameters, `fit`, `ensemble` |
| `jaxrod.analysis` | analytic solutions, diagnostics, topology |
| `jaxrod.output` | `Trajectory`, the HDF5 files, plots |
| `jaxrod.frontends` | the command line, its presets, the demos |

Every public name is importable from `jaxrod` itself (the flat namespace below); so are the public
modules `jaxrod.io`, `jaxrod.presets`, `jaxrod.diagnostics`, `jaxrod.topology`, `jaxrod.analytic`,
`jaxrod.parameters`, `jaxrod.timestep`, `jaxrod.chebyshev` and `jaxrod.scene`.
"""

import sys as _sys
from importlib import metadata as _metadata

# The public modules, by their short names (`import jaxrod.io`, `from jaxrod.timestep import ...`).
from . import scene as scene
from ._declare import Parameter as Parameter
from .analysis import analytic as analytic
from .analysis import diagnostics as diagnostics
from .analysis import topology as topology

# Immersed-boundary coupling: spread and interpolate (eqs. 93–98).
from .coupling.delta import Delta as Delta
from .coupling.ib import CoupleSupport as CoupleSupport
from .coupling.ib import Support as Support
from .coupling.ib import angular_velocity as angular_velocity
from .coupling.ib import couple_interpolate as couple_interpolate
from .coupling.ib import couple_spread as couple_spread
from .coupling.ib import couple_support as couple_support
from .coupling.ib import interpolate as interpolate
from .coupling.ib import spread as spread
from .coupling.ib import spread_couple as spread_couple
from .coupling.ib import support as support

# Fluid: the grid and its operators, Stokes and Navier–Stokes (eqs. 99–101).
from .fluid.grid import Grid as Grid
from .fluid.grid import curl as curl
from .fluid.grid import divergence as divergence
from .fluid.grid import gradient as gradient
from .fluid.grid import laplacian as laplacian
from .fluid.navier_stokes import advection as advection
from .fluid.navier_stokes import kinetic_energy as kinetic_energy
from .fluid.navier_stokes import navier_stokes_solve as navier_stokes_solve
from .fluid.navier_stokes import navier_stokes_step as navier_stokes_step
from .fluid.stokes import stokes_solve as stokes_solve

# Time integration: the step, the steppers, stability, the drivers.
from .integrate import chebyshev as chebyshev
from .integrate import timestep as timestep
from .integrate.adaptive import Adaptive as Adaptive
from .integrate.chebyshev import RKC as RKC
from .integrate.chebyshev import rkc_step as rkc_step
from .integrate.chebyshev import spectral_radius as spectral_radius
from .integrate.compilation import enable_compilation_cache as enable_compilation_cache
from .integrate.drivers import NonFiniteError as NonFiniteError
from .integrate.drivers import simulate as simulate
from .integrate.drivers import solve as solve
from .integrate.step import step as step
from .integrate.steppers import AbstractStepper as AbstractStepper
from .integrate.steppers import Midpoint as Midpoint
from .integrate.timestep import StabilityError as StabilityError
from .integrate.timestep import StabilityWarning as StabilityWarning
from .integrate.timestep import stable_dt as stable_dt

# Inverse problems: named parameters, fitting, ensembles.
from .inverse import parameters as parameters
from .inverse.ensemble import ensemble as ensemble
from .inverse.ensemble import stack as stack
from .inverse.fit import FitResult as FitResult
from .inverse.fit import fit as fit
from .inverse.parameters import get_parameter as get_parameter
from .inverse.parameters import set_parameter as set_parameter
from .loads.contact import Contact as Contact

# Loads: the energy of eq. (70), the energy terms, forces and couples by AD.
from .loads.energy import curvatures as curvatures
from .loads.energy import energy as energy
from .loads.energy import shear_strains as shear_strains
from .loads.energy import strain_energy as strain_energy
from .loads.energy import strains as strains
from .loads.loads import energy_gradient as energy_gradient
from .loads.loads import internal_loads as internal_loads
from .loads.loads import link_frames as link_frames
from .loads.loads import rod_loads as rod_loads
from .loads.terms import AbstractTerm as AbstractTerm
from .loads.terms import BodyForce as BodyForce
from .loads.terms import Motor as Motor
from .loads.terms import Tether as Tether

# Output: trajectories and files.
from .output import io as io
from .output.io import FileFormatError as FileFormatError
from .output.io import ResumeError as ResumeError
from .output.io import load as load
from .output.trajectory import Trajectory as Trajectory

# The rod: configuration, moduli, rotations.
from .rod.rod import Moduli as Moduli
from .rod.rod import Rod as Rod
from .rod.rod import helix as helix
from .rod.rod import ring as ring
from .rod.rod import straight as straight
from .rod.rotation import expmap as expmap
from .rod.rotation import rotate_triads as rotate_triads

# Scenes: the fluid models and the state.
from .scene.fluids import AbstractFluid as AbstractFluid
from .scene.fluids import AbstractQuasiStatic as AbstractQuasiStatic
from .scene.fluids import Dry as Dry
from .scene.fluids import NavierStokes as NavierStokes
from .scene.fluids import Stokes as Stokes
from .scene.scene import Scene as Scene
from .scene.state import State as State
from .scene.state import advance as advance

# Statics: equilibria and their linear stability.
from .statics.linear_stability import MichellThreshold as MichellThreshold
from .statics.linear_stability import Stability as Stability
from .statics.linear_stability import ZeroModes as ZeroModes
from .statics.linear_stability import fourier_mode as fourier_mode
from .statics.linear_stability import michell_scan as michell_scan
from .statics.linear_stability import michell_threshold as michell_threshold
from .statics.linear_stability import stability as stability
from .statics.relax import RelaxInfo as RelaxInfo
from .statics.relax import relax as relax


def __getattr__(name: str):
    """`jaxrod.presets` loads on first use (PEP 562): `import jaxrod` needs no front end. `import
    jaxrod.presets` and `from jaxrod import presets` find `jaxrod/presets.py`, which is that module."""
    if name == "presets":
        import importlib

        return importlib.import_module(f"{__name__}.presets")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


for _module in (analytic, chebyshev, diagnostics, io, parameters, timestep, topology):
    _sys.modules.setdefault(f"{__name__}.{_module.__name__.rsplit('.', 1)[1]}", _module)
del _module

try:
    __version__ = _metadata.version("jaxrod")
except _metadata.PackageNotFoundError:  # pragma: no cover
    __version__ = "0.0.0"
