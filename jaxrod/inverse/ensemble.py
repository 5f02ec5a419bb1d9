"""`ensemble`: many scenes that differ in parameters, simulated in one jitted, vmapped call, with the
batch axis sharded across devices.

**One device or many.** `ensemble` lays the batch axis over a 1-D `jax.sharding.Mesh` of the available
devices (axis name `"batch"`, `NamedSharding(mesh, PartitionSpec("batch"))`): each device integrates its
share of the members, with no communication (members are independent). The batch is padded to a multiple
of the device count by repeating its last member, and the padding is dropped from the result. On a CPU,
`XLA_FLAGS=--xla_force_host_platform_device_count=N` (set before JAX starts) splits the host into N
devices, which is how the tests check that sharded and unsharded results agree.

**Several hosts.** Start every process with `jax.distributed.initialize(coordinator_address=...,
num_processes=..., process_id=...)` (on SLURM or TPU pods the arguments are found automatically; CPU
processes need `jax_cpu_collectives_implementation="gloo"`, the default in recent JAX), then call
`ensemble(..., devices=jax.devices())`: `jax.devices()` then lists the devices of all processes, the
mesh spans them, and each process computes the members on its own devices. Every process must call
`ensemble` with the same arguments (the same batch: the batch is put from host values, which
`jax.device_put` checks agree across processes); results are global arrays whose shards live on their
devices (gather with `jax.experimental.multihost_utils.process_allgather` to write them from one
process). The host-side checks (non-finite members, the `jaxrod.RKC` stiffness guard) gather only the
per-member flags and the stepper's carry, and the frames only for a member that turned non-finite.
A batch that is not a multiple of the device count comes back replicated on every device (dropping the
padding leaves shards of unequal size). `tests/inverse/test_distributed.py` runs two processes on one
CPU host; `docs/gradients.md` ("Ensembles across processes") gives the launch commands.

**A single scene too big for one device** (e.g. n = 512 NS) is a different problem: the fluid field must
be split across devices, and the FFT with it. The path is a distributed (pencil-decomposed) 3-D FFT such
as jaxDecomp's `pfft3d`/`ipfft3d`, which transposes the pencils with all-to-all collectives. What would
change here: the fluid fields `(3, n, n, n)` would be sharded on two grid axes; `jaxrod.fluid` would call
the distributed FFT in place of `jnp.fft.rfftn`/`irfftn` (the Fourier symbols being sharded the same way);
and `jaxrod.coupling.ib.scatter`/`interpolate`, which address the field by global flat indices, would have to
run under `shard_map` with each device handling the points in its slab plus a halo of 2c. The rod itself
(a few thousand nodes) would stay replicated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .. import _checks
from ..integrate import engine
from ..integrate.engine import NonFiniteError, nonfinite_report, stepper_for
from ..integrate.steppers import AbstractStepper
from ..integrate.timestep import StabilityError
from ..output.trajectory import Trajectory
from ..rod.rod import Rod
from ..scene import Scene
from .parameters import _check_term, _parse, _set, check_name, check_value


def _batch_size(batch: Mapping) -> int:
    sizes = {}
    for name, v in batch.items():
        rodlike = isinstance(v, Rod) or (isinstance(v, (tuple, list)) and v and isinstance(v[0], Rod))
        leaves = jax.tree.leaves(v) if rodlike else [v]
        for leaf in leaves:
            shape = np.shape(leaf)
            if not shape:
                raise ValueError(
                    f"ensemble: batch[{name!r}] needs a leading batch axis; got a scalar, "
                    f"{_checks.show(leaf)} (give one value per member)."
                )
            sizes[name] = shape[0]
    if len(set(sizes.values())) != 1:
        raise ValueError(f"ensemble: every batch entry needs the same leading size; got {sizes}.")
    B = next(iter(sizes.values()))
    if B == 0:
        raise ValueError("ensemble: the batch has 0 members; every entry needs a leading axis of size ≥ 1.")
    return B


def _batch_rod(old: Rod, rods, what: str) -> Rod:
    """A batched `Rod` for `what`, checked against the scene's rod `old` (layout, a batch axis on ds)."""
    _checks.instance("ensemble", what, rods, Rod, "batched jaxrod.Rod")
    if rods.closed != old.closed or rods.X.shape[1:] != old.X.shape or rods.D.shape[1:] != old.D.shape:
        raise ValueError(
            f"ensemble: {what} must be the scene's rod layout with a leading batch axis: "
            f"{'closed' if old.closed else 'open'}, X (B, *{old.X.shape}), D (B, *{old.D.shape}); got "
            f"{'closed' if rods.closed else 'open'}, X {rods.X.shape}, D {rods.D.shape}."
        )
    if np.ndim(rods.ds) != 1:
        raise ValueError(f"ensemble: {what}.ds needs the batch axis (shape (B,)); got {np.shape(rods.ds)}.")
    return rods


def _batch_rods(scene: Scene, rods, name: str = "rod"):
    """The batched rods for batch[name] (`"rod"`, or `"rod[i]"` of a several-rod scene), checked against
    the scene's: a batched `Rod`, or for `"rod"` of several rods a tuple of them, one per rod."""
    index = _parse(name).index
    if index is not None:
        return _batch_rod(scene.rods[index], rods, f"batch[{name!r}]")
    if not scene.several:
        return _batch_rod(scene.rods[0], rods, "batch['rod']")
    n = len(scene.rods)
    if not isinstance(rods, (tuple, list)) or len(rods) != n:
        raise TypeError(
            f"ensemble: batch['rod'] of a scene of {n} rods must be a tuple of {n} batched jaxrod.Rod; got "
            f"{_checks.show(rods)}."
        )
    return tuple(_batch_rod(old, r, f"batch['rod'][{i}]") for i, (old, r) in enumerate(zip(scene.rods, rods)))


def stack(scenes: Sequence[Scene]) -> Scene:
    """Scenes of one structure (same grid, fluid model, rods and their node counts, kinds of terms,
    switches) stacked into one scene whose array leaves have a leading batch axis: e.g. two-rod scenes
    that differ in a motor's rate or a contact stiffness."""
    scenes = list(scenes)
    if not scenes:
        raise ValueError("stack: need at least one scene.")
    structs = {jax.tree.structure(eqx.filter(s, eqx.is_array)) for s in scenes}
    statics = [eqx.partition(s, eqx.is_array)[1] for s in scenes]
    if len(structs) != 1 or any(not eqx.tree_equal(statics[0], s) for s in statics[1:]):
        raise ValueError(
            "stack: the scenes differ in structure (grid, fluid model, switches, sizes, number of rods or "
            "the terms' kinds and indices)."
        )
    arrays = [eqx.filter(s, eqx.is_array) for s in scenes]
    return eqx.combine(jax.tree.map(lambda *xs: jnp.stack(xs), *arrays), statics[0])


def _members(scene: Scene, batch):
    """`(template, names, values)`: the scene every member starts from, the names of the parameters that
    differ (`None` for a list of scenes, whose stacked array leaves are then the values) and the values
    with their leading batch axis."""
    if isinstance(batch, Mapping):
        if not batch:
            raise ValueError(
                "ensemble: batch is empty ({}); give a mapping of parameter name -> values with a leading "
                "batch axis, or a non-empty list of Scenes."
            )
        for name in batch:
            check_name(scene, name, where="ensemble", what=f"batch keys {tuple(batch)!r}")
        _batch_size(batch)
        names = tuple(batch)
        values = tuple(
            _batch_rods(scene, batch[n], n)
            if _parse(n).kind == "rod"
            else check_value(scene, n, batch[n], where="ensemble", batched=True)
            for n in names
        )
        for n, v in zip(names, values):
            if _parse(n).kind == "term":  # the term's own check, on the batch (its extremes)
                _check_term(_set(scene, n, v), _parse(n).index, "ensemble")
        return scene, names, values
    if isinstance(batch, Sequence) and batch and all(isinstance(s, Scene) for s in batch):
        stacked = stack(batch)
        return batch[0], None, eqx.filter(stacked, eqx.is_array)
    raise TypeError(
        "ensemble: batch must be a mapping of parameter name -> values with a leading batch axis, or a "
        f"non-empty list of Scenes; got {type(batch).__name__} {_checks.show(batch)}."
    )


def _member(scene: Scene, names, values) -> Scene:
    """One member: `scene` with the named parameters set (or, for `names=None`, its array leaves)."""
    if names is None:
        return eqx.combine(values, eqx.partition(scene, eqx.is_array)[1])
    for n, v in zip(names, values):
        scene = _set(scene, n, v)
    return scene


def ensemble(
    scene: Scene,
    batch,
    t1: float,
    dt: float,
    *,
    save_every: int = 1,
    checkpoint_every: int | None = None,
    devices=None,
    batch_size: int | None = None,
    throw: bool = True,
    stepper: AbstractStepper | None = None,
    key=None,
) -> Trajectory:
    """Simulate a batch of scenes in one jitted call of `jaxrod.solve` vmapped over the members, the
    batch sharded over `devices`.

    **Arguments:**

    - `scene`: the template `jaxrod.Scene`.
    - `batch`: what differs between members: a mapping parameter name → values with a leading axis of
      size B (e.g. `{"kappa3": k3}` for excess twist through κ₃, `{"a": a_values}` with `(B, 3)` values,
      `{"mu": mus}`, `{"rod": rods}` with a batched `Rod` for the perturbation amplitude; for several
      rods and terms `{"terms[0].rate": rates}`, `{"terms[2].stiffness": ks}`, `{"moduli[1].a12": a}`,
      `{"rod[1]": rods}` — see `jaxrod.parameters`), or a list of B scenes of the same structure.
    - `t1`, `dt`, `save_every`, `checkpoint_every`, `throw`, `stepper`: as in `jaxrod.solve` (default
      stepper `jaxrod.Midpoint()`; e.g. `jaxrod.RKC()` for an ensemble of stiff Stokes rods, which
      here picks each member's stages every step, as in `jaxrod.simulate`: an ensemble runs forward.
      `jaxrod.RKC(stages=s)` takes s stages for every member, with the stiffness guard of `jaxrod.RKC`
      on the largest spectral radius of any member).
    - `devices`: the devices to shard the batch over (default `jax.devices()`: all of them).
    - `batch_size`: members vectorized together (`jax.vmap`) on each device; a device runs its members
      in groups of `batch_size` one after the other (`jax.lax.map`). Default: all of a device's members
      at once on accelerators, and 1 on CPUs, where one member's grid fields fit in cache and a
      vectorized batch is slower (`scripts/bench/bench_ensemble.py` measures both). `batch_size=1` is
      a `lax.scan` of the unbatched run (not a `vmap` of one member, under which every `lax.cond` of
      the step, e.g. the rotation's series/closed-form choice, would run both branches): each member
      runs the program `jaxrod.solve` runs.
    - `key`: for a thermal scene (kT > 0), one random key (`jax.random.key(seed)`: the members get
      `jax.random.split(key, B)`, member i the i-th) or B keys, one per member. A seed sweep is the batch
      `{"key": jax.random.split(key, B)}` (alone, or beside other parameters): the keys are batched as any
      parameter, and member i equals `jaxrod.solve(..., key=keys[i])` of its scene.

    **Returns:** a `Trajectory` whose arrays carry a leading batch axis (`t` `(B, T)`, `X` `(B, T, Mx, 3)`,
    …; for several rods `X` and `D` are tuples of one such array per rod), equal to a Python loop of
    `jaxrod.solve` over the members.
    """
    batched_keys = None
    if isinstance(batch, Mapping) and "key" in batch:  # a seed sweep: the keys are the batch (or part)
        batch = dict(batch)
        batched_keys = batch.pop("key")
        if key is not None:
            raise ValueError(
                "ensemble: pass the members' keys as batch['key'] or as key=, not both; got both."
            )
        shape = np.shape(batched_keys)
        if not shape:
            raise ValueError(
                "ensemble: batch['key'] needs a leading batch axis, jax.random.split(key, B); got one key."
            )
        key = batched_keys
    template, names, values = (
        (scene, (), ()) if batched_keys is not None and not batch else _members(scene, batch)
    )
    first = _first(template, names, values)
    stepper = stepper_for("ensemble", stepper)
    leaves = jax.tree.leaves(values)
    B = int(leaves[0].shape[0]) if leaves else int(np.shape(batched_keys)[0])
    steps = engine.check_run(first, t1, dt, save_every, "ensemble", members=B)
    kTs = None
    if first.fluid.temperature() is not None and leaves and not _checks.is_traced(values, template):
        kTs = np.asarray(jax.vmap(lambda v: _member(template, names, v).fluid.temperature())(values))
    given = "batch['key']" if batched_keys is not None else "key"
    if key is not None:
        key = _checks.random_key("ensemble", key, batch=B, name=given)
    single = key is not None and np.shape(key) == ()
    keys = engine.thermal_key("ensemble", first, key, batch=B, kT=kTs)
    stepper = engine.check_stepper(stepper, first, float(dt), "ensemble", keys)
    if keys is not None and single:
        keys = jax.random.split(keys, B)
    K = engine.default_checkpoint(first, checkpoint_every, "ensemble", stepper)
    devices = _devices(devices)
    if batch_size is None:
        batch_size = 1 if devices[0].platform == "cpu" else B
    batch_size = _batch_size_of(batch_size)
    given = values  # the members as passed (for the error message), before padding and sharding
    pad = (-B) % len(devices)
    if pad:
        values = jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)]), values)
        if keys is not None:
            keys = jnp.concatenate([keys, jnp.repeat(keys[-1:], pad, axis=0)])
    mesh = None
    if len(devices) > 1:
        mesh = Mesh(np.asarray(devices), ("batch",))
        sharding = NamedSharding(mesh, PartitionSpec("batch"))
        if not sharding.is_fully_addressable and not _checks.is_traced(values):
            # Devices of other processes (jax.distributed): device_put takes host values there (every
            # process passes the same batch; it checks that they agree) and puts this process's shards.
            values = jax.tree.map(np.asarray, values)
        values = jax.device_put(values, sharding)
        if keys is not None:
            keys = jax.device_put(keys, sharding)
    dt_arr = jnp.asarray(dt, template.rods[0].X.dtype)
    throw = _checks.boolean("ensemble", "throw", throw)
    # Traced inputs (ensemble inside the caller's jit or grad): the check runs in the graph. Otherwise
    # the host finds the member, the frame and the quantity after the run.
    in_graph = throw and _checks.is_traced(values, template)
    checked = not _checks.is_traced(values, template)  # concrete kT values: thermal_key checked them
    run = (steps, int(save_every), K, int(batch_size), mesh, in_graph, stepper, checked)
    out, carry, code, bad = _run(template, names, (values, keys), dt_arr, *run)
    if pad:
        out, carry, code, bad = jax.tree.map(lambda x: x[:B], (out, carry, code, bad))
    if _checks.is_traced(values, template):
        return out
    addressable = all(x.is_fully_addressable for x in jax.tree.leaves(out) if isinstance(x, jax.Array))
    if addressable:
        engine.diagnose(stepper, code, carry, float(dt), "ensemble", throw=throw, trajectory=out, scene=first)
        if throw:
            _raise_nonfinite_member(out, names, given, B, np.asarray(bad))
        return out
    # Across processes the host checks read gathered values (every process takes the same branches:
    # the gathers are collectives): the per-member flags, the stepper's codes and carry, and the frames
    # only when some member turned non-finite (a StabilityError of a finite run carries the global
    # trajectory).
    bad = np.asarray(_host(bad))
    frames = _host(out) if bad.any() else None
    try:
        engine.diagnose(
            stepper,
            _host(code),
            _host(carry),
            float(dt),
            "ensemble",
            throw=throw,
            trajectory=frames,
            scene=first,
        )
    except StabilityError as e:
        e.trajectory = out if e.trajectory is None else e.trajectory
        raise
    if throw and frames is not None:
        _raise_nonfinite_member(frames, names, given, B, bad)
    return out


def _devices(devices) -> list:
    """The devices of `ensemble(devices=...)`: `None` (all of `jax.devices()`), a platform name such as
    `"cpu"` (`jax.devices(name)`), one `jax.Device`, or a non-empty list or tuple of distinct devices;
    `TypeError`/`ValueError` naming `devices` and the value given."""
    if devices is None:
        return list(jax.devices())
    platforms = ", ".join(map(repr, sorted({"cpu"} | {d.platform for d in jax.devices()})))
    also = f"(or a platform name: {platforms}; or one jax.Device)"
    if isinstance(devices, str):
        try:
            return list(jax.devices(devices))
        except RuntimeError:
            raise ValueError(
                f"ensemble: devices {devices!r} names no platform of this machine ({platforms}); devices "
                f"must be a non-empty list of jax devices {also}."
            ) from None
    if isinstance(devices, jax.Device):
        return [devices]
    if not isinstance(devices, (list, tuple)):
        raise TypeError(
            f"ensemble: devices must be a non-empty list of jax devices {also}; got "
            f"{type(devices).__name__} {_checks.show(devices)}."
        )
    if not devices:
        raise ValueError(
            f"ensemble: devices must be a non-empty list of jax devices; got {_checks.show(devices)} {also}."
        )
    bad = next((d for d in devices if not isinstance(d, jax.Device)), None)
    if bad is not None:
        raise TypeError(
            f"ensemble: devices must be a non-empty list of jax devices {also}; got "
            f"{_checks.show(list(devices))}, which holds {type(bad).__name__} {_checks.show(bad)}."
        )
    if len(set(devices)) != len(devices):
        raise ValueError(f"ensemble: devices lists a device twice; got {_checks.show(list(devices))}.")
    return list(devices)


def _batch_size_of(batch_size) -> int:
    """`batch_size` as a positive int (`TypeError` for a non-number, `ValueError` for a number that is
    not a positive integer)."""
    msg = f"ensemble: batch_size must be a positive integer; got {_checks.show(batch_size)}."
    if isinstance(batch_size, (bool, np.bool_)) or not isinstance(batch_size, (int, float, np.number)):
        raise TypeError(msg)
    if not (np.isfinite(batch_size) and batch_size >= 1 and int(batch_size) == batch_size):
        raise ValueError(msg)
    return int(batch_size)


def _host(tree):
    """`tree` with its arrays that span other processes' devices gathered onto this host
    (`process_allgather`, a collective: every process calls it)."""

    def one(x):
        if isinstance(x, jax.Array) and not x.is_fully_addressable:
            return multihost_utils.process_allgather(x, tiled=True)
        return x

    return jax.tree.map(one, tree)


def _raise_nonfinite_member(out: Trajectory, names, values, B: int, bad: np.ndarray):
    """`NonFiniteError` naming the first member whose saved frames turn non-finite (`bad`: `(B,)`, the
    per-member flags of `_run`), its parameter values, the step of the first non-finite frame and the
    quantity (`jaxrod.integrate.engine.nonfinite_report`)."""
    if not bad.any():
        return

    i = int(np.flatnonzero(bad)[0])
    member = out.member(i)
    if names is None:
        params = f"its scene is batch[{i}]"
    else:
        shown = {
            n: ("a batched Rod" if _parse(n).kind == "rod" else np.asarray(v[i]).tolist())
            for n, v in zip(names, values)
        }
        params = "parameters " + ", ".join(f"{n} = {v}" for n, v in shown.items())
    where = nonfinite_report(member)
    raise NonFiniteError(
        f"ensemble: member {i} of {B} ({params}) turned non-finite: {where}. {int(bad.sum())} member(s) "
        "failed; reduce dt, or rerun the member with jaxrod.simulate to find the exact step.",
        out,
    )


@eqx.filter_jit
def _first(template, names, values) -> Scene:
    """The first member's scene, for the host's checks: one compiled call (op by op, the indexing and
    the parameters' `.at[].set` were ~8 ms of each `ensemble` call on the 2-CPU VM)."""
    return _member(template, names, jax.tree.map(lambda x: x[0], values))


@eqx.filter_jit
def _run(template, names, values, dt, steps, save_every, K, batch_size, mesh, throw, stepper, checked):
    # Every member's full scene, built inside the compiled call (no eager per-member work); `values` is
    # (the parameters' values, the members' random keys or None).
    values, keys = values
    if jax.tree.leaves(values):
        arrays = jax.vmap(lambda v: eqx.filter(_member(template, names, v), eqx.is_array))(values)
    else:  # a seed sweep alone: every member's scene is the template
        B = keys.shape[0]
        arrays = jax.tree.map(
            lambda x: jnp.broadcast_to(x, (B,) + x.shape), eqx.filter(template, eqx.is_array)
        )
    static = eqx.partition(template, eqx.is_array)[1]

    def local(arrays, keys):  # the members on one device
        def one(a):
            a, k = a
            out, carry, code = engine.run(
                eqx.combine(a, static), dt, steps, save_every, K, stepper, True, k, checked
            )
            return out, carry, code, engine.nonfinite(out.X, out.D)  # the member's flag, for the host

        if batch_size == 1:
            # A scan of the unbatched run. lax.map's batch_size=1 is a scan of vmaps of one member,
            # with every cond of the step (its predicate batched) a select of both branches and every
            # op batched: loop ÷ ensemble was 0.68-0.70 with it (bench_ensemble, 2-CPU VM).
            return jax.lax.map(one, (arrays, keys))
        return jax.lax.map(one, (arrays, keys), batch_size=batch_size)

    if mesh is not None:
        spec = PartitionSpec("batch")
        # No collectives inside (members are independent), so the varying-across-devices type check
        # has nothing to guard; with it a stepper's loop started from a constant (the power-iteration
        # vector of jaxrod.RKC) fails to trace, its carry turning device-varying in the first step.
        local = jax.shard_map(local, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)
    out, carry, code, bad = local(arrays, keys)
    if throw:
        # The check on a scalar (error_if does not run inside shard_map, and on the sharded arrays it
        # would gather them); adding the zero it returns ties the outputs to it without moving them.
        msg = "ensemble: a member's state turned non-finite (reduce dt, or rerun the member with simulate)."
        zero = eqx.error_if(jnp.zeros((), jax.tree.leaves(out.X)[0].dtype), jnp.any(bad), msg)
        out = eqx.tree_at(lambda t: t.X, out, jax.tree.map(lambda x: x + zero, out.X))
    return out, carry, code, bad
