"""One grid across devices: the fields in slabs, the transforms distributed (`devices=` of `jaxrod.Stokes`,
`jaxrod.NavierStokes`, `jaxrod.stokes_solve` and `jaxrod.navier_stokes_step`; `docs/devices.md`).

**Layout.** With d devices (d divides n) a real field `(..., n, n, n)` lives in x-slabs: device r holds
the planes i = r n/d … (r+1) n/d − 1 of the first grid axis (`PartitionSpec(..., axes, None, None)` over
all the axes of the mesh). Its `rfftn` coefficients `(..., n, n, n/2+1)` live in y-slabs, split along
the k_y axis (`PartitionSpec(..., None, axes, None)`), where every pointwise operation of the solvers (the
projection, the viscous and Stokes multipliers, the random stress) runs on the device that holds it.

**Transforms** (the slab decomposition of the parallel FFT; Pekurovsky, SIAM J. Sci. Comput. 34:C192,
2012). Forward: the two-dimensional `rfftn` over (y, z) of each x-slab, a change of layout to y-slabs,
the one-dimensional FFT over x of each y-slab; the inverse in the opposite order. The change of layout is
XLA's resharding of `jax.lax.with_sharding_constraint` (one all-to-all); nothing here moves data.

The per-slab transforms run in `jax.shard_map`, because XLA's SPMD partitioner does not partition an FFT
over a sharded batch dimension: it gathers the whole field onto every device first (jax 0.10.2, seen
in the compiled HLO), which is correct but holds n³ per device and moves everything. XLA's own
distributed FFT, for a sharded last axis, does not compile in complex128 (an HLO verifier error in the
same version). Inside the `shard_map` each device transforms what it holds, with no communication.

Spreading (a scatter-add) and interpolation (a gather) need nothing here: XLA partitions both on a field
sharded along its leading axis (each device adds the contributions that fall in its slab; a gather reads
its slab's values and one all-reduce of the `(3, P)` result sums them), and the rods stay replicated.

With `devices=None` (the default) every function here is the identity or the plain `jnp.fft` transform,
so a single-device program is unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

AXIS = "grid"
"""The name of the mesh axis built from a sequence of devices."""


def mesh_of(where: str, devices, n: int) -> Mesh | None:
    """The `Mesh` of `devices=`: `None` (one device, the default), a sequence of distinct `jax.Device`
    (a one-axis mesh named `AXIS`), or a `jax.sharding.Mesh` (its devices in the mesh's order, all its
    axes together splitting the grid). Its size must divide n.

    **Raises:** `TypeError` for anything else (a single device, an integer, a non-device in the sequence);
    `ValueError` for an empty sequence, a device given twice, or a count that does not divide n."""
    if devices is None:
        return None
    if isinstance(devices, Mesh):
        mesh = devices
    else:
        sequence = isinstance(devices, (Sequence, np.ndarray)) and not isinstance(devices, (str, bytes))
        if isinstance(devices, jax.Device) or not sequence:
            raise TypeError(
                f"{where}: devices must be None, a sequence of jax.Device (e.g. jax.devices()) or a "
                f"jax.sharding.Mesh; got {type(devices).__name__} {devices!r}."
                + (" Pass a list: devices=[device]." if isinstance(devices, jax.Device) else "")
            )
        devs = list(np.ravel(devices)) if isinstance(devices, np.ndarray) else [*devices]
        bad = [d for d in devs if not isinstance(d, jax.Device)]
        if bad:
            raise TypeError(
                f"{where}: devices must be a sequence of jax.Device (e.g. jax.devices()); got an element "
                f"{bad[0]!r} of type {type(bad[0]).__name__}."
            )
        if not devs:
            kind = type(devices).__name__
            raise ValueError(f"{where}: devices must hold at least one jax.Device; got an empty {kind}.")
        if len(set(devs)) != len(devs):
            raise ValueError(f"{where}: devices must be distinct; got {devs} (a device given twice).")
        mesh = Mesh(np.asarray(devs, dtype=object), (AXIS,))
    d = mesh.size
    if n % d:
        divisors = [k for k in range(1, n + 1) if n % k == 0]
        raise ValueError(
            f"{where}: devices must number a divisor of the grid's n = {n} (each device holds n/d planes); "
            f"got {d} devices. Accepted counts: {divisors}."
        )
    return mesh


class Slabs:
    """The slab layout of one grid on a `Mesh` (or none): `real(x)` and `spectral(x)` place a real field
    and its transform (module docstring), `rfftn`/`irfftn` transform over the last three axes. With
    `mesh=None` they are the identity and `jnp.fft`'s transforms."""

    def __init__(self, mesh: Mesh | None):
        self.mesh = mesh
        names = None if mesh is None else tuple(mesh.axis_names)
        self._axes = None if names is None else (names[0] if len(names) == 1 else names)

    @property
    def count(self) -> int:
        """The number of devices (1 without a mesh)."""
        return 1 if self.mesh is None else self.mesh.size

    def _spec(self, ndim: int, axis: int) -> P:
        spec = [None] * ndim
        spec[ndim - 3 + axis] = self._axes
        return P(*spec)

    def sharding(self, ndim: int = 4, spectral: bool = False) -> NamedSharding | None:
        """The `NamedSharding` of a real field (x-slabs) or of its transform (`spectral`: y-slabs) of
        `ndim` dimensions, the grid's the last three (`None` without a mesh)."""
        return None if self.mesh is None else NamedSharding(self.mesh, self._spec(ndim, 1 if spectral else 0))

    def _place(self, x, spectral):
        if self.mesh is None:
            return x
        return jax.lax.with_sharding_constraint(x, self.sharding(x.ndim, spectral))

    def real(self, x):
        """`x` `(..., n, n, n)` constrained to x-slabs."""
        return self._place(x, False)

    def spectral(self, x):
        """`x` `(..., n, n, n/2+1)` constrained to y-slabs."""
        return self._place(x, True)

    def _local(self, fn, x, spectral):
        spec = self._spec(x.ndim, 1 if spectral else 0)
        return jax.shard_map(fn, mesh=self.mesh, in_specs=spec, out_specs=spec)(x)

    def rfftn(self, x):
        """`jnp.fft.rfftn(x, axes=(-3, -2, -1))`: x-slabs in, y-slabs out (module docstring)."""
        if self.mesh is None:
            return jnp.fft.rfftn(x, axes=(-3, -2, -1))
        a = self._local(lambda b: jnp.fft.rfftn(b, axes=(-2, -1)), self.real(x), False)
        return self._local(lambda b: jnp.fft.fft(b, axis=-3), self.spectral(a), True)

    def irfftn(self, xh, n: int):
        """`jnp.fft.irfftn(xh, s=(n, n, n), axes=(-3, -2, -1))`: y-slabs in, x-slabs out."""
        if self.mesh is None:
            return jnp.fft.irfftn(xh, s=(n, n, n), axes=(-3, -2, -1))
        a = self._local(lambda b: jnp.fft.ifft(b, axis=-3), self.spectral(xh), True)
        return self._local(lambda b: jnp.fft.irfftn(b, s=(n, n), axes=(-2, -1)), self.real(a), False)


def slabs(where: str, devices, n: int) -> Slabs:
    """The `Slabs` of `devices=` on a grid of n points per side (`mesh_of` checks `devices`)."""
    return Slabs(mesh_of(where, devices, n))
