"""Run time against error for the Michell ring (issue 6 §1), in Navier–Stokes and in Stokes.

The `michell` scene (IBAMR ex4: L = 10, ρ = 1, μ = 0.01, R = 2.5, a = 0.3, a₃ = 0.2, b = 54, twist 5,
mode-2 perturbation 0.01, c = h) at grid sizes n, with the node spacing and the time step refined with
the grid: nodes = 200·n/64 (Δs ≈ h/2); NS Δt = 0.01·64/n (ex4's at n = 64); Stokes Δt = 0.8·`stable_dt`
(∝ h², the explicit limit). Against the finest run (the reference), two errors:

- (a) the centerline at a fixed time (NS t = 10, Stokes t = 3): each centerline is resampled by
  periodic Fourier interpolation onto the reference's parameter points, and the error is the largest
  distance, relative to R;
- (b) the mode-2 growth rate σ, fitted to log A₂(t) while A₂ < 0.3 (skipping the first 30% of those
  frames), relative to the reference's.

Wall time is that of `jaxrod.solve`'s compiled program, compiled ahead of the timed call. Fitted
orders: slope of log error against log n. Writes
`scripts/results/bench_accuracy.json` and `bench_accuracy.png` (error against wall time).

**`--fixed-width c`.** With the default c = h, refining the grid also thins the rod: its hydrodynamic
radius (1.25c) shrinks with h, and a slender rod's mobility grows like ln(R/c), so the growth rate has
no finite-thickness limit to converge to. `--fixed-width 0.625` keeps the physical c (c/h = 1, 2, 3, 4,
6 at n = 16, 32, 48, 64, 96), 48 nodes and one Δt, so the grid error alone is measured against an
n = 96 reference (written to `bench_accuracy_fixed_width.json/.png`; about 14 min on 2 CPUs: at fixed
c the explicit Stokes Δt does not shrink with h).

**Limits of this run.** With the default c = h the reference is n = 64 for NS and n = 48 for Stokes (a
c = h Stokes reference at n = 96 needs Δt ∝ h², hours of explicit steps here), so the errors of the
next-finest size are biased low and the orders are fitted on the coarser sizes.

Usage: `python scripts/bench/bench_accuracy.py [--models navier-stokes stokes]`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod import presets  # noqa: E402
from jaxrod.integrate.drivers import _default_checkpoint, _solve  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
# (sizes, reference size, run length, time of the centerline comparison). Stokes grows 2-6x faster than
# NS here (σ ≈ 0.3-1.3), and its runs stop at t = 6, before the buckled ring's strands come close: at
# n = 48 a run to t = 16 blew up at 0.8·stable_dt after large deformation (the linear limit measured at
# n = 48 on the untwisted ring is 0.99× the estimate).
SIZES = {"navier-stokes": ([16, 24, 32, 48], 64, 30.0, 10.0), "stokes": ([16, 24, 32], 48, 6.0, 3.0)}
FIXED = {"navier-stokes": ([16, 32, 48, 64], 96, 30.0, 10.0), "stokes": ([16, 32, 48, 64], 96, 6.0, 3.0)}


def scene_and_dt(model, n, width=None):
    """The scene at grid size n and its Δt. Default: c = h, nodes = 200·n/64, Δt as in the module
    docstring. With `width`: the delta width fixed at c = `width` (c/h = width·n/L), 48 nodes and one
    Δt for all n (NS 0.02; Stokes 0.8·`stable_dt`, which depends on c only)."""
    if width is None:
        cfg = presets.config("michell", model=model, n=n, nodes=round(200 * n / 64 / 4) * 4)
        scene = presets.build(cfg)
        dt = 0.01 * 64 / n if model == "navier-stokes" else 0.8 * jaxrod.stable_dt(scene)
        return scene, dt
    cells = width * n / 10.0
    if abs(cells - round(cells)) > 1e-9:
        raise ValueError(f"--fixed-width {width}: c/h = {cells} at n = {n} is not an integer")
    cfg = presets.config("michell", model=model, n=n, nodes=48, delta_cells=round(cells))
    scene = presets.build(cfg)
    return scene, (0.02 if model == "navier-stokes" else 0.8 * jaxrod.stable_dt(scene))


def resample(X, m):
    """Periodic Fourier interpolation of a closed centerline `(M, 3)` (points at θ = (k + ½)2π/M) onto
    m points at θ = (j + ½)2π/m."""
    M = X.shape[0]
    c = np.fft.rfft(X, axis=0) / M
    k = np.arange(c.shape[0])
    shift = np.exp(1j * np.pi * k * (1 / m - 1 / M))[:, None]  # from the (k + ½) grid of M to that of m
    full = np.zeros((m // 2 + 1, 3), complex)
    kk = min(len(k), m // 2 + 1)
    full[:kk] = (c * shift)[:kk]
    if M % 2 == 0 and kk == M // 2 + 1:
        full[kk - 1] *= 0.5  # split the Nyquist term of the coarse grid
    return np.fft.irfft(full * m, n=m, axis=0)


def run(model, n, t_end, width=None, every_t=0.5):
    scene, dt = scene_and_dt(model, n, width)
    every = max(1, round(every_t / dt))
    steps = round(t_end / dt / every) * every
    t1 = steps * dt
    # `jaxrod.solve`'s compiled program, compiled ahead of the timed call (compilation excluded)
    K = _default_checkpoint(scene, None, "solve")
    args = (scene, jnp.asarray(dt), steps, every, K, jaxrod.Midpoint())
    compiled = _solve.lower(*args).compile()
    t0 = time.perf_counter()
    tr = jax.block_until_ready(compiled(*args))
    wall = time.perf_counter() - t0
    assert abs(t1 - float(tr.t[-1])) < 1e-9 * t1
    X = np.asarray(tr.X)
    A = jaxrod.diagnostics.mode_series(X, (2,))[:, 0]
    t = np.asarray(tr.t)
    sigma = jaxrod.diagnostics.growth_rate(t, A, upto=0.3, skip=0.3)
    return dict(n=n, nodes=int(X.shape[1]), dt=dt, steps=steps, wall_s=wall, sigma=sigma), t, X


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=list(SIZES))
    p.add_argument("--fixed-width", type=float, default=None, help="fixed delta width c (e.g. 0.625)")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--replot", action="store_true", help="redraw the PNG from an existing --out")
    args = p.parse_args()
    name = "bench_accuracy" if args.fixed_width is None else "bench_accuracy_fixed_width"
    args.out = args.out or ROOT / "scripts" / "results" / f"{name}.json"
    if args.replot:
        return plot(json.loads(args.out.read_text()), args.out.with_suffix(".png"))
    out = {"machine": machine_info(), "fixed_width": args.fixed_width, "results": {}}
    for model in args.models:
        sizes, ref_n, t_end, t_shape = SIZES[model] if args.fixed_width is None else FIXED[model]
        ref, t_ref, X_ref = run(model, ref_n, t_end, args.fixed_width)
        k_ref = int(np.argmin(np.abs(t_ref - t_shape)))
        print(
            f"{model}: reference n = {ref_n}, sigma = {ref['sigma']:.5f}, wall {ref['wall_s']:.1f} s",
            flush=True,
        )
        rows = []
        for n in sizes:
            row, t, X = run(model, n, t_end, args.fixed_width)
            k = int(np.argmin(np.abs(t - t_shape)))
            Xs = resample(X[k], X_ref.shape[1])
            row["shape_error"] = float(np.max(np.linalg.norm(Xs - X_ref[k_ref], axis=-1)) / 2.5)
            row["sigma_error"] = abs(row["sigma"] - ref["sigma"]) / abs(ref["sigma"])
            rows.append(row)
            print(
                f"  n = {n:3d} ({row['nodes']} nodes, dt {row['dt']:.3g}): {row['wall_s']:7.2f} s, shape err "
                f"{row['shape_error']:.2e}, sigma {row['sigma']:.5f} (error {row['sigma_error']:.2e})",
                flush=True,
            )
        ns = np.array([r["n"] for r in rows], float)
        orders = {
            key: float(-np.polyfit(np.log(ns), np.log([r[key] for r in rows]), 1)[0])
            for key in ("shape_error", "sigma_error")
        }
        print(f"  fitted orders in n (space and time refined together): {orders}", flush=True)
        out["results"][model] = {"reference": ref, "rows": rows, "orders": orders, "t_shape": t_shape}
    write_json(args.out, out)
    plot(out, args.out.with_suffix(".png"))


def plot(out, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(9, 3.8))
    FigureCanvasAgg(fig)
    for i, key in enumerate(("shape_error", "sigma_error")):
        ax = fig.add_subplot(1, 2, i + 1)
        for model, res in out["results"].items():
            rows = res["rows"]
            ax.loglog([r["wall_s"] for r in rows], [r[key] for r in rows], "o-", label=model)
            for r in rows:
                ax.annotate(f"n={r['n']}", (r["wall_s"], r[key]), fontsize=7)
        ax.axhline(0.01, color="0.6", lw=0.8, ls="--")
        ax.axhline(0.001, color="0.6", lw=0.8, ls=":")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("wall time of the run (s)")
        ax.set_ylabel("centerline error / R" if i == 0 else "relative error of σ (mode 2)")
        ax.legend(fontsize=8)
    width = out.get("fixed_width")
    label = f"fixed c = {width}" if width else "c = h"
    fig.suptitle(f"Michell ring: error against wall time, {label}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
