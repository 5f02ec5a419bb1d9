"""The description of the machine a result was measured on, and the writing of a results file: shared
by the scripts of `scripts/bench/`, `scripts/validation/` and `scripts/tools/`.

Internal (`jaxrod._reference`): not exported from `jaxrod`, and the library never imports it.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
from pathlib import Path

import jax
import numpy as np


def machine_info():
    dev = jax.devices()[0]
    try:
        nproc = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (non-Linux)
        nproc = os.cpu_count()
    return {
        "processor": platform.processor(),
        "cpu_model": _cpu_model(),
        "machine": platform.machine(),
        "platform": platform.platform(),
        "nproc": nproc,
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": importlib.metadata.version("jaxlib"),
        "numpy": np.__version__,
        "device": str(dev),
        "device_kind": dev.device_kind,
        "backend": jax.default_backend(),
        "x64": bool(jax.config.jax_enable_x64),
        "environment": _tuning_environment(),
    }


def _tuning_environment():
    """The environment variables that change how XLA or the C allocator behave (glibc's malloc
    tunables, XLA flags, thread pinning): timings depend on them, so a result records those that are
    set."""
    keys = ("GLIBC_TUNABLES", "XLA_FLAGS", "OMP_NUM_THREADS", "LD_PRELOAD", "JAX_PLATFORMS")
    return {k: v for k, v in os.environ.items() if k in keys or k.startswith("MALLOC_")}


def _cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:  # pragma: no cover (non-Linux)
        pass
    return platform.processor()


def write_json(path: Path, result: dict):
    """Write a benchmark result to `path` (creating its folder) and say so."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {path}")
