"""Test-suite configuration: every test runs in float64, and the command line without its compilation
cache (by default `jaxrod run` writes to ~/.cache/jaxrod/jax; the tests of the cache,
tests/frontends/test_compilation_cache.py, point it at temporary folders)."""

import os

import jax

os.environ["JAXROD_CACHE_DIR"] = "off"  # also for the subprocesses the tests start

jax.config.update("jax_enable_x64", True)
