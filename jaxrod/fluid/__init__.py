"""Fluid solvers on the periodic grid."""

from .stokes import stokes_solve as stokes_solve
