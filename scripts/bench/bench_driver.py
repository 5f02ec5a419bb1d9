"""What the drivers add to the steps they take (issue 19): `simulate` and `solve` against a bare jitted
`lax.scan` of the same steps, in one run.

Scenes:

- **dry**: IBAMR ex4's ring (200 nodes, radius 2.5, twist 5, mode-2 perturbation 0.01, `Moduli([0.3,
  0.3, 0.2], 54)`) as a `Dry(1, 1)` scene, Δt = 5e-5 (below `jaxrod.stable_dt`, 5.7e-5), `--dry-steps`
  steps (default 20 000) saved every `--dry-save` (default 5 000);
- **stokes**: the same ring (the `michell` preset with `model = "stokes"`) at n = 32 with the explicit
  midpoint step at Δt = 8e-4, `--stokes-steps` steps (default 1 200) saved every 400.

For each, three competitors are timed after compilation, interleaved repeat by repeat (alternating
order), `--repeats` times (default 9):

- `bare`: a jitted `lax.scan` of `stepper.step` (`jaxrod.step`) over all the steps, returning the final
  state (no frames, no checks);
- `simulate`: `jaxrod.simulate(scene, t1, dt, save_every=..., progress=False)` (no file), the whole call
  as a user makes it (host checks, the initial frame, the chunks, the Trajectory);
- `solve`: `jaxrod.solve(scene, t1, dt, save_every=...)` (the Trajectory to the host with
  `jax.block_until_ready`).

Each ratio is the median over repeats of the ratio within a repeat (paired; the machine is noisy), with
the min–max over repeats. Target: both ratios ≤ 1.05. Writes `scripts/results/bench_driver.json`.
Usage: `python scripts/bench/bench_driver.py [--repeats 9] [--scenes dry stokes]`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from benchmarking import machine_info, write_json  # noqa: E402

import jaxrod  # noqa: E402
from jaxrod.frontends import presets  # noqa: E402
from jaxrod.integrate.step import initial_state  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def dry_scene():
    rod = jaxrod.ring(200, 2.5, 5, perturbation=(2, 0.01))
    return jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Dry(1.0, 1.0))


def stokes_scene():
    return presets.build(presets.config("michell", model="stokes", n=32))


@eqx.filter_jit
def bare(scene, state, dt, steps: int):
    """`steps` steps of `jaxrod.step` in one `lax.scan`: the final state."""
    return jax.lax.scan(lambda s, _: (jaxrod.step(scene, s, dt), None), state, None, length=steps)[0]


def competitors(scene, t1, dt, save_every):
    steps = round(t1 / dt)
    state = initial_state(scene)
    dt_arr = jnp.asarray(dt, scene.rod.X.dtype)
    return {
        "bare": lambda: jax.block_until_ready(bare(scene, state, dt_arr, steps)),
        "simulate": lambda: jaxrod.simulate(scene, t1, dt, save_every=save_every, progress=False),
        "solve": lambda: jax.block_until_ready(jaxrod.solve(scene, t1, dt, save_every=save_every)),
    }


def measure(fns, repeats):
    """Seconds per call of each competitor, interleaved (alternating order), after one untimed call."""
    for f in fns.values():
        f()
    names = list(fns)
    samples = {k: [] for k in names}
    for r in range(repeats):
        for k in names if r % 2 == 0 else reversed(names):
            t0 = time.perf_counter()
            fns[k]()
            samples[k].append(time.perf_counter() - t0)
    return samples


def ratios(samples, num, den="bare"):
    rs = [a / b for a, b in zip(samples[num], samples[den])]
    return {"median": statistics.median(rs), "min": min(rs), "max": max(rs)}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=9)
    p.add_argument("--scenes", nargs="+", default=["dry", "stokes"], choices=["dry", "stokes"])
    p.add_argument("--dry-steps", type=int, default=20000)
    p.add_argument("--dry-save", type=int, default=5000)
    p.add_argument("--stokes-steps", type=int, default=1200)
    p.add_argument("--stokes-save", type=int, default=400)
    p.add_argument("--out", type=Path, default=ROOT / "scripts/results/bench_driver.json")
    args = p.parse_args()
    cases = {
        "dry": (dry_scene, 5e-5, args.dry_steps, args.dry_save),
        "stokes": (stokes_scene, 8e-4, args.stokes_steps, args.stokes_save),
    }
    result = {"machine": machine_info(), "repeats": args.repeats, "target": 1.05, "scenes": {}}
    for name in args.scenes:
        build, dt, steps, save = cases[name]
        scene = build()
        samples = measure(competitors(scene, steps * dt, dt, save), args.repeats)
        row = {
            "dt": dt,
            "steps": steps,
            "save_every": save,
            "seconds": {k: statistics.median(v) for k, v in samples.items()},
            "samples": samples,
            "simulate/bare": ratios(samples, "simulate"),
            "solve/bare": ratios(samples, "solve"),
        }
        row["met"] = row["simulate/bare"]["median"] <= 1.05 and row["solve/bare"]["median"] <= 1.05
        result["scenes"][name] = row
        s, v = row["simulate/bare"], row["solve/bare"]
        print(
            f"{name}: bare {row['seconds']['bare'] * 1e3:.1f} ms; simulate/bare {s['median']:.3f} "
            f"[{s['min']:.3f}-{s['max']:.3f}]; solve/bare {v['median']:.3f} [{v['min']:.3f}-{v['max']:.3f}]",
            flush=True,
        )
    write_json(args.out, result)


if __name__ == "__main__":
    main()
