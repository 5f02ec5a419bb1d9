"""One scene across devices (`devices=` of `Stokes` and `NavierStokes`; `jaxrod.fluid.sharding`).

The fast test compares the slab transforms with `jnp.fft` on a one-device mesh in this process. The slow
test runs a script in a subprocess with three forced host devices (`XLA_FLAGS` must be set before JAX
starts its backend, and this process's backend has one CPU device): two of them hold the sharded scene.
"""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod._reference.processes import RUN_PREAMBLE
from jaxrod.fluid.sharding import Slabs, mesh_of


def test_slab_transforms_equal_rfftn():
    """On a one-device mesh the slab transforms (a 2D `rfftn` per slab, a change of layout, a 1D FFT)
    equal `jnp.fft.rfftn`, and `stokes_solve` with `devices=` equals it without, to round-off (the
    Navier–Stokes step on two devices: the slow test)."""
    n = 8
    grid = jaxrod.Grid(n, 2.0)
    f = jax.random.normal(jax.random.key(0), (3, n, n, n), jnp.float64)
    one = tuple(jax.devices()[:1])
    lay = Slabs(mesh_of("test", one, n))

    def both(f, devices):
        fh = lay.rfftn(f) if devices else jnp.fft.rfftn(f, axes=(1, 2, 3))
        return fh, jaxrod.stokes_solve(grid, f, 1.0, devices=devices)

    run = jax.jit(both, static_argnums=1)
    plain, slabs = run(f, None), run(f, one)
    # the same separable transforms in another order: round-off of length-8 FFTs of O(1) values
    # (~1e-15 of Σ|f| ~ 1e3 for the coefficients; ~1e-15 of the O(0.1) velocities)
    for a, b, tol in zip(plain, slabs, (1e-12, 1e-14)):
        assert np.max(np.abs(a - b)) < tol


SCRIPT = (
    RUN_PREAMBLE
    + """
import json, re, sys, tempfile
import numpy as np
from jaxrod.integrate.step import initial_state
from jaxrod.scene import centered

devs = jax.devices()
assert len(devs) == 3, devs
two = devs[:2]
L, n = 4.0, 16
grid = jaxrod.Grid(n, L)
ring = centered(jaxrod.ring(16, 1.0, 1, perturbation=(2, 0.1)), L)
M = jaxrod.Moduli([1.0, 1.0, 0.8], 10.0)
out = {}
try:
    jaxrod.Stokes(grid, 1.0, devices=devs)
except ValueError as e:
    out["three"] = str(e)
for kind in ("stokes", "ns"):
    make = {
        "stokes": lambda d: jaxrod.Stokes(grid, 1.0, devices=d),
        "ns": lambda d: jaxrod.NavierStokes(grid, 1.0, 1.0, devices=d),
    }[kind]
    one, sharded = (jaxrod.Scene(ring, M, make(d), couples=True) for d in (None, two))
    dt = 0.5 * jaxrod.stable_dt(one)
    a = jaxrod.solve(one, 20 * dt, dt, save_every=10)
    b = jaxrod.solve(sharded, 20 * dt, dt, save_every=10)
    r = {
        "X": float(np.max(np.abs(np.asarray(a.X) - np.asarray(b.X)))),
        "D": float(np.max(np.abs(np.asarray(a.D) - np.asarray(b.D)))),
        "moved": float(np.max(np.abs(np.asarray(a.X[-1]) - np.asarray(a.X[0])))),
    }
    compiled = jax.jit(jaxrod.step).lower(sharded, initial_state(sharded), dt).compile()
    hlo = compiled.as_text()
    r["all_to_all"] = len(re.findall(r" all-to-all\\(", hlo))
    # the largest array any all-gather produces (elements): a gathered field would be 3 n³
    shapes = re.findall(r"\\[([\\d,]*)\\][^ ]* all-gather\\(", hlo)
    sizes = [int(np.prod([int(x) for x in s.split(",") if x])) for s in shapes]
    r["all_gather_max"] = max(sizes, default=0)
    if kind == "ns":
        r["u"] = float(np.max(np.abs(np.asarray(a.u) - np.asarray(b.u))))
        r["u_max"] = float(np.max(np.abs(np.asarray(a.u))))
        r["u_devices"] = len(b.u.sharding.device_set)
        r["u_shard"] = list(b.u.addressable_shards[0].data.shape)
        r["u_spec"] = list(b.u.sharding.spec)
        r["step_out_u"] = list(compiled.output_shardings.u.spec)
        with tempfile.TemporaryDirectory() as tmp:
            path = tmp + "/ns.h5"
            jaxrod.simulate(sharded, 10 * dt, dt, save_every=10, out=path, progress=False)
            c = jaxrod.simulate(sharded, 20 * dt, dt, save_every=10, resume=path, progress=False)
            r["resumed_X"] = float(np.max(np.abs(np.asarray(c.X[-1]) - np.asarray(a.X[-1]))))
            r["resumed_frames"] = len(c.t)
            r["resumed_u"] = float(np.max(np.abs(np.asarray(c.u) - np.asarray(a.u))))
    out[kind] = r
print("RESULT" + json.dumps(out))
"""
)


@pytest.fixture(scope="module")
def sharded_run():
    env = {
        **os.environ,
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=3",
    }
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-4000:]
    line = [x for x in done.stdout.splitlines() if x.startswith("RESULT")][-1]
    return json.loads(line[len("RESULT") :])


# ~45 s of CPU (127 s of wall time at load 10): a subprocess that starts JAX and compiles 2 × 2 solves, two
# steps and simulate's chunk
@pytest.mark.slow
def test_two_devices_equal_one(sharded_run):
    """A Stokes and a Navier–Stokes scene with couples, 20 steps on 2 devices (the grid in slabs), equal
    the same scenes on one device to 1e-12; NS's u after the run and the jitted step's output u are
    sharded across both devices (x-slabs of 8 planes); the step's distributed transforms exchange by
    all-to-all and no field is gathered whole; `simulate` writes a sharded NS run and resumes it to the
    same end; 3 devices on n = 16 are refused."""
    out = sharded_run
    for kind in ("stokes", "ns"):
        r = out[kind]
        assert r["moved"] > 1e-2, r  # the rods did move (so the comparison is not of rest states)
        # The same arithmetic but for the order of the separable transforms and of the sums of the
        # partitioned scatter/gather: round-off, ~1e-16 per step, not amplified over 20 stable steps.
        assert r["X"] < 1e-12 and r["D"] < 1e-12, (kind, r)
        assert r["all_to_all"] >= 2, r  # forward and inverse transforms change layout
        assert r["all_gather_max"] < 3 * 16**3, r  # nothing of the size of a field is gathered
    ns = out["ns"]
    assert ns["u"] < 1e-12 * max(1.0, ns["u_max"]) and ns["u_max"] > 1e-3, ns
    assert ns["u_devices"] == 2 and ns["u_shard"] == [3, 8, 16, 16], ns
    assert ns["u_spec"] == ns["step_out_u"] == [None, "grid"], ns  # x-slabs: the first grid axis split
    assert ns["resumed_frames"] == 3 and ns["resumed_X"] < 1e-12 and ns["resumed_u"] < 1e-12, ns
    assert out["three"].startswith("Stokes: devices must number a divisor of the grid's n = 16"), out
