"""Compile once, across processes: JAX's persistent compilation cache for jaxrod's runs.

Every process that runs a scene compiles its programs anew: the jitted chunk of `simulate` (seconds; tens
of seconds for large grids), the stepper's `init`, and dozens of small programs of the set-up that runs
outside `jit` (building the rod, the checks, the stability estimate), most of them 10–60 ms.
`enable_compilation_cache` points JAX's own persistent cache (`jax_compilation_cache_dir`) at a folder,
so that a later process with the same program structure loads the compiled executables from disk
instead. Nothing is cached by jaxrod itself: the keys, the files and their eviction are JAX's (see
JAX's guide "Persistent compilation cache"). The command line enables it by default (`jaxrod run
--cache-dir`, `--no-cache`, `JAXROD_CACHE_DIR`).
"""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

import jax
from jax.experimental.compilation_cache import compilation_cache as _jax_cache

WHERE = "enable_compilation_cache"

# The JAX options enable_compilation_cache sets, and that `_settings`/`_restore` save and put back.
_OPTIONS = (
    "jax_compilation_cache_dir",
    "jax_enable_compilation_cache",
    "jax_persistent_cache_min_compile_time_secs",
    "jax_persistent_cache_min_entry_size_bytes",
)


def default_cache_dir() -> Path:
    """The folder of the cache when none is given: `$XDG_CACHE_HOME/jaxrod/jax`, or `~/.cache/jaxrod/jax`
    when `XDG_CACHE_HOME` is unset, empty or not an absolute path (as the XDG base-directory
    specification says)."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "jaxrod" / "jax"


def cache_folder(path, label: str) -> Path:
    """`path` (a `str` or `os.PathLike`) as an absolute folder, made if missing (its parents too); errors
    in one line starting with `label` (e.g. `"enable_compilation_cache: path"`, `"--cache-dir"`).

    **Raises:** `TypeError` (not a path), `ValueError` (an empty path), `NotADirectoryError` (a file, or a
    path under one), `PermissionError`/`OSError` (the folder cannot be made)."""
    text = os.fspath(path) if isinstance(path, os.PathLike) else path
    if not isinstance(text, str):  # bytes paths too: the cache folder goes to JAX as a str
        raise TypeError(f"{label} must be a folder path (str or os.PathLike); got {type(path).__name__}")
    if not text.strip():
        raise ValueError(f"{label} must be a folder path; got an empty string")
    folder = Path(text).expanduser().absolute()
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(f"{label} must be a folder; got {folder}, which is a file")
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except FileExistsError:  # a file among its parents on some systems
        raise NotADirectoryError(f"{label}: cannot make the folder {folder}: a parent is a file") from None
    except NotADirectoryError:
        raise NotADirectoryError(f"{label}: cannot make the folder {folder}: a parent is a file") from None
    except OSError as e:
        raise type(e)(f"{label}: cannot make the folder {folder}: {e.strerror or e}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"{label}: the folder {folder} is not writable")
    return folder


def _min_compile_time(value) -> float:
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, numbers.Real):
        raise TypeError(
            f"{WHERE}: min_compile_time_secs must be a real number of seconds ≥ 0; got "
            f"{type(value).__name__} {value!r}"
        )
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"{WHERE}: min_compile_time_secs must be a finite number of seconds ≥ 0; got {v!r}")
    return v


def enable_compilation_cache(path=None, *, min_compile_time_secs: float = 0.0) -> Path:
    """Store JAX's compiled programs in a folder on disk, so that later processes load them instead of
    compiling again.

    This switches on JAX's own persistent compilation cache for the rest of the process (every jitted
    JAX program, not only jaxrod's): it sets the JAX options `jax_compilation_cache_dir` (to the folder),
    `jax_enable_compilation_cache` (`True`), `jax_persistent_cache_min_compile_time_secs` and
    `jax_persistent_cache_min_entry_size_bytes` (`-1`: no size limit). A program is looked up by a hash
    of the program itself (its StableHLO), the compile options, the backend and the jaxlib version, so a
    second run of the same scene *structure* (the same shapes, dtypes, fluid model, stepper and chunk
    size; any parameter values) hits the cache, and a changed structure or a new JAX version compiles
    and adds entries. JAX never writes a program that calls back to the host (an `eqx.error_if` inside
    `jit` is one): such a program compiles in every process. The steppers' guards hold none (`jaxrod.RKC`
    and `jaxrod.Adaptive` stop a failed run by a NaN state and their diagnostic), so every stepper's
    chunk is written. The command line `jaxrod run` / `jaxrod resume` calls this by default.

    **Arguments:**

    - `path`: the cache folder, a `str` or `os.PathLike` (`~` is expanded; made with its parents if
      missing). Default: the user's cache folder, `$XDG_CACHE_HOME/jaxrod/jax` or
      `~/.cache/jaxrod/jax`.
    - `min_compile_time_secs`: programs that compiled faster than this are not written (a finite
      number ≥ 0). Default `0.0`, everything: besides its chunk a run of a preset compiles up to about
      sixty small programs (about 2 s together on a 2-CPU machine), which JAX's own default of 1 s would
      leave to be compiled in every process. The entries are small (0.1–0.8 MB for a preset's run).

    **Returns:** the absolute path of the cache folder.

    **Raises:** `TypeError`, `ValueError` for a bad argument (the message names it, the value and what
    is accepted); `NotADirectoryError` when `path` is a file; `OSError` (e.g. `PermissionError`) when
    the folder cannot be made or written.

    **When to call it.** Best before the first compilation of the process. A later call works too (JAX
    opens the cache at the first compilation after the folder is set; checked with JAX 0.10), but the
    programs compiled before it are neither written to nor read from the cache; a call with another
    folder moves the cache there for the programs compiled afterwards.

    **Trust.** JAX treats the cache as trusted code: whoever can write to the folder can make your
    process run arbitrary code. Do not point it at a folder that others can write to (a folder this
    function makes is private to you: mode 0o700).

    ```python
    import jaxrod

    jaxrod.enable_compilation_cache()  # ~/.cache/jaxrod/jax
    jaxrod.simulate(scene, 10.0, 0.01)  # the second process with this scene compiles nothing
    ```

    Disk use grows with each new structure (JAX's `jax_compilation_cache_max_size` bounds it; default no
    limit); deleting the folder is safe at any time when no jaxrod process runs.
    """
    threshold = _min_compile_time(min_compile_time_secs)
    if path is None:
        path = default_cache_dir()
    folder = cache_folder(path, f"{WHERE}: path")
    if jax.config.jax_compilation_cache_dir != str(folder) or not jax.config.jax_enable_compilation_cache:
        # JAX opens its cache once, at the first compilation after a folder is set, and keeps it;
        # reset_cache makes it open the new folder at the next compilation.
        _jax_cache.reset_cache()
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_enable_compilation_cache", True)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", threshold)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    return folder


def _settings() -> tuple:
    """The JAX options that `enable_compilation_cache` sets, as they are now (for `_restore`)."""
    return tuple(getattr(jax.config, name) for name in _OPTIONS)


def _restore(settings: tuple) -> None:
    """Put the options saved by `_settings` back, and close the cache if its folder changed (the command
    line does this after a command, so that `jaxrod.frontends.cli.main` called from Python leaves JAX as
    it found it)."""
    if settings == _settings():
        return
    for name, value in zip(_OPTIONS, settings):
        jax.config.update(name, value)
    _jax_cache.reset_cache()
