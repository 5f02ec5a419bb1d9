"""Effective hydrodynamic radii of the regularized delta in the periodic Stokes solver.

A point force F spread with δ_c moves at U = interpolate(stokes_solve(spread(F))), and for a sphere of
radius a in a periodic cube of side L Hasimoto (J. Fluid Mech. 5:317, 1959) gives the mobility

    U = F/(6πμa) [1 − 2.837297 a/L + (4π/3)(a/L)³ − 27.4 (a/L)⁶].

Inverting it defines the translational radius a_t of the kernel. A point couple T spread as ½∇_h×(T δ_c)
turns at Ω = T/(8πμ a_r³)[1 − (4π/3)(a_r/L)³] (the periodic rotlet), which defines the rotational
radius a_r. Both are properties of the kernel in units of its width c.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from ..fluid.grid import Grid
from ..fluid.stokes import stokes_solve
from .delta import Delta
from .ib import angular_velocity, interpolate, spread, spread_couple, support


def _bisect(fun, lo, hi, iters=200):
    flo = fun(lo)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = fun(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def hasimoto_mobility(a, L, mu=1.0):
    """U/F of a sphere of radius a in a periodic cube of side L (Hasimoto 1959)."""
    x = a / L
    return (1 - 2.837297 * x + (4 * math.pi / 3) * x**3 - 27.4 * x**6) / (6 * math.pi * mu * a)


def rotlet_mobility(a, L, mu=1.0):
    """Ω/T of a sphere of radius a in a periodic cube of side L."""
    return (1 - (4 * math.pi / 3) * (a / L) ** 3) / (8 * math.pi * mu * a**3)


def _measured_radius(grid, delta, point, mu, direction, apply, measure, mobility) -> float:
    """Spread a unit load along `direction` with `apply`, solve Stokes, read the response back with
    `measure`, and return the radius a whose periodic `mobility(a, L, mu)` matches it."""
    X = jnp.asarray(point, dtype=grid.dtype).reshape(1, 3)
    load = jnp.zeros((1, 3), grid.dtype).at[0, direction].set(1.0)
    s = support(grid, delta, X)
    u = stokes_solve(grid, apply(grid, delta, X, load, supp=s), mu)
    m = float(measure(grid, delta, u, X, supp=s)[0, direction])
    return _bisect(lambda a: mobility(a, grid.length, mu) - m, 1e-6 * grid.length, 0.3 * grid.length)


def translational_radius(grid: Grid, delta: Delta, point, mu=1.0, direction=0) -> float:
    """a_t: the radius whose Hasimoto mobility equals the measured U·F/|F|² of one spread force."""
    return _measured_radius(grid, delta, point, mu, direction, spread, interpolate, hasimoto_mobility)


def rotational_radius(grid: Grid, delta: Delta, point, mu=1.0, direction=0) -> float:
    """a_r: the radius whose periodic rotlet mobility equals the measured Ω·T/|T|² of one couple."""
    return _measured_radius(
        grid, delta, point, mu, direction, spread_couple, angular_velocity, rotlet_mobility
    )


__all__ = ["hasimoto_mobility", "rotlet_mobility", "translational_radius", "rotational_radius"]
