"""Memory and time of the gradient through `jaxrod.solve`, against the forward run, in one run.

The scene is the `michell-stokes` preset (quasi-static Stokes, n = 32, 96-node twisted ring, ex4's moduli)
with the explicit step at Δt = 0.0015 = 0.81 `stable_dt` (the preset's own stepper is RKC), integrated
for 400 and 4 000 steps with a frame every 10 steps. The loss is the mean squared
centerline displacement over the saved frames plus the final elastic energy; the gradient is taken with
respect to the whole scene (moduli, μ, the initial rod) by `eqx.filter_grad`.

For each number of steps and for checkpoint segments of each `--checkpoint-every` K (and of all the steps,
no checkpointing, up to `--no-checkpoint-upto` steps), in a fresh process each, the gradient as the library
takes it and, with `--variant`, in the same process, the gradient with the Stokes solve's derivative
taken from its symmetry (`stokes_solve_self_adjoint`, a proposed change of `jaxrod.stokes_solve`):

- **peak memory** while running the compiled function: the kernel's high-water mark (VmHWM, reset through
  `/proc/self/clear_refs` after compiling) minus the resident memory at the call; and XLA's own account
  of the compiled function's buffers (`memory_analysis()`: temporaries + outputs + arguments);
- **time**: forward solve and gradient(s), jitted, timed after compilation, interleaved over `--repeats`
  repeats (the order reversed every other repeat); each repeat's ratio is the gradient over the forward
  run of the same repeat, and the row gives the median of those ratios with their minimum and maximum;
  also the first call (compile and run) of each function.

Targets (issue 31): gradient ≤ 4× the forward run at 4 000 steps, memory at 4 000 steps ≤ 3× that at
400 (issue 5: ≤ 5× and ≤ 3×). Writes `scripts/results/bench_grad.json`.

The memory of the variant is XLA's account alone (a second function's peak in the same process reuses
the memory the first one took). `--merge` keeps the rows of the results file that a run does not measure;
each row names its run and the load average when it ended.

Usage: `python scripts/bench/bench_grad.py [--steps 400 4000] [--repeats 3] [--checkpoint-every 1 4 16]
[--variant] [--merge]`.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from benchmarking import interleave, machine_info, write_json  # noqa: E402

from jaxrod import Midpoint, presets  # noqa: E402
from jaxrod.fluid.stokes import stokes_solve  # noqa: E402
from jaxrod.integrate import engine  # noqa: E402
from jaxrod.scene import fluids  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DT, SAVE_EVERY = 0.0015, 10


def scene():
    return presets.build(presets.config("michell-stokes"))


def stokes_solve_self_adjoint(grid, f, mu):
    """`jaxrod.stokes_solve` with its reverse-mode derivative from its symmetry (the variant of
    `--variant`): u = G f/μ with G a real, even Fourier multiplier, so Gᵀ = G and the VJP of a cotangent
    ū is (f̄, μ̄) = (G ū/μ, −f̄·f/μ), one more solve, where JAX transposes the `rfftn` as a complex FFT of
    the full grid and keeps the spectrum of f for μ̄. A prototype for `jaxrod/fluid/stokes.py`."""

    @jax.custom_vjp
    def solve(f, mu):
        return stokes_solve(grid, f, mu)

    def fwd(f, mu):
        return stokes_solve(grid, f, mu), (f, mu)

    def bwd(res, g):
        f, mu = res
        fb = stokes_solve(grid, g, mu)
        return fb, (-jnp.sum(fb * f) / mu).astype(mu.dtype).reshape(jnp.shape(mu))

    solve.defvjp(fwd, bwd)
    return solve(f, mu)


def make(sc, steps, K, variant=False):
    """Jitted forward loss and its gradient, as functions of the scene's array leaves; `variant`: with
    `stokes_solve_self_adjoint` in the Stokes step while tracing. The run is `engine.run`, what
    `jaxrod.solve` runs, called directly so that each function is traced on its own (`solve`'s jit
    would reuse the first trace)."""
    static = eqx.partition(sc, eqx.is_array)[1]

    def loss(params):
        saved = fluids.stokes_solve
        fluids.stokes_solve = stokes_solve_self_adjoint if variant else saved
        try:
            tr = engine.run(eqx.combine(params, static), jnp.asarray(DT), steps, SAVE_EVERY, K, Midpoint())[0]
        finally:
            fluids.stokes_solve = saved
        return jnp.mean(jnp.sum((tr.X - tr.X[0]) ** 2, -1)) + tr.energy[-1]

    return jax.jit(loss), jax.jit(jax.grad(loss))


def xla_bytes(fn, params):
    """XLA's account of a compiled function's buffers: temporaries + outputs + arguments (bytes)."""
    m = fn.lower(params).compile().memory_analysis()
    if m is None:  # pragma: no cover (backends without the analysis)
        return None
    return int(m.temp_size_in_bytes + m.output_size_in_bytes + m.argument_size_in_bytes)


def _vm(key):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024  # kB
    raise RuntimeError(f"no {key} in /proc/self/status")


def peak_during(fn, *args):
    """Peak resident memory above the resident memory at the call, while running `fn(*args)` (bytes):
    the kernel's high-water mark VmHWM, reset first through /proc/self/clear_refs (Linux)."""
    Path("/proc/self/clear_refs").write_text("5")
    base = _vm("VmRSS")
    jax.block_until_ready(fn(*args))
    return _vm("VmHWM") - base


def _first(fn, sc):
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(sc))
    return out, time.perf_counter() - t0


def _spread(xs):
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs)}


def measure(steps, K, repeats, variant=False):
    full = scene()
    sc = eqx.filter(full, eqx.is_array)
    fwd, grad = make(full, steps, K)
    fns = {"f": fwd, "g": grad}
    first, outs = {}, {}
    for k, fn in fns.items():  # compile and warm up
        outs[k], first[k] = _first(fn, sc)
    row = {
        "steps": steps,
        "checkpoint_every": K,
        "first_call_forward_s": first["f"],
        "first_call_gradient_s": first["g"],
        "peak_forward_bytes": peak_during(fwd, sc),
        "peak_gradient_bytes": peak_during(grad, sc),  # before the variant has run
        "xla_forward_bytes": xla_bytes(fwd, sc),
        "xla_gradient_bytes": xla_bytes(grad, sc),
    }
    if variant:
        fns["b"] = make(full, steps, K, variant=True)[1]
        outs["b"], first["b"] = _first(fns["b"], sc)
        g, b = jax.tree.leaves(outs["g"]), jax.tree.leaves(outs["b"])
        row |= {
            "variant_first_call_gradient_s": first["b"],
            "variant_xla_gradient_bytes": xla_bytes(fns["b"], sc),
            # the two gradients are the same derivative (Gᵀ = G exactly), so round-off apart
            "gradient_vs_variant_max_rel": max(
                float(jnp.max(jnp.abs(x - y)) / jnp.maximum(jnp.max(jnp.abs(y)), 1e-300))
                for x, y in zip(g, b)
            ),
        }
    t = interleave({k: (lambda f=f: f(sc)) for k, f in fns.items()}, repeats)
    ratio = [g / f for g, f in zip(t["g"], t["f"])]
    row |= {
        "forward_s": statistics.median(t["f"]),
        "gradient_s": statistics.median(t["g"]),
        "gradient_over_forward": statistics.median(ratio),
        "gradient_over_forward_min": min(ratio),
        "gradient_over_forward_max": max(ratio),
        "forward_samples_s": t["f"],
        "gradient_samples_s": t["g"],
    }
    if variant:
        rb = [b / f for b, f in zip(t["b"], t["f"])]
        gb = [b / g for g, b in zip(t["g"], t["b"])]
        row |= {
            "variant_gradient_s": statistics.median(t["b"]),
            "variant_gradient_over_forward": statistics.median(rb),
            "variant_gradient_over_forward_min": min(rb),
            "variant_gradient_over_forward_max": max(rb),
            "variant_over_gradient": _spread(gb),
            "variant_gradient_samples_s": t["b"],
        }
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, nargs="+", default=[400, 4000])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--checkpoint-every", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument(
        "--no-checkpoint-upto", type=int, default=400, help="also run without checkpoints up to this"
    )
    p.add_argument(
        "--variant",
        action="store_true",
        help="also the gradient with stokes_solve_self_adjoint, same process",
    )
    p.add_argument(
        "--merge",
        action="store_true",
        help="keep the rows of --out that this run does not measure (each row names its run)",
    )
    p.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, default=ROOT / "scripts" / "results" / "bench_grad.json")
    args = p.parse_args()
    if args.worker is not None:
        print(json.dumps(measure(args.worker, args.checkpoint_every[0], args.repeats, args.variant)))
        return
    rows = []
    run = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    mb = lambda b: f"{b / 2**20:7.1f} MiB"
    for steps in args.steps:
        for K in [*args.checkpoint_every, *([steps] if steps <= args.no_checkpoint_upto else [])]:
            cmd = [sys.executable, __file__, "--worker", str(steps), "--repeats", str(args.repeats)]
            cmd += ["--variant"] if args.variant else []
            res = subprocess.run(
                cmd + ["--checkpoint-every", str(K)], check=True, capture_output=True, text=True
            )
            load = os.getloadavg()[0]
            rows.append({"run": run, "load": load} | json.loads(res.stdout.strip().splitlines()[-1]))
            r = rows[-1]
            print(
                f"{steps:>5} steps, K = {K:>5}: forward {r['forward_s']:6.2f} s, "
                f"gradient {r['gradient_s']:6.2f} s (ratio {r['gradient_over_forward']:.2f} "
                f"[{r['gradient_over_forward_min']:.2f}, {r['gradient_over_forward_max']:.2f}]"
                + (
                    f"; variant {r['variant_gradient_over_forward']:.2f} "
                    f"[{r['variant_gradient_over_forward_min']:.2f}, "
                    f"{r['variant_gradient_over_forward_max']:.2f}], "
                    f"XLA buffers {mb(r['variant_xla_gradient_bytes'])}"
                    if args.variant
                    else ""
                )
                + "); peak memory "
                f"forward {mb(r['peak_forward_bytes'])}, gradient {mb(r['peak_gradient_bytes'])}; "
                f"XLA buffers of the gradient {mb(r['xla_gradient_bytes'])}",
                flush=True,
            )
    out = {
        "machine": machine_info(),
        "scene": "michell-stokes: Stokes, n = 32, 96 nodes; Midpoint, dt = 0.0015; frame every 10 steps",
        "method": f"fresh process per row; {args.repeats} interleaved repeats; medians [min, max]",
        "load_before": os.getloadavg(),
        "targets": {"memory_ratio_4000_over_400": 3.0, "gradient_over_forward": 4.0},
        "results": rows,
    }
    out["load_after"] = os.getloadavg()
    if args.merge and args.out.exists():
        old = json.loads(args.out.read_text())
        done = {(r["steps"], r["checkpoint_every"]) for r in rows}
        kept = [r for r in old["results"] if (r["steps"], r["checkpoint_every"]) not in done]
        out["results"] = sorted(kept + rows, key=lambda r: (r["steps"], r["checkpoint_every"]))
        for k, v in old.items():  # the memory ratios of rows from an earlier run
            if k.startswith(("memory_ratio", "variant_memory_ratio")):
                out.setdefault(k, v)
    for K in args.checkpoint_every:
        ck = [r for r in out["results"] if r["checkpoint_every"] == K and r.get("run") == run]
        if len(ck) >= 2:
            a, b = ck[0], ck[-1]
            out[f"memory_ratio_peak_K{K}"] = b["peak_gradient_bytes"] / a["peak_gradient_bytes"]
            out[f"memory_ratio_xla_K{K}"] = b["xla_gradient_bytes"] / a["xla_gradient_bytes"]
            if args.variant:
                out[f"variant_memory_ratio_xla_K{K}"] = (
                    b["variant_xla_gradient_bytes"] / a["variant_xla_gradient_bytes"]
                )
            print(
                f"K = {K}: memory ratio {b['steps']}/{a['steps']} steps: peak "
                f"{out[f'memory_ratio_peak_K{K}']:.2f}, XLA buffers {out[f'memory_ratio_xla_K{K}']:.2f}"
            )
    write_json(args.out, out)


if __name__ == "__main__":
    main()
