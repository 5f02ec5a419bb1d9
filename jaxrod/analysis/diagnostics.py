"""Diagnostics of trajectories: writhe, twist, linking number and mode amplitudes against time, growth
rates, and the figures of `jaxrod plot`.

**Several rods.** The series of one rod (`writhe_series`, `twist_series`, `linking_series`,
`mode_series`) take a single-rod trajectory: for a trajectory of several rods pass the part of rod j,
`tr.part(j)` (a several-rod trajectory raises `ValueError` saying so). `mutual_linking_series(tr, i, j)`
is the linking number between two closed rods of a several-rod trajectory, and `plot_file` draws
every rod of a several-rod file.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .. import _checks
from ..output.trajectory import Trajectory
from ..rod.rod import Rod


def _trajectory(where: str, tr, closed: bool = False) -> Trajectory:
    _checks.instance(where, "tr", tr, Trajectory, "jaxrod.Trajectory")
    _one_rod(where, tr)
    if closed and not tr.closed:
        raise ValueError(f"{where}: tr must be a closed rod's trajectory (writhe, twist, linking of a ring).")
    if np.ndim(tr.t) != 1:
        raise ValueError(
            f"{where}: needs one trajectory with t of shape (T,); got t of shape {np.shape(tr.t)} (an "
            "ensemble? take one member with tr.member(i))."
        )
    return tr


def _one_rod(where: str, tr: Trajectory):
    if tr.several:
        raise ValueError(
            f"{where}: tr is the trajectory of {tr.n_rods} rods; pass one rod's trajectory, tr.part(j) for "
            "rod j (mutual_linking_series(tr, i, j) links two of them)."
        )


def _rods(tr: Trajectory):
    return Rod(
        jnp.asarray(tr.X),
        jnp.asarray(tr.D),
        jnp.broadcast_to(jnp.asarray(tr.ds), tr.t.shape),
        closed=tr.closed,
    )


def writhe_series(tr: Trajectory) -> np.ndarray:
    """Writhe of the polygon through the triad points at every frame `(T,)` (closed rods): the polygon
    of `jaxrod.topology.twist` and `ribbon`, so that Tw + Wr = Lk holds exactly (the writhe of `tr.X`
    differs by O(Δs²))."""
    from .topology import writhe

    tr = _trajectory("writhe_series", tr, closed=True)
    return np.asarray(jax.jit(jax.vmap(lambda r: writhe(r.triad_points())))(_rods(tr)))


def twist_series(tr: Trajectory) -> np.ndarray:
    """Total twist Tw (turns) at every frame `(T,)` (closed rods)."""
    from .topology import twist

    tr = _trajectory("twist_series", tr, closed=True)
    return np.asarray(jax.jit(jax.vmap(twist))(_rods(tr)))


def linking_series(tr: Trajectory, eps=None) -> np.ndarray:
    """Linking number of the centerline with the ribbon X + εD¹ at every frame `(T,)` (closed rods)."""
    from .topology import rod_linking_number

    tr = _trajectory("linking_series", tr, closed=True)
    return np.asarray(jax.jit(jax.vmap(lambda r: rod_linking_number(r, eps)))(_rods(tr)))


def mode_series(tr, modes=(2, 3)) -> np.ndarray:
    """Amplitudes of the centerline's Fourier modes `(T, len(modes))` (`jaxrod.topology.mode_amplitudes`)
    of a `Trajectory` or of centerline frames `(T, M, 3)`."""
    from .topology import mode_amplitudes

    modes = [
        _checks.integer("mode_series", "modes (Fourier modes; 0 and 1 are ≈ 0 by construction)", m, 2)
        for m in np.atleast_1d(modes).tolist()
    ]
    if not modes:
        raise ValueError("mode_series: modes must name at least one Fourier mode.")
    if isinstance(tr, Trajectory):
        _one_rod("mode_series", tr)
        if not tr.closed:
            raise ValueError("mode_series: mode amplitudes are defined for a closed rod (a ring).")
        X = tr.X
    else:
        X = _checks.float_array("mode_series", "tr (centerline frames)", tr)
    if np.ndim(X) != 3 or np.shape(X)[-1] != 3:
        raise ValueError(f"mode_series: needs centerline frames of shape (T, M, 3); got {np.shape(X)}.")
    M = np.shape(X)[1]
    if max(modes) >= M / 2:
        raise ValueError(
            f"mode_series: modes must be < M/2 = {M / 2:g} for M = {M} points; got {max(modes)}."
        )
    m = jnp.asarray(modes)
    return np.asarray(jax.jit(jax.vmap(lambda X: mode_amplitudes(X, m)))(jnp.asarray(X)))


def mutual_linking_series(tr: Trajectory, i: int, j: int) -> np.ndarray:
    """The Gauss linking number between the centerlines of the closed rods `i` and `j` of a several-rod
    trajectory at every frame `(T,)` (`jaxrod.topology.linking_number` of the polygons `tr.X[i][t]` and
    `tr.X[j][t]`): an integer up to round-off while the two rods stay disjoint; it changes only when
    they pass through each other. Its sign follows the rods' orientations (reversing one flips it).

    **Raises:** `TypeError` for a `tr` that is not a `Trajectory` or indices that are not integers;
    `ValueError` for a single-rod or ensemble trajectory, `i == j`, or a rod that is open; `IndexError`
    for an index out of range."""
    from .topology import linking_number

    where = "mutual_linking_series"
    _checks.instance(where, "tr", tr, Trajectory, "jaxrod.Trajectory")
    if not tr.several:
        raise ValueError(
            f"{where}: needs the trajectory of several rods (a jaxrod.Scene of a tuple of rods); tr holds "
            "one rod (linking_series(tr) links its centerline with its ribbon)."
        )
    _trajectory(where, tr.part(0))  # one trajectory, not an ensemble
    n = tr.n_rods
    i, j = (_rod_index(where, name, k, n) for name, k in (("i", i), ("j", j)))
    if i == j:
        raise ValueError(f"{where}: i and j must be two different rods; got i = j = {i}.")
    for k in (i, j):
        if not tr.closed[k]:
            raise ValueError(
                f"{where}: rod {k} (of i = {i}, j = {j}) is open; the linking number is defined for closed "
                "rods (rings)."
            )
    X, Y = jnp.asarray(tr.X[i]), jnp.asarray(tr.X[j])
    return np.asarray(jax.jit(jax.vmap(linking_number))(X, Y))


def _rod_index(where: str, name: str, k, n: int) -> int:
    if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)):
        raise TypeError(f"{where}: {name} must be a rod index (an integer); got {_checks.show(k)}.")
    if not -n <= int(k) < n:
        raise IndexError(f"{where}: {name} must be a rod index in [{-n}, {n - 1}]; got {int(k)}.")
    return int(k) % n


def growth_rate(t, amplitude, *, upto=None, skip=0.2) -> float:
    """Exponential growth rate σ of `amplitude(t)`: least-squares slope of log A against t over the frames
    before A first exceeds `upto` (default: all), skipping the first fraction `skip` of them (the
    transient while the perturbation settles into the eigenmode). Negative for a decaying mode."""
    where = "growth_rate"
    t = np.asarray(_checks.float_array(where, "t", t), np.float64)
    A = np.asarray(_checks.float_array(where, "amplitude", amplitude), np.float64)
    if t.ndim != 1 or A.shape != t.shape:
        raise ValueError(f"{where}: t and amplitude must be 1-D of one length; got {t.shape} and {A.shape}.")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError(f"{where}: t must be finite and increasing.")
    skip = _checks.real(
        where, "skip (the fraction of frames left out first)", skip, nonnegative=True, below=1
    )
    if upto is not None:
        upto = _checks.real(where, "upto", upto, positive=True)
    end = len(A)
    if upto is not None:
        over = np.flatnonzero(A > upto)
        end = int(over[0]) if over.size else len(A)
    start = int(skip * end)
    if end - start < 3:
        raise ValueError(
            f"{where}: t and amplitude have fewer than 3 frames in the fitting window (frames {start} to "
            f"{end})."
        )
    window = A[start:end]
    if not np.all(np.isfinite(window) & (window > 0)):
        i = start + int(np.flatnonzero(~(np.isfinite(window) & (window > 0)))[0])
        raise ValueError(
            f"{where}: amplitude must be positive and finite in the fitting window (its logarithm is "
            f"fitted); got {float(A[i])!r} at index {i}."
        )
    return float(np.polyfit(t[start:end], np.log(A[start:end]), 1)[0])


def plot_file(path, out=None, *, frames: int = 6, gif: bool = False) -> list[Path]:
    """The figures of `jaxrod plot`: `<stem>_snapshots.png` (3D rods coloured by twist angle),
    `<stem>_series.png` (`jaxrod.output.plot.plot_series`: energy, and writhe, linking and mode amplitudes
    of the closed rods, end-to-end distance of the open ones, against time) and, with `gif`, an animation.
    A file of several rods draws every rod in each snapshot, and the writhe and mode amplitudes of each
    closed rod. Returns the paths written."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..output.io import attributes, load
    from ..output.plot import plot_rod, plot_series

    frames = _checks.integer("plot", "frames", frames, 1)
    gif = _checks.boolean("plot", "gif", gif)
    tr = load(path)
    path = Path(path)
    out = Path(out) if out else path.parent
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"plot: out = {out} is a file; give a folder for the figures.")
    out.mkdir(parents=True, exist_ok=True)
    T = len(tr)
    written = []
    picks = np.unique(np.linspace(0, T - 1, min(frames, T)).round().astype(int))
    cols = min(3, len(picks))
    rows = int(np.ceil(len(picks) / cols))
    fig = Figure(figsize=(4.2 * cols, 3.8 * rows))
    FigureCanvasAgg(fig)
    for j, i in enumerate(picks):
        ax = fig.add_subplot(rows, cols, j + 1, projection="3d")
        plot_rod(tr.rod(int(i)), ax=ax, title=f"t = {float(tr.t[i]):.3g}", colorbar=False)
    p = out / f"{path.stem}_snapshots.png"
    fig.savefig(p, dpi=100)
    written.append(p)

    p = out / f"{path.stem}_series.png"
    plot_series(tr, p, terms=int(attributes(path).get("terms.count", 0)))
    written.append(p)

    if gif:
        from matplotlib.animation import FuncAnimation, PillowWriter

        fig = Figure(figsize=(5, 4.5))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(projection="3d")
        idx = np.unique(np.linspace(0, T - 1, min(T, 60)).round().astype(int))

        def draw(i):
            ax.clear()
            plot_rod(tr.rod(int(i)), ax=ax, title=f"t = {float(tr.t[i]):.3g}", colorbar=False)

        anim = FuncAnimation(fig, draw, frames=idx)
        p = out / f"{path.stem}.gif"
        anim.save(p, writer=PillowWriter(fps=8))
        written.append(p)
    return written
