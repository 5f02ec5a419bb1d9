"""One command that measures a GPU (issue 19): the fluid, scene, gradient and ensemble benchmarks in float32
and float64 at n = 64, 128 and 256, and the two H100 targets, in one JSON.

Run it as `bash scripts/bench/bench_gpu.sh [options]` (builds `.venv` as the Makefile does, installs jax's
CUDA plugin when needed, then runs this script), or as
`.venv/bin/python scripts/bench/bench_gpu.py [options]`.
**On a GPU machine** jax needs its CUDA plugin in the venv: `.venv/bin/pip install -U "jax[cuda12]"`
(`bench_gpu.sh` does it when `nvidia-smi` exists and jax sees no GPU; see its header). Without it jax
falls back to the CPU, and the result says so (`backend`, `device_kind`).

Options: `--n 64 128 256` (grid sizes, in the order run), `--dtypes float32 float64`, `--budget 480`
(seconds of wall time in all), `--quick` (n = 16 only, tiny step counts: a check of the script on a CPU in
a minute or two; it writes `bench_gpu_quick.json`), `--out PATH`; the step counts have options too
(`--help`).

**What is timed**, per grid size n and dtype (a "cell"), in this order, every function jitted and timed
after compilation with `jax.block_until_ready`, medians of interleaved repeats; the compile time (first
call minus a compiled call) is reported beside it (cold: the script enables no persistent compilation
cache; one set by the environment, `JAX_COMPILATION_CACHE_DIR`, is recorded as `compilation_cache_dir`):

- `fluid`: one Stokes solve (`jaxrod.stokes_solve`) and one Navier–Stokes step
  (`jaxrod.navier_stokes_step`) of a random (3, n, n, n) field, with 3 + 3 `rfftn` for reference, timed
  as `scripts/bench/bench_fluid.py` times them (`timeit_many`: each sample a run of >= 20 ms).
- `scenes`: one coupled step of ex4's twisted ring (the `michell` preset at n: 200 nodes, L = 10,
  μ = 0.01, ρ = 1, R = 2.5, a = 0.3, a₃ = 0.2, b = 54, twist 5) in quasi-static Stokes flow and in
  Navier–Stokes, each as a jitted loop of `--steps` `jaxrod.step`s (`scripts/bench/bench_scenes.py`'s
  `runner`, which XLA lowers to a loop like `lax.scan`), at half its `jaxrod.stable_dt`; interleaved.
- at n = 64 only (16 with `--quick`), the two H100 targets of the issue:
  - `michell`: the preset to t = 100 (10⁴ Navier–Stokes steps of Δt = 0.01), as `jaxrod run michell`
    runs it (`presets.run`, no file, the first `simulate` call of the process: with its compile). First
    estimated from the `scenes` case (compile + per-step time × steps); run when the estimate is at most
    `--michell-max` seconds and half the budget left, else only estimated (`how` says which).
    Target: <= 60 s.
  - `ensemble`: 32 members of the `michell` (Navier–Stokes) scene differing in κ₃, `--ens-steps` steps of
    Δt = 0.01, one `jaxrod.ensemble` call (default `batch_size`: on a GPU all members in one `vmap`)
    against a loop of 32 `jaxrod.solve` calls; member-steps per second. Target: ensemble >= 8× the loop.
- `gradient` (at `--grad-n`, default n = 64 only: its compile is the longest of all, and hardly depends
  on n): `jax.value_and_grad` of a short `jaxrod.solve` of the Stokes ring (`--grad-steps` steps at half
  its stable Δt; the loss of `scripts/bench/bench_grad.py`: mean squared displacement over the frames plus the
  final energy; the gradient with respect to every inexact array of the scene) against the forward
  solve: the paired ratio, each compile time (`lower().compile()`), and XLA's account of each compiled
  function's buffers. With `--quick`, in the first of `--dtypes` only.

- `sharded` (every cell, when jax sees more than one device; otherwise skipped with a note in
  `skipped`): one scene across devices (`docs/devices.md`). The `scenes` case's Stokes and Navier–Stokes
  ring with `devices=` the first d of `jax.devices()` (d the largest count that divides n) against the
  same scene on one device: per-step times of jitted loops of `--steps` steps (interleaved), the
  speed-up (one ÷ sharded, paired), XLA's memory per device of one compiled step for both
  (`memory_analysis`), and the largest difference of the rod after the loop (round-off). `--no-sharded`
  skips it.

`--memory [N ...]` measures only XLA's memory per device of one `jaxrod.step` of a small ring (16 nodes,
c = h, so the fields dominate) at n = 32 and 64 (or the given N) on d = 1, 2, 4 forced host devices of the
CPU (a worker with `XLA_FLAGS=--xla_force_host_platform_device_count=4`), in `--dtypes`, into
`bench_gpu_memory.json` (docs/devices.md scales it to n = 256 and 512). No GPU needed; timings on forced
host devices would mean nothing (they share the cores), so none are taken.

**Processes.** Each cell runs in a fresh worker process of this script, one at a time (so each has the
GPU to itself; the parent never starts a jax backend), with `jax_enable_x64` on for float64 only: the
float32 cells run as a GPU user runs by default. Order: n as given (n = 256 last by default), within each
n float32 then float64. **Budget.** Before each cell and each case the remaining budget is compared with
an estimate of its cost (the same case's last compile time plus its run time scaled by (n/n_prev)³, and
×2 from float32 to float64); what would not fit is skipped with a note in the JSON (`skipped`); a worker
still running at the end of the budget is stopped (what it finished is kept).

Writes `bench_gpu.json` in `scripts/results/`: `machine` (`jaxrod/_reference/results.py`), `device_kind`,
`backend`, `jax`, `summary` (one row per cell), `targets` (goal, value, how, met), `cells` (every figure) and
`skipped`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

from benchmarking import (
    write_json,  # imports jax, starts no backend (a sibling: scripts/bench/ is sys.path[0])
)

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "scripts" / "results"
TARGET_N = 64
MICHELL_GOAL_S = 60.0
ENSEMBLE_GOAL = 8.0
ENSEMBLE_DT = 0.01  # the michell preset's Δt
CELL_MIN_S = 10.0  # a cell is not started with less budget than this left
GRACE_S = 15.0  # past the budget, a running worker is stopped after this


# ---------------------------------------------------------------------------------------------------------
# The worker: one cell (n, dtype), its cases in order, the result file rewritten after each case.


def worker(spec):
    import jax

    x64 = spec["dtype"] == "float64"
    jax.config.update("jax_enable_x64", x64)
    # jaxrod first, under the cell's x64 setting; the two scripts set jax_enable_x64 on when imported
    # (once: the cases' imports of them later find them imported), so it is set again after them.
    import jaxrod  # noqa: I001
    import bench_fluid  # noqa: F401
    import bench_scenes  # noqa: F401

    jax.config.update("jax_enable_x64", x64)
    from benchmarking import machine_info

    dev = jax.devices()[0]
    out = {
        "n": spec["n"],
        "dtype": spec["dtype"],
        "x64": x64,
        "device_kind": dev.device_kind,
        "backend": jax.default_backend(),
        "jax": jax.__version__,
        "machine": machine_info(),
        "jaxrod_file": jaxrod.__file__,
        # compile times are cold unless the environment points JAX's persistent cache somewhere
        "compilation_cache_dir": jax.config.jax_compilation_cache_dir,
        "cases": {},
        "skipped": [],
        "running": None,
    }
    path = Path(spec["out"])

    def save():
        path.write_text(json.dumps(out, indent=1))

    cases = [("fluid", case_fluid), ("scenes", case_scenes)]
    if spec.get("sharded", True):
        if len(devices_for(spec["n"])) > 1:
            cases.append(("sharded", case_sharded))
        else:
            out["skipped"].append(
                f"sharded: {jax.device_count()} device(s) of {jax.default_backend()}; one scene across "
                "devices needs a machine with several GPUs (docs/devices.md)"
            )
    if spec["n"] == spec["target_n"]:
        cases += [("michell", case_michell), ("ensemble", case_ensemble)]
    if spec["gradient"]:
        cases.append(("gradient", case_gradient))  # last: its compile is the longest
    for name, fn in cases:
        left = spec["deadline"] - time.time()
        # The michell case judges its own cost (it runs the preset only when its estimate fits).
        est = None if name == "michell" else estimate(spec["prior"].get(name), spec["n"], spec["dtype"])
        if name == "michell" and "navier_stokes_step_s" not in out["cases"].get("scenes", {}):
            out["skipped"].append(
                f"{name}: no per-step time of the scenes case in this cell to estimate from"
            )
            continue
        if est is not None and est > left:
            out["skipped"].append(f"{name}: skipped, estimated {est:.0f} s with {left:.0f} s of budget left")
            continue
        if left <= 0:
            out["skipped"].append(f"{name}: skipped, no budget left")
            continue
        out["running"] = name
        save()
        t0 = time.perf_counter()
        try:
            row = fn(spec, out["cases"], left)
        except Exception as e:  # an out-of-memory at n = 256, a blown-up member, ...: noted, go on
            row = {"error": f"{type(e).__name__}: {e}"[:2000], "traceback": traceback.format_exc()[-4000:]}
        row["wall_s"] = time.perf_counter() - t0
        out["cases"][name] = row
        out["running"] = None
        print(f"  n = {spec['n']} {spec['dtype']}: {name} done in {row['wall_s']:.1f} s", flush=True)
        save()
    save()


def estimate(prior, n, dtype):
    """Seconds a case will take, from its last run (at `prior["n"]`, `prior["dtype"]`): its compile time
    plus its run time scaled by (n / n_prev)³ and ×2 from float32 to float64; None without a prior."""
    if not prior:
        return None
    run = max(prior["wall_s"] - prior.get("compile_s", 0.0), 0.0)
    scale = (n / prior["n"]) ** 3 * (2.0 if dtype == "float64" and prior["dtype"] == "float32" else 1.0)
    return prior.get("compile_s", 0.0) + run * max(scale, 1.0)


def ring(model, n, dtype, **overrides):
    """ex4's twisted ring (the `michell` preset) at grid size n with the given fluid model."""
    from jaxrod import presets

    return presets.build(presets.config("michell", model=model, n=n, **overrides), dtype=dtype)


def first_call(f, *args):
    """Seconds of the first call (compile and run) of `f` and its result."""
    import jax

    t0 = time.perf_counter()
    out = jax.block_until_ready(f(*args))
    return time.perf_counter() - t0, out


def case_fluid(spec, done, left):
    import jax
    import jax.numpy as jnp
    from bench_fluid import paired, timeit_many

    import jaxrod

    n, dtype = spec["n"], jnp.dtype(spec["dtype"])
    grid = jaxrod.Grid(n, 10.0, dtype=dtype)
    f = jax.random.normal(jax.random.PRNGKey(n), (3, n, n, n), dtype)
    mu = jnp.asarray(0.01, dtype)  # traced, as the viscosity of a Scene is
    axes = (1, 2, 3)
    fns = {
        "ffts": jax.jit(lambda a, mu: jnp.fft.irfftn(jnp.fft.rfftn(a, axes=axes), s=(n, n, n), axes=axes)),
        "stokes_solve": jax.jit(lambda a, mu: jaxrod.stokes_solve(grid, a, mu)),
        "ns_step": jax.jit(lambda a, mu: jaxrod.navier_stokes_step(grid, a, 1.0, mu, 0.01)),
    }
    first = {k: first_call(fn, f, mu)[0] for k, fn in fns.items()}
    med, samples, _ = timeit_many(list(fns.values()), [(f, mu)] * len(fns), spec["repeats"])
    row = {}
    for k, m in zip(fns, med):
        row[f"{k}_s"] = m
        row[f"{k}_compile_s"] = max(first[k] - m, 0.0)
    S = dict(zip(fns, samples))
    row["stokes_over_ffts"] = paired(S["stokes_solve"], S["ffts"])
    row["ns_over_stokes"] = paired(S["ns_step"], S["stokes_solve"])
    row["compile_s"] = sum(row[f"{k}_compile_s"] for k in fns)
    return row


def case_scenes(spec, done, left):
    from bench_scenes import runner, time_call

    import jaxrod

    n, dtype, steps = spec["n"], spec["dtype"], spec["steps"]
    scenes = {"stokes": ring("stokes", n, dtype), "navier-stokes": ring("navier-stokes", n, dtype)}
    dts = {k: 0.5 * jaxrod.stable_dt(sc) for k, sc in scenes.items()}
    fns = {k: runner(sc, steps, dts[k]) for k, sc in scenes.items()}
    first = {k: first_call(f)[0] for k, f in fns.items()}
    samples = {k: [] for k in fns}
    keys = list(fns)
    for r in range(spec["repeats"]):
        for k in keys if r % 2 == 0 else reversed(keys):
            samples[k].append(time_call(fns[k], steps))
    row = {"steps_per_call": steps, "nodes": int(scenes["stokes"].rod.X.shape[0])}
    for k in keys:
        tag = k.replace("-", "_")
        row[f"{tag}_step_s"] = statistics.median(samples[k])
        row[f"{tag}_dt"] = dts[k]
        row[f"{tag}_compile_s"] = max(first[k] - steps * row[f"{tag}_step_s"], 0.0)
    row["ns_step_over_stokes_step"] = statistics.median(
        a / b for a, b in zip(samples["navier-stokes"], samples["stokes"])
    )
    row["compile_s"] = row["stokes_compile_s"] + row["navier_stokes_compile_s"]
    return row


def _xla_bytes(compiled):
    m = compiled.memory_analysis()
    if m is None:  # backends without the analysis
        return None
    return int(m.temp_size_in_bytes + m.output_size_in_bytes + m.argument_size_in_bytes)


def devices_for(n):
    """The first d of `jax.devices()`, d the largest device count that divides n (the slabs of
    `devices=`: n/d planes each)."""
    import jax

    devs = jax.devices()
    d = max(k for k in range(1, len(devs) + 1) if n % k == 0)
    return devs[:d]


def with_devices(scene, devices):
    """`scene` with its grid fluid model (`Stokes` or `NavierStokes`) on `devices` (`devices=`)."""
    import jaxrod

    f = scene.fluid
    if isinstance(f, jaxrod.NavierStokes):
        fluid = jaxrod.NavierStokes(f.grid, f.rho, f.mu, f.delta, advect=f.advect, devices=devices)
    else:
        fluid = jaxrod.Stokes(f.grid, f.mu, f.delta, f.kT, devices=devices)
    mods = scene.moduli_list if scene.several else scene.moduli_list[0]
    return jaxrod.Scene(scene.rod, mods, fluid, couples=scene.couples, terms=scene.terms)


def step_memory(scene, dt):
    """XLA's account of one compiled `jaxrod.step` of `scene` per device (`memory_analysis`: the bytes of
    its arguments, outputs and temporaries on each device), and the seconds to compile it."""
    import jax

    import jaxrod

    t0 = time.perf_counter()
    compiled = jax.jit(jaxrod.step).lower(scene, jaxrod.State(scene.rod, scene.u), dt).compile()
    compile_s = time.perf_counter() - t0
    m = compiled.memory_analysis()
    if m is None:
        return {"compile_s": compile_s}
    row = {k: int(getattr(m, f"{k}_size_in_bytes")) for k in ("argument", "output", "temp")}
    row["total"] = row["argument"] + row["output"] + row["temp"]
    row["compile_s"] = compile_s
    return row


def case_sharded(spec, done, left):
    """One coupled step of the michell ring at n in Stokes and in Navier–Stokes, with the grid on all the
    devices that divide n (`devices=`) against one device: per-step times of jitted loops (interleaved),
    the speed-up, XLA's memory per device of one step, and the largest difference of the rod after the
    loop (round-off)."""
    import jax
    import numpy as np
    from bench_scenes import runner, time_call

    import jaxrod

    n, dtype, steps = spec["n"], spec["dtype"], spec["steps"]
    devs = devices_for(n)
    row = {"devices": len(devs), "device_kind": devs[0].device_kind, "steps_per_call": steps}
    for model in ("stokes", "navier-stokes"):
        one = ring(model, n, dtype)
        many = with_devices(one, devs)
        dt = 0.5 * jaxrod.stable_dt(one)
        fns = {"one": runner(one, steps, dt), "sharded": runner(many, steps, dt)}
        first = {k: first_call(f) for k, f in fns.items()}
        diff = float(
            np.max(np.abs(np.asarray(first["one"][1].rods[0].X) - np.asarray(first["sharded"][1].rods[0].X)))
        )
        samples = {k: [] for k in fns}
        for r in range(spec["repeats"]):
            for k in list(fns) if r % 2 == 0 else reversed(list(fns)):
                samples[k].append(time_call(fns[k], steps))
        tag = model.replace("-", "_")
        for k in fns:
            row[f"{tag}_{k}_step_s"] = statistics.median(samples[k])
            row[f"{tag}_{k}_compile_s"] = max(first[k][0] - steps * row[f"{tag}_{k}_step_s"], 0.0)
        row[f"{tag}_speedup"] = statistics.median(a / b for a, b in zip(samples["one"], samples["sharded"]))
        row[f"{tag}_max_dX"] = diff
        row[f"{tag}_memory_one"] = step_memory(one, dt)
        row[f"{tag}_memory_sharded"] = step_memory(many, dt)
        del one, many, fns, first
        jax.clear_caches()
    row["compile_s"] = sum(v for k, v in row.items() if k.endswith("_compile_s"))
    return row


def small_scene(model, n, dtype):
    """A ring of 16 nodes (R = 1, the sharded test's) in a box of side 4 at grid size n, the delta of
    width c = h: the grid's fields dominate what a step holds, the rod's part (32 points with 4³ or 6³
    support points each) is small."""
    import jax.numpy as jnp

    import jaxrod
    from jaxrod.scene import centered

    L = 4.0
    grid = jaxrod.Grid(n, L, dtype=jnp.dtype(dtype))
    delta = jaxrod.Delta(L / n)
    rod = centered(jaxrod.ring(16, 1.0, 1, perturbation=(2, 0.1), dtype=jnp.dtype(dtype)), L)
    M = jaxrod.Moduli([1.0, 1.0, 0.8], 10.0)
    fluid = (
        jaxrod.Stokes(grid, 1.0, delta) if model == "stokes" else jaxrod.NavierStokes(grid, 1.0, 1.0, delta)
    )
    return jaxrod.Scene(rod, M, fluid)


def memory_worker(spec):
    """XLA's memory per device of one `jaxrod.step` (`small_scene`: Stokes and Navier–Stokes) at the
    grid sizes `spec["n"]` on d = 1, 2, 4 forced host devices (CPU), float32 and float64 (`--memory`):
    what the fields take per device, scaled to larger n in docs/devices.md."""
    import jax

    rows = []
    for dtype in spec["dtypes"]:
        jax.config.update("jax_enable_x64", dtype == "float64")
        for n in spec["n"]:
            for model in ("stokes", "navier-stokes"):
                one = small_scene(model, n, dtype)
                for d in spec["devices"]:
                    sc = one if d == 1 else with_devices(one, jax.devices()[:d])
                    r = {"model": model, "n": n, "dtype": dtype, "devices": d, **step_memory(sc, 1e-4)}
                    r["total_over_field"] = r["total"] / (3 * n**3 * (4 if dtype == "float32" else 8) / d)
                    rows.append(r)
                    print(json.dumps(r), flush=True)
                jax.clear_caches()
    return rows


def case_gradient(spec, done, left):
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    from bench_fluid import paired, timeit_many

    import jaxrod

    sc = ring("stokes", spec["n"], spec["dtype"])
    steps = spec["grad_steps"]
    save_every = max(1, steps // 4)
    steps -= steps % save_every
    dt = 0.5 * jaxrod.stable_dt(sc)
    params, static = eqx.partition(sc, eqx.is_inexact_array)

    def loss(p):  # scripts/bench/bench_grad.py's loss
        tr = jaxrod.solve(eqx.combine(p, static), steps * dt, dt, save_every=save_every)
        return jnp.mean(jnp.sum((tr.X - tr.X[0]) ** 2, -1)) + tr.energy[-1]

    compiled, compile_s = {}, {}
    for k, fn in (("forward", jax.jit(loss)), ("value_and_grad", jax.jit(jax.value_and_grad(loss)))):
        t0 = time.perf_counter()
        compiled[k] = fn.lower(params).compile()
        compile_s[k] = time.perf_counter() - t0
    med, samples, _ = timeit_many(list(compiled.values()), [(params,)] * 2, spec["repeats"])
    return {
        "model": "stokes",
        "steps": steps,
        "save_every": save_every,
        "dt": dt,
        "forward_s": med[0],
        "value_and_grad_s": med[1],
        "grad_over_forward": paired(samples[1], samples[0]),
        "forward_compile_s": compile_s["forward"],
        "value_and_grad_compile_s": compile_s["value_and_grad"],
        "xla_forward_bytes": _xla_bytes(compiled["forward"]),
        "xla_value_and_grad_bytes": _xla_bytes(compiled["value_and_grad"]),
        "compile_s": sum(compile_s.values()),
    }


def case_ensemble(spec, done, left):
    import jax
    import jax.numpy as jnp

    import jaxrod

    n, dtype = spec["n"], jnp.dtype(spec["dtype"])
    B, steps = spec["ens_members"], spec["ens_steps"]
    scene = ring("navier-stokes", n, spec["dtype"])
    t1 = steps * ENSEMBLE_DT
    k3 = jnp.linspace(-0.3, 0.3, B).astype(dtype)  # the twist ensemble of scripts/bench/bench_ensemble.py
    members = [jaxrod.set_parameter(scene, "kappa3", k) for k in k3]
    fns = {
        "ensemble": lambda: jaxrod.ensemble(scene, {"kappa3": k3}, t1, ENSEMBLE_DT, save_every=steps).X,
        "loop": lambda: [jaxrod.solve(m, t1, ENSEMBLE_DT, save_every=steps).X for m in members],
    }
    first = {k: first_call(f)[0] for k, f in fns.items()}
    times = {k: [] for k in fns}
    for r in range(spec["repeats"]):
        for k in list(fns) if r % 2 == 0 else reversed(list(fns)):
            t0 = time.perf_counter()
            jax.block_until_ready(fns[k]())
            times[k].append(time.perf_counter() - t0)
    row = {
        "model": "navier-stokes",
        "members": B,
        "steps": steps,
        "dt": ENSEMBLE_DT,
        "devices": jax.device_count(),
    }
    for k, ts in times.items():
        row[f"{k}_s"] = statistics.median(ts)
        row[f"{k}_member_steps_per_s"] = B * steps / row[f"{k}_s"]
        row[f"{k}_compile_s"] = max(first[k] - row[f"{k}_s"], 0.0)
    row["loop_over_ensemble"] = statistics.median(b / a for a, b in zip(times["ensemble"], times["loop"]))
    row["compile_s"] = row["ensemble_compile_s"] + row["loop_compile_s"]
    return row


def case_michell(spec, done, left):
    from jaxrod import presets

    n, dtype = spec["n"], spec["dtype"]
    cfg = presets.config("michell", n=n, t1=spec["michell_t1"])
    steps = presets.check_run(cfg)
    sc = done["scenes"]
    est = sc["navier_stokes_compile_s"] + sc["navier_stokes_step_s"] * steps
    row = {
        "n": n,
        "t1": cfg["t1"],
        "dt": cfg["dt"],
        "steps": steps,
        "save_every": cfg["save_every"],
        "estimated_s": est,
        "estimate": "the scenes case's NS compile time + its per-step time x steps",
    }
    if est <= min(spec["michell_max"], 0.5 * left):
        t0 = time.perf_counter()
        tr = presets.run(cfg, out=None, progress=False, dtype=dtype)
        row["measured_s"] = time.perf_counter() - t0
        row["frames"] = int(tr.X.shape[0])
        row["how"] = "measured"
        row["wall_s_to_t1"] = row["measured_s"]
    else:
        row["how"] = "estimated"
        row["wall_s_to_t1"] = est
        row["why_not_run"] = (
            f"estimate above min(--michell-max {spec['michell_max']:g} s, half the budget left)"
        )
    return row


# ---------------------------------------------------------------------------------------------------------
# The parent: cells in order, within the budget; the summary and the targets.


def run_cell(n, dtype, args, prior, deadline, tmp):
    path = Path(tmp) / f"cell_{n}_{dtype}.json"
    spec = {
        "n": n,
        "dtype": dtype,
        "deadline": deadline,
        "prior": prior,
        "out": str(path),
        "repeats": args.repeats,
        "steps": args.steps,
        "grad_steps": args.grad_steps,
        # --quick: in the first dtype only (its compile is most of a quick run's time)
        "gradient": n in args.grad_n and not (args.quick and dtype != args.dtypes[0]),
        "ens_members": args.ens_members,
        "ens_steps": args.ens_steps,
        "michell_t1": args.michell_t1,
        "michell_max": args.michell_max,
        "target_n": args.target_n,
        "sharded": not args.no_sharded,
    }
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(spec)]
    t0 = time.perf_counter()
    note = None
    proc = subprocess.Popen(cmd)
    try:
        rc = proc.wait(timeout=max(deadline - time.time(), 0.0) + GRACE_S)
        if rc != 0:
            note = f"worker exited with status {rc}"
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        note = "worker stopped at the end of the budget"
    wall = time.perf_counter() - t0
    cell = (
        json.loads(path.read_text())
        if path.exists()
        else {"n": n, "dtype": dtype, "cases": {}, "skipped": []}
    )
    if note:
        running = cell.get("running")
        cell["skipped"].append(note + (f" (during the {running} case)" if running else ""))
    cell["process_wall_s"] = wall
    cell["process_overhead_s"] = wall - sum(c.get("wall_s", 0.0) for c in cell["cases"].values())
    return cell


def summary_row(cell):
    c = cell["cases"]
    get = lambda case, key: c.get(case, {}).get(key)
    row = {
        "n": cell["n"],
        "dtype": cell["dtype"],
        "stokes_solve_s": get("fluid", "stokes_solve_s"),
        "ns_fluid_step_s": get("fluid", "ns_step_s"),
        "stokes_coupled_step_s": get("scenes", "stokes_step_s"),
        "ns_coupled_step_s": get("scenes", "navier_stokes_step_s"),
        "grad_over_forward": get("gradient", "grad_over_forward"),
        "compile_s": {k: v["compile_s"] for k, v in c.items() if "compile_s" in v},
        "cell_wall_s": cell.get("process_wall_s"),
    }
    if "ensemble" in c:
        row["ensemble_over_loop"] = get("ensemble", "loop_over_ensemble")
    if "michell" in c:
        row["michell_to_t1_s"] = get("michell", "wall_s_to_t1")
        row["michell_how"] = get("michell", "how")
    errors = [k for k, v in c.items() if "error" in v]
    if errors:
        row["errors"] = errors
    return row


def targets(cells, args):
    judged = {
        "michell_n64_t100_wall_s": args.target_n == TARGET_N and args.michell_t1 == 100.0,
        "ensemble_32_over_loop": args.target_n == TARGET_N and args.ens_members == 32,
    }
    out = {
        "michell_n64_t100_wall_s": {
            "goal": f"<= {MICHELL_GOAL_S:g} s on an H100",
            "what": "the michell preset (Navier-Stokes, n = 64, 200 nodes, dt = 0.01) to t = 100, "
            "with its compile",
        },
        "ensemble_32_over_loop": {
            "goal": f">= {ENSEMBLE_GOAL:g}x on an H100",
            "what": "throughput of a 32-member twist ensemble (michell scene, n = 64) over that of a "
            "loop of 32 solves",
        },
    }
    for cell in cells:
        if cell["n"] != args.target_n:
            continue
        m, e = cell["cases"].get("michell", {}), cell["cases"].get("ensemble", {})
        if "wall_s_to_t1" in m:
            v = m["wall_s_to_t1"]
            out["michell_n64_t100_wall_s"][cell["dtype"]] = {
                "value": v,
                "how": m["how"],
                "met": (v <= MICHELL_GOAL_S) if judged["michell_n64_t100_wall_s"] else None,
            }
        if "loop_over_ensemble" in e:
            v = e["loop_over_ensemble"]
            out["ensemble_32_over_loop"][cell["dtype"]] = {
                "value": v,
                "how": "measured",
                "met": (v >= ENSEMBLE_GOAL) if judged["ensemble_32_over_loop"] else None,
            }
    for name, t in out.items():
        if not judged[name]:
            t["note"] = "not the target configuration (--quick, or changed options): met is not judged"
        elif not any(d in t for d in ("float32", "float64")):
            t["note"] = "not measured (n = 64 not among --n, skipped, or failed: see skipped and cells)"
    return out


def print_summary(result):
    fmt = lambda x, scale=1e3, unit="ms": "-" if x is None else f"{x * scale:.3g} {unit}"
    print(f"\ndevice: {result['device_kind']} ({result['backend']}), jax {result['jax']}")
    print(
        f"{'n':>4} {'dtype':>8} {'Stokes':>10} {'NS fluid':>10} {'Stokes cpl':>10} {'NS cpl':>10} "
        f"{'grad/fwd':>8}"
    )
    for r in result["summary"]:
        g = "-" if r["grad_over_forward"] is None else f"{r['grad_over_forward']:.2f}"
        print(
            f"{r['n']:>4} {r['dtype']:>8} {fmt(r['stokes_solve_s']):>10} {fmt(r['ns_fluid_step_s']):>10} "
            f"{fmt(r['stokes_coupled_step_s']):>10} {fmt(r['ns_coupled_step_s']):>10} {g:>8}"
        )
    for name, t in result["targets"].items():
        for d in ("float32", "float64"):
            if t.get(d):
                v = t[d]
                print(f"target {name} ({t['goal']}), {d}: {v['value']:.3g} ({v['how']}), met: {v['met']}")
    for s in result["skipped"]:
        print(f"skipped: {s}")


def memory_main(args):
    """`--memory`: one worker on 4 forced host devices (the CPU), its rows in bench_gpu_memory.json."""
    import os

    spec = {"n": args.memory or [32, 64], "dtypes": args.dtypes, "devices": [1, 2, 4]}
    out = args.out or RESULTS / "bench_gpu_memory.json"
    with tempfile.TemporaryDirectory() as tmp:
        spec["out"] = str(Path(tmp) / "rows.json")
        env = {**os.environ, "JAX_PLATFORMS": "cpu"}
        env["XLA_FLAGS"] = env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--memory-worker", json.dumps(spec)]
        subprocess.run(cmd, env=env, check=True)
        rows = json.loads(Path(spec["out"]).read_text())
    from benchmarking import machine_info

    write_json(
        out,
        {
            "machine": machine_info(),
            "method": "compiled.memory_analysis() of jax.jit(jaxrod.step) of small_scene (a 16-node ring, "
            "L = 4) per device, on d forced host devices "
            "(XLA_FLAGS=--xla_force_host_platform_device_count=4); total = argument + output + temp "
            "bytes; total_over_field = total / (3 n^3 itemsize / d)",
            "rows": rows,
        },
    )


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--n", type=int, nargs="+", default=None, help="grid sizes, run in this order (64 128 256)"
    )
    p.add_argument("--dtypes", nargs="+", choices=["float32", "float64"], default=["float32", "float64"])
    p.add_argument("--budget", type=float, default=480.0, help="seconds of wall time in all (480)")
    p.add_argument("--quick", action="store_true", help="n = 16 only, tiny step counts (a check on a CPU)")
    p.add_argument("--repeats", type=int, default=None, help="interleaved repeats (5; --quick 3)")
    p.add_argument(
        "--steps", type=int, default=None, help="steps per call of the scenes case (50; --quick 3)"
    )
    p.add_argument("--grad-steps", type=int, default=None, help="steps of the gradient case (20; --quick 4)")
    p.add_argument(
        "--grad-n", type=int, nargs="+", default=None, help="grid sizes of the gradient case (64; --quick 16)"
    )
    p.add_argument("--ens-members", type=int, default=None, help="ensemble members (32; --quick 4)")
    p.add_argument("--ens-steps", type=int, default=None, help="steps of the ensemble case (20; --quick 4)")
    p.add_argument(
        "--michell-t1", type=float, default=None, help="final time of the michell case (100; --quick 1)"
    )
    p.add_argument(
        "--michell-max", type=float, default=120.0, help="run the michell case when estimated <= this (120 s)"
    )
    p.add_argument(
        "--out", type=Path, default=None, help="result file (default: bench_gpu.json in scripts/results/)"
    )
    p.add_argument("--no-sharded", action="store_true", help="skip the sharded case (several devices)")
    p.add_argument(
        "--memory",
        type=int,
        nargs="*",
        default=None,
        help="only XLA's memory per device of one step on forced host devices (CPU) at these n (32 64), "
        "d = 1, 2, 4; writes bench_gpu_memory.json",
    )
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--memory-worker", default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker is not None:
        return worker(json.loads(args.worker))
    if args.memory_worker is not None:
        spec = json.loads(args.memory_worker)
        Path(spec["out"]).write_text(json.dumps(memory_worker(spec)))
        return None
    if args.memory is not None:
        return memory_main(args)
    q = args.quick
    defaults = dict(repeats=(3, 5), steps=(3, 50), grad_steps=(4, 20), ens_members=(4, 32), ens_steps=(4, 20))
    for k, (quick, full) in defaults.items():
        if getattr(args, k) is None:
            setattr(args, k, quick if q else full)
    if args.michell_t1 is None:
        args.michell_t1 = 1.0 if q else 100.0
    if args.n is None:
        args.n = [16] if q else [64, 128, 256]
    args.target_n = 16 if q else TARGET_N
    if args.grad_n is None:
        args.grad_n = [args.target_n]
    if args.out is None:
        args.out = RESULTS / ("bench_gpu_quick.json" if q else "bench_gpu.json")

    start = time.time()
    deadline = start + args.budget
    cells, skipped, prior = [], [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.n:
            for dtype in args.dtypes:
                left = deadline - time.time()
                if left < CELL_MIN_S:
                    skipped.append(f"n = {n} {dtype}: cell skipped, {left:.0f} s of budget left")
                    continue
                print(f"n = {n} {dtype}: {left:.0f} s of budget left", flush=True)
                cell = run_cell(n, dtype, args, prior, deadline, tmp)
                cells.append(cell)
                skipped += [f"n = {n} {dtype}: {s}" for s in cell["skipped"]]
                for k, c in cell["cases"].items():
                    if "error" not in c:
                        prior[k] = {
                            "n": n,
                            "dtype": dtype,
                            "wall_s": c["wall_s"],
                            "compile_s": c.get("compile_s", 0.0),
                        }
    first = next((c for c in cells if "machine" in c), {})
    result = {
        "machine": first.get("machine"),
        "device_kind": first.get("device_kind"),
        "backend": first.get("backend"),
        "jax": first.get("jax"),
        "settings": {
            k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items() if k not in ("worker",)
        },
        "method": (
            "one fresh worker process per (n, dtype), one at a time, x64 on for float64 only; jitted, timed "
            "after compilation with block_until_ready; medians of interleaved repeats (fluid and gradient: "
            "bench_fluid.timeit_many, each sample >= 20 ms; scenes: per step of a jitted loop of --steps "
            "steps); "
            "compile = first call minus a compiled call (gradient: lower().compile())"
        ),
        "wall_s": time.time() - start,
        "targets": targets(cells, args),
        "summary": [summary_row(c) for c in cells],
        "skipped": skipped,
        "cells": cells,
    }
    for c in cells:
        c.pop("machine", None)
    print_summary(result)
    write_json(args.out, result)


if __name__ == "__main__":
    main()
