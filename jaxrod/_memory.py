"""Memory estimates before allocating: a request that cannot fit is refused with its figure, in one line,
before JAX asks the allocator for it (which fails with an unreadable `RESOURCE_EXHAUSTED`, or, on the
CPU, swaps the machine to a halt).

`require(where, what, nbytes)` compares an estimate with `available()`, the memory of the default
device: a GPU's `bytes_limit`, or on the CPU the memory the operating system reports available
(`MemAvailable` of `/proc/meminfo`, else the physical memory). Estimates are lower bounds of what the
program holds at once (the arrays it must keep, not XLA's temporaries), so a refused request could never
have run; one that passes may still need more.
"""

from __future__ import annotations

import os


def show_bytes(n: float) -> str:
    """`n` bytes in a readable unit: `'1.6 TB'`, `'512 MB'`, `'12 kB'` (powers of 1000)."""
    n = float(n)
    for unit, size in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _host_available() -> int | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def available() -> tuple[int | None, str]:
    """`(bytes, where)`: the memory of the default JAX device (`where` names it), or `(None, ...)` when it
    cannot be told."""
    import jax

    device = jax.devices()[0]
    if device.platform != "cpu":
        try:
            stats = device.memory_stats() or {}
        except Exception:  # a backend without memory statistics
            stats = {}
        limit = stats.get("bytes_limit")
        if limit:
            return int(limit) - int(stats.get("bytes_in_use", 0)), f"the {device.platform} device's"
    return _host_available(), "this machine's available"


def require(where: str, what: str, nbytes: float, hint: str = "") -> None:
    """Raise `ValueError` naming `what` (e.g. `"the frames (t1/dt = 1e9 steps, save_every = 10)"`) and
    its size when `nbytes` exceeds the available memory (`available`); `hint` is appended (what to
    change)."""
    limit, source = available()
    if limit is None or nbytes <= limit:
        return
    tail = f" {hint}" if hint else ""
    raise ValueError(
        f"{where}: {what} would need {show_bytes(nbytes)}, more than {source} memory "
        f"({show_bytes(limit)}).{tail}"
    )
