"""Native CPU kernels, compiled on first use: the single-sweep Fourier projection of the Stokes solve.

`jaxrod.grid.project_hat` has one kernel here, `projection.cc`, an XLA FFI handler, used for the
projection of `jaxrod.stokes_solve` (and so of every Stokes scene step). It evaluates the scaled
projection w (ĝ − d (d·ĝ)/|d|²) in one sweep over the coefficients, shared out over XLA's intra-op
thread pool, with the scale computed in the sweep from the viscosity; XLA's fused loop reads the three
input components again for each output component. The values are the XLA formulation's to round-off
(tests/test_native.py); `scripts/bench_fluid.py` times the Stokes solve with and without it.

**Build.** On the first trace that needs it, the kernel is compiled with the system C++ compiler
(`$CXX`, else `g++`, `c++` or `clang++`) against the FFI headers that jaxlib ships
(`jax.ffi.include_dir()`), a few seconds, and cached as a shared library in `$JAXROD_CACHE_DIR`
(default `$XDG_CACHE_HOME/jaxrod` or `~/.cache/jaxrod`), keyed by the source, the jaxlib version, the
compiler and the flags. On x86-64 Linux it carries AVX-512, AVX2 and baseline versions, chosen when it is
loaded, so one cache serves a cluster's mixed nodes.

**Fallback.** Without a compiler, if the build fails, on other backends than CPU
(`jax.lax.platform_dependent` selects the XLA formulation there), for dtypes other than
float32/float64, or with `JAXROD_NATIVE=0` in the environment (or `set_enabled(False)`), the XLA
formulation runs instead: the same values, no error. `status()` says which is in use and why.

**Derivatives.** The kernel computes the primal; tangents and cotangents go through the XLA formulation
(`jax.custom_jvp` in `project_hat`), so `jax.grad`, `jax.jvp` and higher orders work as before.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import jax
import jax.numpy as jnp

__all__ = ["available", "enabled", "projection", "set_enabled", "status"]

_SOURCE = Path(__file__).with_name("projection.cc")
_FLAGS = ["-O3", "-std=c++17", "-fPIC", "-shared", "-fno-math-errno"]
_TARGETS = {  # real dtype: (FFI target name, symbol in the library)
    "float64": ("jaxrod_project_f64", "JaxrodProjectF64"),
    "float32": ("jaxrod_project_f32", "JaxrodProjectF32"),
}
_log = logging.getLogger("jaxrod")
_lock = threading.Lock()
_state: dict = {"tried": False, "ok": False, "why": "not built yet", "path": None}
_enabled_override: bool | None = None
_registered: list[str] = []  # the library whose handlers are registered (one per process)


def _cache_dir() -> Path:
    if os.environ.get("JAXROD_CACHE_DIR"):
        return Path(os.environ["JAXROD_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "jaxrod"


def _compiler() -> str | None:
    for name in (os.environ.get("CXX"), "g++", "c++", "clang++"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def _build() -> tuple[bool, str, str | None]:
    """Compile (or find in the cache) and register the kernel. Returns `(ok, why, path)`."""
    if not hasattr(jax, "ffi") or not hasattr(jax.ffi, "include_dir"):
        return False, "this jax has no jax.ffi", None
    cxx = _compiler()
    if cxx is None:
        return False, "no C++ compiler found ($CXX, g++, c++, clang++)", None
    try:
        import jaxlib

        include = jax.ffi.include_dir()
        version = subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=30).stdout
        parts = (_SOURCE.read_text(), jaxlib.__version__, cxx, version, " ".join(_FLAGS), platform.machine())
        key = hashlib.sha256(b"\0".join(s.encode() for s in parts)).hexdigest()[:16]
        cache = _cache_dir()
        try:
            cache.mkdir(parents=True, exist_ok=True)
        except OSError:
            cache = Path(tempfile.gettempdir()) / f"jaxrod-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
            cache.mkdir(parents=True, exist_ok=True)
        lib_path = cache / f"projection-{key}.so"
        if not lib_path.exists():
            fd, tmp = tempfile.mkstemp(suffix=".so", dir=cache)
            os.close(fd)
            cmd = [cxx, *_FLAGS, "-I", include, str(_SOURCE), "-o", tmp]
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
            if run.returncode != 0:
                os.unlink(tmp)
                return False, f"compiling {_SOURCE.name} failed: {run.stderr.strip()[-2000:]}", None
            os.replace(tmp, lib_path)  # atomic: concurrent processes may race, with identical results
        lib = ctypes.CDLL(str(lib_path))
        handlers = [(target, getattr(lib, symbol)) for target, symbol in _TARGETS.values()]
        if not _registered:  # a target is registered once per process
            for target, handler in handlers:
                jax.ffi.register_ffi_target(target, jax.ffi.pycapsule(handler), platform="cpu")
            _registered.append(str(lib_path))
        return True, f"native kernel {lib_path}", str(lib_path)
    except Exception as err:  # any failure leaves the XLA formulation in use
        return False, f"{type(err).__name__}: {err}", None


def available() -> bool:
    """Whether the kernel is built and registered (builds it on the first call)."""
    if not _state["tried"]:
        with _lock:
            if not _state["tried"]:
                ok, why, path = _build()
                _state.update(tried=True, ok=ok, why=why, path=path)
                if not ok:
                    _log.info("jaxrod: native projection kernel unavailable (%s); XLA formulation", why)
    return _state["ok"]


def enabled() -> bool:
    """Whether `project_hat` may use the kernel: `set_enabled`'s choice, else `JAXROD_NATIVE` (default 1).
    Read when a function is traced: jitted functions keep the choice they were traced with."""
    if _enabled_override is not None:
        return _enabled_override
    return os.environ.get("JAXROD_NATIVE", "1").strip().lower() not in ("0", "false", "no", "off")


def set_enabled(flag: bool | None) -> None:
    """Allow (`True`) or forbid (`False`) the kernel for functions traced from now on; `None` returns to
    the `JAXROD_NATIVE` environment variable."""
    global _enabled_override
    _enabled_override = None if flag is None else bool(flag)


def status() -> str:
    """One line: whether the kernel is used, and why not if it is not."""
    if not enabled():
        return "disabled (JAXROD_NATIVE=0 or set_enabled(False)): XLA formulation"
    return _state["why"] if available() else f"unavailable ({_state['why']}): XLA formulation"


def projection(gh, d0, d1, d2, inv_dd, table, coef):
    """The kernel as a JAX operation (CPU only; `available()` must be true): w (gh − d (d·gh) inv_dd)
    with w = (c₀ + c₁ t)/c₂ (0 if c₂ = 0), for `gh` `(3, n, n, n/2+1)` complex, `d0`, `d1` `(n,)`,
    `d2` `(n/2+1,)`, `inv_dd` and the table t `(n, n, n/2+1)` real of the matching precision, and
    `coef` = (c₀, c₁, c₂) `(3,)`. Batches under `jax.vmap`; no derivative rule of its own (see
    `jaxrod.grid.project_hat`)."""
    if not available():
        raise RuntimeError(f"jaxrod.native.projection: the kernel is unavailable ({_state['why']}).")
    if not supports(gh.dtype):
        raise ValueError(f"jaxrod.native.projection: gh must be complex64 or complex128; got {gh.dtype}.")
    real = jnp.finfo(gh.dtype).dtype
    target = _TARGETS[str(real)][0]
    table, coef = jnp.asarray(table, real), jnp.asarray(coef, real)
    batch = jnp.broadcast_shapes(gh.shape[:-4], table.shape[:-3], coef.shape[:-1])
    lead = lambda x, k: x.reshape((1,) * (len(batch) - (x.ndim - k)) + x.shape)  # equal batch ranks
    out = jax.ShapeDtypeStruct((*batch, *gh.shape[-4:]), gh.dtype)
    call = jax.ffi.ffi_call(target, out, vmap_method="expand_dims")
    tables = (jnp.asarray(x, real) for x in (d0, d1, d2, inv_dd))
    return call(lead(gh, 4), *tables, lead(table, 3), lead(coef, 1))


def supports(dtype) -> bool:
    """Whether the kernel exists for complex coefficients of this dtype."""
    return str(jnp.dtype(dtype)) in ("complex64", "complex128")


if sys.platform == "win32":  # the build above assumes a Unix compiler driver
    _state.update(tried=True, ok=False, why="not supported on Windows")
