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
| `jaxrod.fluid` | the periodic grid, Stokes and Navier–Stokes (eqs. 99–101); regularized Stokeslets |
| `jaxrod.scene` | the fluid models (each owns its part of the step), `Scene`, `State` |
| `jaxrod.integrate` | `step`, the steppers (`Midpoint`, `RKC`, `Adaptive`), stability, `solve`, `simulate` |
| `jaxrod.statics` | equilibria (`relax`) and their stability (Michell's threshold) |
| `jaxrod.inverse` | named parameters, `fit`, `ensemble` |
| `jaxrod.analysis` | analytic solutions, diagnostics, topology, the flow anywhere (`flow`) |
| `jaxrod.output` | `Trajectory`, the HDF5 files, plots |
| `jaxrod.frontends` | the command line, its presets, the demos |

Every public name is importable from `jaxrod` itself (the flat namespace of `_NAMES` below); so are
the public modules `jaxrod.io`, `jaxrod.presets`, `jaxrod.diagnostics`, `jaxrod.topology`,
`jaxrod.analytic`, `jaxrod.parameters`, `jaxrod.timestep`, `jaxrod.chebyshev` and `jaxrod.scene`
(`_MODULES`), as `jaxrod.io`, `import jaxrod.io` and `from jaxrod.io import load`.

Each name loads on first use (PEP 562): `import jaxrod` imports neither JAX nor any of jaxrod's modules,
so that `jaxrod --help` answers at once; `jaxrod.Rod` (or `from jaxrod import Rod`) imports the module
that defines it, and what that one needs. `dir(jaxrod)` lists every name, loaded or not.
"""

import importlib as _importlib
import sys as _sys
from importlib import machinery as _machinery
from typing import TYPE_CHECKING

# Every public name, and the module (relative to jaxrod) that defines it: one line each. A new name is a
# new line here and its import in the `TYPE_CHECKING` block below (tests/test_imports.py checks that the
# two agree).
_NAMES = dict(
    Parameter="._declare",
    # Immersed-boundary coupling: spread and interpolate (eqs. 93–98).
    Delta=".coupling.delta",
    CoupleSupport=".coupling.ib",
    Support=".coupling.ib",
    angular_velocity=".coupling.ib",
    couple_interpolate=".coupling.ib",
    couple_spread=".coupling.ib",
    couple_support=".coupling.ib",
    interpolate=".coupling.ib",
    spread=".coupling.ib",
    spread_couple=".coupling.ib",
    support=".coupling.ib",
    # Fluid: the grid and its operators, Stokes and Navier–Stokes (eqs. 99–101).
    Grid=".fluid.grid",
    curl=".fluid.grid",
    divergence=".fluid.grid",
    gradient=".fluid.grid",
    laplacian=".fluid.grid",
    advection=".fluid.navier_stokes",
    kinetic_energy=".fluid.navier_stokes",
    navier_stokes_solve=".fluid.navier_stokes",
    navier_stokes_step=".fluid.navier_stokes",
    stokes_solve=".fluid.stokes",
    # Time integration: the step, the steppers, stability, the drivers.
    Adaptive=".integrate.adaptive",
    RKC=".integrate.chebyshev",
    rkc_step=".integrate.chebyshev",
    spectral_radius=".integrate.chebyshev",
    enable_compilation_cache=".integrate.compilation",
    NonFiniteError=".integrate.drivers",
    simulate=".integrate.drivers",
    solve=".integrate.drivers",
    step=".integrate.step",
    AbstractStepper=".integrate.steppers",
    Midpoint=".integrate.steppers",
    StabilityError=".integrate.timestep",
    StabilityWarning=".integrate.timestep",
    stable_dt=".integrate.timestep",
    # Inverse problems: named parameters, fitting, ensembles.
    ensemble=".inverse.ensemble",
    stack=".inverse.ensemble",
    InitialState=".inverse.experiment",
    Observations=".inverse.experiment",
    observe=".inverse.experiment",
    FitResult=".inverse.fit",
    fit=".inverse.fit",
    get_parameter=".inverse.parameters",
    set_parameter=".inverse.parameters",
    # Loads: the energy of eq. (70), the energy terms, forces and couples by AD.
    Contact=".loads.contact",
    curvatures=".loads.energy",
    energy=".loads.energy",
    shear_strains=".loads.energy",
    strain_energy=".loads.energy",
    strains=".loads.energy",
    energy_gradient=".loads.loads",
    internal_loads=".loads.loads",
    link_frames=".loads.loads",
    rod_loads=".loads.loads",
    AbstractTerm=".loads.terms",
    BodyForce=".loads.terms",
    Clamp=".loads.terms",
    Motor=".loads.terms",
    PointCouple=".loads.point",
    PointForce=".loads.point",
    Tether=".loads.terms",
    # Output: trajectories and files.
    FileFormatError=".output.io",
    ResumeError=".output.io",
    load=".output.io",
    Trajectory=".output.trajectory",
    # The rod: configuration, moduli, rotations.
    Moduli=".rod.rod",
    Rod=".rod.rod",
    helix=".rod.rod",
    ring=".rod.rod",
    straight=".rod.rod",
    expmap=".rod.rotation",
    rotate_triads=".rod.rotation",
    # Scenes: the fluid models and the state.
    AbstractFluid=".scene.fluids",
    AbstractQuasiStatic=".scene.fluids",
    Dry=".scene.fluids",
    FreeSpace=".scene.free_space",
    NavierStokes=".scene.fluids",
    Stokes=".scene.fluids",
    Scene=".scene.scene",
    flow=".analysis.flow",
    State=".scene.state",
    advance=".scene.state",
    # Statics: equilibria and their linear stability.
    MichellThreshold=".statics.linear_stability",
    Stability=".statics.linear_stability",
    ZeroModes=".statics.linear_stability",
    fourier_mode=".statics.linear_stability",
    michell_scan=".statics.linear_stability",
    michell_threshold=".statics.linear_stability",
    stability=".statics.linear_stability",
    RelaxInfo=".statics.relax",
    relax=".statics.relax",
)

# The public modules, by their short names (`import jaxrod.io`, `from jaxrod.timestep import ...`).
_MODULES = dict(
    analytic=".analysis.analytic",
    chebyshev=".integrate.chebyshev",
    diagnostics=".analysis.diagnostics",
    io=".output.io",
    parameters=".inverse.parameters",
    presets=".frontends.presets",
    scene=".scene",
    timestep=".integrate.timestep",
    topology=".analysis.topology",
)

__all__ = sorted([*_NAMES, *_MODULES])

if TYPE_CHECKING:  # the same names for type checkers, editors and the API reference (griffe reads these)
    from . import scene as scene
    from ._declare import Parameter as Parameter
    from .analysis import analytic as analytic
    from .analysis import diagnostics as diagnostics
    from .analysis import topology as topology
    from .analysis.flow import flow as flow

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
    from .frontends import presets as presets
    from .integrate import chebyshev as chebyshev
    from .integrate import timestep as timestep

    # Time integration: the step, the steppers, stability, the drivers.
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
    from .inverse import parameters as parameters

    # Inverse problems: named parameters, fitting, ensembles.
    from .inverse.ensemble import ensemble as ensemble
    from .inverse.ensemble import stack as stack
    from .inverse.experiment import InitialState as InitialState
    from .inverse.experiment import Observations as Observations
    from .inverse.experiment import observe as observe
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
    from .loads.point import PointCouple as PointCouple
    from .loads.point import PointForce as PointForce
    from .loads.terms import AbstractTerm as AbstractTerm
    from .loads.terms import BodyForce as BodyForce
    from .loads.terms import Clamp as Clamp
    from .loads.terms import Motor as Motor
    from .loads.terms import Tether as Tether
    from .output import io as io

    # Output: trajectories and files.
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
    from .scene.free_space import FreeSpace as FreeSpace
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
del TYPE_CHECKING


def _module(short: str):
    """The public module `jaxrod.<short>`, imported, and in `sys.modules` under its short name too (one
    module under both names, so that monkeypatching one reaches the other)."""
    module = _importlib.import_module(_MODULES[short], __name__)
    _sys.modules.setdefault(f"{__name__}.{short}", module)
    return module


def __getattr__(name: str):
    """`jaxrod.<name>` on first use: the name's module is imported, and the value kept in this module's
    namespace (so the next use is a plain lookup)."""
    if name in _NAMES:
        value = getattr(_importlib.import_module(_NAMES[name], __name__), name)
    elif name in _MODULES:
        value = _module(name)
    elif name == "__version__":
        from importlib import metadata

        try:
            value = metadata.version(__name__)
        except metadata.PackageNotFoundError:  # pragma: no cover
            value = "0.0.0"
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_NAMES, *_MODULES, "__version__"})


class _ShortModules:
    """The finder and loader of `import jaxrod.io` (and `from jaxrod.timestep import ...`) for the public
    modules of `_MODULES` that are no file of that name. Consulted after the path finder (the last entry
    of `sys.meta_path`), it answers with the module itself, imported under its own name; importlib sets
    that module's `__spec__` to this finder's, and `exec_module` puts its own back."""

    @staticmethod
    def find_spec(fullname: str, path=None, target=None):
        package, _, short = fullname.rpartition(".")
        if package != __name__ or short not in _MODULES:
            return None
        return _machinery.ModuleSpec(fullname, _ShortModules)

    @staticmethod
    def create_module(spec):
        module = _module(spec.name.rpartition(".")[2])
        spec.loader_state = module.__spec__
        return module

    @staticmethod
    def exec_module(module):
        module.__spec__ = module.__spec__.loader_state


if not any(finder is _ShortModules for finder in _sys.meta_path):
    _sys.meta_path.append(_ShortModules)
