"""A scene in float32, without `jax_enable_x64` (issue 16).

`tests/conftest.py` turns x64 on for the whole pytest process, so the float32 run happens in a
subprocess whose environment does not set `JAX_ENABLE_X64`: there JAX's default float is float32 and
every array of the scene (rod, moduli, grid symbols, fluid) follows it. The parent runs the same scene
in float64 and compares. The scene is a Navier–Stokes one with couples, which goes through every part
of the coupled step (loads, spreading of forces and couples, the fluid step with its FFTs, advection and
projection, interpolation of U and Ω, the rotations of the triads).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import jaxrod
from jaxrod.integrate.step import State, elastic_energy, step
from jaxrod.scene import centered

L, N, M, STEPS, DT = 10.0, 16, 48, 20, 0.01
A, B = [0.3, 0.3, 0.2], 54.0
EPS32 = float(np.finfo(np.float32).eps)  # 1.19e-7


def run():
    """`STEPS` jitted steps of the ring of `tests/integrate/test_simulate.py` (radius 2.5, twist 3, mode-2
    perturbation 0.3, ex4's moduli and fluid) in JAX's default float: the final state and its energy."""
    rod = centered(jaxrod.ring(M, 2.5, 3, perturbation=(2, 0.3)), L)
    sc = jaxrod.Scene(rod, jaxrod.Moduli(A, B), jaxrod.NavierStokes(jaxrod.Grid(N, L), 1.0, 0.01))
    state, jstep = State(sc.rod, sc.u), jax.jit(step)
    for _ in range(STEPS):
        state = jstep(sc, state, DT)
    return sc, state, elastic_energy(sc, state)


CHILD = """
import json, sys
import jax
import numpy as np
sys.path.insert(0, {tests!r})
from test_float32 import run
sc, state, E = run()
values = {{"X": state.rod.X, "D": state.rod.D, "u": state.u, "E": E, "mu": sc.fluid.mu, "a": sc.moduli.a}}
np.savez({path!r}, **{{k: np.asarray(v) for k, v in values.items()}})
dtypes = {{k: str(v.dtype) for k, v in values.items()}}
print(json.dumps({{"x64": jax.config.jax_enable_x64, "float": str(jax.numpy.result_type(float)), **dtypes}}))
"""


def test_float32_scene_without_x64_matches_float64(tmp_path):
    """20 steps in float32: every output is float32 and finite, the triads stay orthonormal to float32
    round-off, and X, D, u and the energy agree with the float64 run within bounds set by float32's
    ε = 1.2e-7 and the number of steps (each derived in a comment below; measured values in brackets)."""
    path = tmp_path / "f32.npz"
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    code = CHILD.format(tests=str(Path(__file__).parent), path=str(path))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    meta = json.loads(proc.stdout.strip().splitlines()[-1])
    assert meta.pop("x64") is False and meta.pop("float") == "float32"
    assert set(meta.values()) == {"float32"}, meta  # X, D, u, E and the scene's parameters
    f32 = np.load(path)
    assert all(np.all(np.isfinite(f32[k])) for k in f32.files)

    sc, state, E = run()  # float64: this process has x64
    assert state.rod.X.dtype == jnp.float64
    X64, D64, u64 = (np.asarray(v) for v in (state.rod.X, state.rod.D, state.u))
    X, D, u = (f32[k].astype(np.float64) for k in ("X", "D", "u"))
    S, ds = STEPS, float(sc.rod.ds)

    # Triads: each step multiplies them by a rotation in float32, a few ε per entry (3-term dot
    # products); the initial rounding is ε/2. Over S steps ≤ 3(S + 1)ε = 7.5e-6 [measured 1.1e-6 and
    # 8e-7 for orthonormality and for D against float64].
    bound_D = 3 * (S + 1) * EPS32
    orth = np.abs(np.einsum("kij,klj->kil", D, D) - np.eye(3)).max()
    dD = np.abs(D - D64).max()
    # Centerline: Xⁿ⁺¹ = Xⁿ + ΔtU rounds at ε max|X| per step, plus the initial rounding: (S + 1)ε
    # relative to max|X| (the velocity's own error, times the displacement ~1e-3, is far smaller)
    # [1.7e-7].
    bound_X = (S + 1) * EPS32
    dX = np.abs(X - X64).max() / np.abs(X64).max()
    # Fluid: u is linear in the force density, whose error is that of the strains Γ = D·e/Δs: the edges
    # e are differences of coordinates of size max|X| ≈ 7.6, so δΓ ≈ ε max|X|/Δs and δ(∂E/∂X) ≈ 2b δΓ
    # (a difference of two F = b(Γ − δ₃) D). Relative to the largest force max|∂E/∂X| at the start
    # (0.33): 2b ε max|X| / (Δs max|∂E/∂X|) = 9e-4 [9e-5].
    gX0 = np.asarray(jaxrod.energy_gradient(sc.rod, sc.moduli)[0])
    bound_u = 2 * B * EPS32 * np.abs(X64).max() / (ds * np.abs(gX0).max())
    du = np.abs(u - u64).max() / np.abs(u64).max()
    # Energy: quadratic in curvatures Kᵢ, difference quotients of the triads over Δs (eq. 88), so
    # δE/E ≈ 2 δK/K with δK ≈ bound_D/Δs and K ≈ the dominant twist 3/R = 1.2: 4e-5 [4e-7].
    bound_E = 2 * bound_D / (ds * 3 / 2.5)
    dE = abs(float(f32["E"]) - float(E)) / float(E)
    print(f"float32 vs float64, {S} steps: |DD^T - I| {orth:.1e}, D {dD:.1e} (bound {bound_D:.1e})")
    print(f"X {dX:.1e} (bound {bound_X:.1e}), u {du:.1e} (bound {bound_u:.1e}), E {dE:.1e} ({bound_E:.1e})")
    moved_X = np.abs(X64 - np.asarray(sc.rod.X)).max() / np.abs(X64).max()
    moved_D = np.abs(D64 - np.asarray(sc.rod.D)).max()
    print(f"moved: X {moved_X:.1e}, D {moved_D:.1e}")
    assert orth <= bound_D and dD <= bound_D
    assert dX <= bound_X
    assert du <= bound_u
    assert dE <= bound_E
    # and the state did evolve: the float64 run moved well beyond these bounds
    assert moved_X > 10 * bound_X and moved_D > 10 * bound_D
