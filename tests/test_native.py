"""The native projection kernel (`jaxrod.native`, `jaxrod.grid.project_hat`): the same values as the XLA
formulation, batching under vmap, derivatives, and the fallback when it cannot be built."""

import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod
from jaxrod import native
from jaxrod.grid import _project_xla, _scale, project_hat

HAS_COMPILER = any(shutil.which(c) for c in ("g++", "c++", "clang++"))
needs_kernel = pytest.mark.skipif(not HAS_COMPILER, reason="no C++ compiler: the XLA formulation runs")
# Same arithmetic in another order (s·w then x·w − d·(s·w), against (x − d·s)·w), with FMA contraction
# where the compiler chooses: a few ulps of max|ĝ| (the projection has norm 1 and |w| ≤ max|w|).
RTOL = {jnp.float64: 1e-14, jnp.float32: 1e-5}


def _case(n, dtype, seed=0, spectral=False):
    grid = jaxrod.Grid(n, 2.0, spectral=spectral, dtype=dtype)
    k = jax.random.split(jax.random.PRNGKey(seed), 2)
    shape = (3, n, n, n // 2 + 1)
    gh = jax.random.normal(k[0], shape, dtype) + 1j * jax.random.normal(k[1], shape, dtype)
    return grid, gh


def _rel(a, b):
    return float(jnp.max(jnp.abs(a - b)) / jnp.max(jnp.abs(b)))


def _reference(grid, gh, c, table):
    """The XLA formulation with the same scale, w = (c₀ + c₁ t)/c₂."""
    d, inv_dd, _ = grid.projection_factors()
    return _project_xla(d, inv_dd, gh, _scale(jnp.asarray([*c[:3], 0.0], gh.real.dtype), table, False))


@needs_kernel
def test_kernel_is_built_where_a_compiler_exists():
    """Where a C++ compiler exists (CI's machine has one) the kernel must build, not silently fall back."""
    assert native.available(), native.status()
    assert native.status().startswith("native kernel")


@needs_kernel
@pytest.mark.parametrize("dtype", [jnp.float64, jnp.float32])
@pytest.mark.parametrize("n, spectral", [(8, False), (12, True)])
def test_native_projection_equals_the_xla_formulation(dtype, n, spectral):
    grid, gh = _case(n, dtype, spectral=spectral)
    _, lap = grid.symbols()
    table = np.where(lap < 0, -1.0 / np.where(lap < 0, lap, -1.0), 0.0)  # the Stokes solve's −1/λ
    c = (0.25, 1.5, 0.7)
    fn = jax.jit(lambda gh, c2: project_hat(grid, gh, (c[0], c[1], c2, 0), table))
    assert "jaxrod_project" in fn.lower(gh, c[2]).as_text()  # the kernel runs, not the fallback
    assert _rel(fn(gh, c[2]), _reference(grid, gh, c, table)) < RTOL[dtype]
    # coef=None is the bare projection (w = 1); and c₂ = 0 gives w = 0, as `_scale` does.
    d, inv_dd, _ = grid.projection_factors()
    assert _rel(jax.jit(lambda gh: project_hat(grid, gh))(gh), _project_xla(d, inv_dd, gh)) < RTOL[dtype]
    assert float(jnp.max(jnp.abs(fn(gh, 0.0)))) == 0.0


@needs_kernel
def test_native_projection_batches_under_vmap_like_a_loop():
    grid, gh = _case(8, jnp.float64, seed=1)
    table = np.asarray(grid.projection_factors()[2])
    G = jnp.stack([gh, 2j * gh, gh.conj()])
    C = jnp.asarray([[0.0, 1.0, 0.7], [1.0, 0.5, 1.3], [2.0, -1.0, 0.4]])
    P = lambda x, c: project_hat(grid, x, (c[0], c[1], c[2], 0), table)
    ref = lambda x, c: _reference(grid, x, c, table)
    tol = RTOL[jnp.float64]
    assert _rel(jax.jit(jax.vmap(P, (0, None)))(G, C[0]), jnp.stack([ref(x, C[0]) for x in G])) < tol
    assert _rel(jax.jit(jax.vmap(P, (None, 0)))(gh, C), jnp.stack([ref(gh, c) for c in C])) < tol
    assert _rel(jax.jit(jax.vmap(P))(G, C), jnp.stack([ref(x, c) for x, c in zip(G, C)])) < tol
    nested = jax.jit(jax.vmap(jax.vmap(P, (None, 0)), (0, None)))(G, C)
    assert nested.shape == (3, 3, *gh.shape)
    assert _rel(nested, jnp.stack([jnp.stack([ref(x, c) for c in C]) for x in G])) < tol


@needs_kernel
def test_stokes_solve_derivatives_are_those_of_the_xla_formulation():
    """The kernel computes the primal only; grad (f and μ), jvp (μ) and a second derivative in μ go
    through the XLA formulation, so they agree with the run that never uses the kernel to round-off,
    and the μ-derivative matches u ∝ 1/μ exactly: ∂u/∂μ = −u/μ."""
    n = 8
    grid = jaxrod.Grid(n, 2.0)
    f = jax.random.normal(jax.random.PRNGKey(3), (3, n, n, n))
    weight = jnp.sin(jnp.arange(n) * 0.7)
    loss = lambda f, mu: jnp.sum(jaxrod.stokes_solve(grid, f, mu) ** 2 * weight)
    solve = lambda mu: jaxrod.stokes_solve(grid, f, mu)
    mu = 0.3

    def all_derivatives():
        g = jax.grad(loss, argnums=(0, 1))(f, mu)
        u, du = jax.jvp(solve, (mu,), (1.0,))
        d2 = jax.grad(jax.grad(loss, argnums=1), argnums=1)(f, mu)
        return g, u, du, d2

    assert "jaxrod_project" in jax.jit(jax.grad(loss, argnums=1)).lower(f, mu).as_text()
    (gf, gm), u, du, d2 = all_derivatives()
    native.set_enabled(False)
    try:
        assert "jaxrod_project" not in jax.jit(jax.grad(loss, argnums=1)).lower(f, mu).as_text()
        (gf_x, gm_x), u_x, du_x, d2_x = all_derivatives()
    finally:
        native.set_enabled(None)
    # Round-off of sums over n³ = 512 terms of O(1) values.
    assert _rel(gf, gf_x) < 1e-12 and abs(gm - gm_x) < 1e-12 * abs(gm_x)
    assert _rel(u, u_x) < 1e-14 and _rel(du, du_x) < 1e-12 and abs(d2 - d2_x) < 1e-12 * abs(d2_x)
    assert _rel(du, -u / mu) < 1e-12
    # loss ∝ μ⁻², so d²loss/dμ² = 6 loss/μ².
    assert abs(d2 - 6 * loss(f, mu) / mu**2) < 1e-11 * abs(d2)


@pytest.mark.parametrize("value, expected", [("0", False), ("off", False), ("1", True), ("", True)])
def test_switches_read_when_tracing(monkeypatch, value, expected):
    monkeypatch.setenv("JAXROD_NATIVE", value)
    assert native.enabled() is expected
    native.set_enabled(not expected)
    try:
        assert native.enabled() is (not expected)
    finally:
        native.set_enabled(None)
    assert native.enabled() is expected
    if not expected:
        assert native.status().startswith("disabled")


def test_without_a_compiler_the_xla_formulation_runs(monkeypatch):
    monkeypatch.setattr(native, "_state", {"tried": False, "ok": False, "why": "", "path": None})
    monkeypatch.setattr(native, "_compiler", lambda: None)
    assert not native.available()
    assert "no C++ compiler" in native.status()
    grid, gh = _case(8, jnp.float64)
    fn = jax.jit(lambda gh, mu: project_hat(grid, gh, (0.0, 1.0, mu, 0), grid.projection_factors()[2]))
    assert "jaxrod_project" not in fn.lower(gh, 0.5).as_text()
    with pytest.raises(RuntimeError, match="unavailable"):
        native.projection(gh, *([None] * 6))


@needs_kernel
def test_a_failed_build_falls_back_and_says_why(monkeypatch, tmp_path):
    broken = tmp_path / "projection.cc"
    broken.write_text("this is not C++\n")
    monkeypatch.setattr(native, "_state", {"tried": False, "ok": False, "why": "", "path": None})
    monkeypatch.setattr(native, "_SOURCE", broken)
    monkeypatch.setenv("JAXROD_CACHE_DIR", str(tmp_path / "cache"))
    assert not native.available()
    assert "compiling projection.cc failed" in native.status()
    assert not list((tmp_path / "cache").glob("*.so"))  # nothing half-written is left to be loaded


@needs_kernel
def test_the_build_is_cached(monkeypatch, tmp_path):
    """The first build writes the library into JAXROD_CACHE_DIR; a later process (a fresh state) loads it
    without compiling again."""
    monkeypatch.setenv("JAXROD_CACHE_DIR", str(tmp_path))
    compiles = []
    run = native.subprocess.run

    def counting(cmd, **kw):
        if "-shared" in cmd:
            compiles.append(cmd)
        return run(cmd, **kw)

    monkeypatch.setattr(native.subprocess, "run", counting)
    for _ in range(2):
        monkeypatch.setattr(native, "_state", {"tried": False, "ok": False, "why": "", "path": None})
        assert native.available(), native.status()
    assert len(compiles) == 1 and len(list(tmp_path.glob("projection-*.so"))) == 1


def test_native_projection_rejects_real_input():
    if not native.available():
        pytest.skip(native.status())
    with pytest.raises(ValueError, match="complex64 or complex128"):
        native.projection(jnp.zeros((3, 4, 4, 3)), *([None] * 6))
