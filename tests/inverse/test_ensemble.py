"""`jaxrod.ensemble`: vmapped batches equal a loop of single runs; sharded equals unsharded (issue 5, §3)."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod.scene import centered

L, R = 10.0, 2.5
DT, T1 = 0.004, 0.04  # 10 steps


def rod(amp):
    return centered(jaxrod.ring(24, R, 3, perturbation=(2, amp)), L)


def scene(fluid):
    return jaxrod.Scene(rod(0.05), jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), fluid)


def rods(amps):
    rs = [rod(a) for a in amps]
    return jax.tree.map(lambda *xs: jnp.stack(xs), *rs)


FLUIDS = {
    "stokes": lambda: jaxrod.Stokes(jaxrod.Grid(16, L), 0.01),
    "dry": lambda: jaxrod.Dry(1.0, 0.5),
}


# The Stokes case (~35 s on 2 cores) runs with the slow studies; NS and Dry in the default set.
@pytest.mark.parametrize(
    "model", [pytest.param(m, marks=pytest.mark.slow) if m == "stokes" else m for m in FLUIDS]
)
def test_ensemble_equals_a_loop_of_single_runs(model):
    """Members that differ in excess twist (κ₃), bend modulus, perturbation amplitude and viscosity (drag):
    the vmapped batch equals `solve` member by member to 1e-12 (the same operations in the same order;
    only the batching differs)."""
    sc = scene(FLUIDS[model]())
    fl_name = "mu" if model == "stokes" else "drag"
    amps = [0.02, 0.05, 0.1]
    batch = {
        "kappa3": jnp.array([0.0, 0.1, -0.2]),
        "a12": jnp.array([0.3, 0.25, 0.35]),
        fl_name: jnp.array([0.01, 0.02, 0.005]) if model == "stokes" else jnp.array([1.0, 2.0, 1.5]),
        "rod": rods(amps),
    }
    ens = jaxrod.ensemble(sc, batch, T1, DT, save_every=5)
    assert ens.X.shape == (3, 3, 24, 3) and ens.t.shape == (3, 3)
    for i in range(3):
        s = sc
        for name, v in batch.items():
            s = jaxrod.set_parameter(s, name, jax.tree.map(lambda x: x[i], v))
        one = jaxrod.solve(s, T1, DT, save_every=5)
        scale = np.abs(np.asarray(one.X)).max()
        diff = np.abs(np.asarray(ens.X[i] - one.X)).max()
        print(f"{model} member {i}: max |ensemble - solve| of X = {diff:.2e}")
        np.testing.assert_allclose(ens.X[i], one.X, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(ens.D[i], one.D, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ens.energy[i], one.energy, rtol=1e-12)
    # The members really differ (the test would be empty otherwise).
    assert np.abs(np.asarray(ens.X[0, -1] - ens.X[1, -1])).max() > 1e-4


def test_ensemble_of_scene_list_hdf5_and_bad_input(tmp_path):
    sc = scene(FLUIDS["dry"]())
    other = jaxrod.set_parameter(sc, "a3", 0.3)
    ens = jaxrod.ensemble(sc, [sc, other], T1, DT, save_every=10)
    single = jaxrod.solve(other, T1, DT, save_every=10)
    np.testing.assert_allclose(ens.X[1], single.X, rtol=0, atol=1e-12 * R)
    # devices as a platform name: that platform's devices (the same run, to the bit).
    on_cpu = jaxrod.ensemble(sc, [sc, other], T1, DT, save_every=10, devices="cpu")
    np.testing.assert_array_equal(on_cpu.X, ens.X)
    np.testing.assert_array_equal(ens.member(1).X, ens.X[1])
    # HDF5 round trip of an ensemble with per-member values (exact: float64 stored as float64).
    path = jaxrod.io.save_ensemble(tmp_path / "ens.h5", ens, {"a3": [0.2, 0.3]}, {"note": "test"})
    back, values = jaxrod.io.load_ensemble(path)
    np.testing.assert_array_equal(back.X, ens.X)
    np.testing.assert_array_equal(back.D, ens.D)
    np.testing.assert_array_equal(values["a3"], [0.2, 0.3])
    with pytest.raises(ValueError, match="same leading size"):
        jaxrod.ensemble(sc, {"kappa3": jnp.zeros(3), "a3": jnp.ones(2)}, T1, DT)
    with pytest.raises(ValueError, match="unknown parameter 'twist'"):
        jaxrod.ensemble(sc, {"twist": jnp.zeros(3)}, T1, DT)
    with pytest.raises(ValueError, match="leading batch axis"):
        jaxrod.ensemble(sc, {"a3": 0.2}, T1, DT)
    # A member beyond the explicit step's stability limit (drag 0.05: Δt·b/(ζΔs²) ≈ 10) stops the run.
    # The error names the member, its parameter value, the step of the first non-finite frame and the
    # quantity; the stable member's frames are kept, finite.
    with pytest.raises(
        jaxrod.NonFiniteError, match=r"member 1 of 2 \(parameters drag = 0.05\).*step 50"
    ) as info:
        jaxrod.ensemble(sc, {"drag": jnp.array([1.0, 0.05])}, 0.2, DT, save_every=50)
    assert np.all(np.isfinite(info.value.trajectory.member(0).X))
    stokes = scene(FLUIDS["stokes"]())
    with pytest.raises(ValueError, match="differ in structure"):
        jaxrod.ensemble(sc, [sc, stokes], T1, DT)


SHARDED = textwrap.dedent(
    """
    import jax, jax.numpy as jnp, numpy as np
    jax.config.update("jax_enable_x64", True)
    import jaxrod
    from jaxrod.scene import centered
    assert len(jax.devices()) == 2, jax.devices()
    rod = centered(jaxrod.ring(24, 2.5, 3, perturbation=(2, 0.05)), 10.0)
    sc = jaxrod.Scene(rod, jaxrod.Moduli([0.3, 0.3, 0.2], 54.0), jaxrod.Stokes(jaxrod.Grid(16, 10.0), 0.01))
    k3 = jnp.linspace(-0.2, 0.2, 6)
    run = lambda k, dev=None: jaxrod.ensemble(sc, {"kappa3": k}, 0.04, 0.004, save_every=5, devices=dev)
    sharded, one = run(k3), run(k3, jax.devices()[:1])
    # Each device holds (and computed) three members.
    assert [s.data.shape[0] for s in sharded.X.addressable_shards] == [3, 3], sharded.X.sharding
    padded = run(k3[:5])  # 5 members: padded to 6 for two devices, the padding dropped
    for B, a, b in ((6, sharded.X, one.X), (5, padded.X, one.X[:5])):
        err = float(jnp.abs(a - b).max())
        print("devices", len(jax.devices()), "members", B, "shape", a.shape, "max difference", err)
        assert a.shape == (B, 3, 24, 3) and err <= 1e-12 * 10.0
    """
)


@pytest.mark.slow  # a subprocess with two host devices (~45 s on 2 cores)
def test_sharded_over_two_host_devices_equals_unsharded(tmp_path):
    """Under XLA_FLAGS=--xla_force_host_platform_device_count=2 (a fresh process: the flag must be set
    before JAX starts) the batch is laid over a 2-device mesh, and the result equals the one-device run
    to 1e-12 relative (members are independent; each device computes its members with the same code)."""
    script = tmp_path / "sharded.py"
    script.write_text(SHARDED)
    env = dict(os.environ)
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2]) + os.pathsep + env.get("PYTHONPATH", "")
    res = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=600)
    print(res.stdout, res.stderr[-2000:])
    assert res.returncode == 0, res.stderr[-2000:]
    assert "devices 2" in res.stdout
