"""jaxrod: a differentiable JAX solver for generalized Kirchhoff rods with bend and twist in fluid.

The model is that of Lim, Ferent, Wang & Peskin, SIAM J. Sci. Comput. 31(1):273–302 (2008); equation
numbers in the docstrings refer to Peskin's notes (`shared/seed/kirchhoff-rod-notes.md`).
"""

from importlib.metadata import PackageNotFoundError, version

from . import analytic as analytic
from . import chebyshev as chebyshev
from . import diagnostics as diagnostics
from . import io as io
from . import parameters as parameters
from . import presets as presets
from . import scene as scene
from . import timestep as timestep
from . import topology as topology
from .chebyshev import rkc_step as rkc_step
from .chebyshev import spectral_radius as spectral_radius
from .delta import Delta as Delta
from .energy import curvatures as curvatures
from .energy import energy as energy
from .energy import shear_strains as shear_strains
from .energy import strain_energy as strain_energy
from .energy import strains as strains
from .ensemble import ensemble as ensemble
from .ensemble import stack as stack
from .fit import FitResult as FitResult
from .fit import fit as fit
from .fluid import advection as advection
from .fluid import kinetic_energy as kinetic_energy
from .fluid import navier_stokes_solve as navier_stokes_solve
from .fluid import navier_stokes_step as navier_stokes_step
from .fluid import stokes_solve as stokes_solve
from .grid import Grid as Grid
from .grid import curl as curl
from .grid import divergence as divergence
from .grid import gradient as gradient
from .grid import laplacian as laplacian
from .ib import CoupleSupport as CoupleSupport
from .ib import Support as Support
from .ib import angular_velocity as angular_velocity
from .ib import couple_interpolate as couple_interpolate
from .ib import couple_spread as couple_spread
from .ib import couple_support as couple_support
from .ib import interpolate as interpolate
from .ib import spread as spread
from .ib import spread_couple as spread_couple
from .ib import support as support
from .integrate import NonFiniteError as NonFiniteError
from .integrate import simulate as simulate
from .integrate import solve as solve
from .io import FileFormatError as FileFormatError
from .io import ResumeError as ResumeError
from .io import load as load
from .linear_stability import MichellThreshold as MichellThreshold
from .linear_stability import Stability as Stability
from .linear_stability import ZeroModes as ZeroModes
from .linear_stability import fourier_mode as fourier_mode
from .linear_stability import michell_scan as michell_scan
from .linear_stability import michell_threshold as michell_threshold
from .linear_stability import stability as stability
from .loads import energy_gradient as energy_gradient
from .loads import internal_loads as internal_loads
from .loads import link_frames as link_frames
from .loads import rod_loads as rod_loads
from .parameters import get_parameter as get_parameter
from .parameters import set_parameter as set_parameter
from .relax import RelaxInfo as RelaxInfo
from .relax import relax as relax
from .rod import Moduli as Moduli
from .rod import Rod as Rod
from .rod import helix as helix
from .rod import ring as ring
from .rod import straight as straight
from .rotation import expmap as expmap
from .rotation import rotate_triads as rotate_triads
from .scene import AbstractFluid as AbstractFluid
from .scene import Dry as Dry
from .scene import NavierStokes as NavierStokes
from .scene import Scene as Scene
from .scene import Stokes as Stokes
from .step import State as State
from .step import step as step
from .timestep import StabilityWarning as StabilityWarning
from .timestep import stable_dt as stable_dt
from .trajectory import Trajectory as Trajectory

try:
    __version__ = version("jaxrod")
except PackageNotFoundError:  # pragma: no cover
    __version__ = "0.0.0"
