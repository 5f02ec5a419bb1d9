"""`Adaptive` without a host callback (issue 31): diffrax runs with `throw=False` and jaxrod checks its
result, so the compiled run holds no callback (JAX's persistent compilation cache writes it), and a run
that reaches `max_steps` or meets non-finite rates still stops with a `jaxrod.StabilityError` naming the
cause and the fix.

A host callback is found in the lowered program (StableHLO) by its custom call: JAX lowers every
`jax.pure_callback`/`io_callback`, which `eqx.error_if` uses, to a custom call whose target ends in
`_callback` (`xla_ffi_python_cpu_callback` on the CPU; `jax/_src/callback.py`, JAX 0.10). The control
test checks that marker on a program that has one.
"""

import re

import equinox as eqx
import jax
import jax.numpy as jnp
import pytest
from jaxtyping import Array, Float

import jaxrod
from jaxrod.integrate import simulation


def callbacks(text: str) -> list[str]:
    """The custom-call targets of the host callbacks in a lowered program's text."""
    return re.findall(r"custom_call @(\w*callback\w*)", text)


class Blowup(jaxrod.AbstractTerm):
    """E = s(t) Σ|X|², s = 0 before the time `at` and NaN from it on: rates that turn non-finite at t =
    `at` (a leaf: every value runs the same compiled program)."""

    at: Float[Array, ""]
    passive = False

    def __init__(self, at):
        self.at = jnp.asarray(at, float)

    def energy(self, rods, t):
        return jnp.where(t >= self.at, jnp.nan, 0.0) * jnp.sum(rods[0].X ** 2)


def scene(at=1e9):
    """The Dry ring of `test_steppers.py` (24 nodes), with the `Blowup` term."""
    rod = jaxrod.ring(24, 1.0, 2.0, perturbation=(2, 0.05))
    return jaxrod.Scene(rod, jaxrod.Moduli([1.0, 1.0, 0.8], 30.0), jaxrod.Dry(1.0, 1.0), terms=(Blowup(at),))


def test_the_marker_finds_an_error_if():
    """Control: a program with one `eqx.error_if` lowers to host callbacks (equinox's raise and its NaN
    fill), found by `callbacks`."""
    text = jax.jit(lambda x: eqx.error_if(x, x > 0, "positive")).lower(1.0).as_text()
    assert len(callbacks(text)) >= 1


def test_adaptive_run_holds_no_host_callback(monkeypatch):
    """The chunk of an `Adaptive` simulate run (the program JAX's persistent cache would write), lowered
    with the run's own arguments and not compiled: no host callback in it."""
    seen = []

    class Lowered(Exception):
        pass

    def lower_only(*args, **kwargs):
        seen.append(engine_chunk.lower(*args, **kwargs).as_text())
        raise Lowered

    engine_chunk = simulation._chunk
    monkeypatch.setattr(simulation, "_chunk", lower_only)
    with pytest.raises(Lowered):
        jaxrod.simulate(scene(), 0.1, 0.05, stepper=jaxrod.Adaptive(), progress=False)
    assert len(seen) == 1 and "diffeqsolve" in seen[0]  # the run's chunk, with diffrax's loop in it
    assert callbacks(seen[0]) == []


# One compiled solve for both failures: the same stepper and scene structure, `at` a leaf. At rtol = atol
# = 1e-10 an interval of 0.05 takes more than 2 internal steps (its first trial of 0.05 alone has an error
# far above 1e-10); with `at` = 1e-3 the first trial step's later stages (t ≥ 0.025) are NaN.
STEPPER = jaxrod.Adaptive(1e-10, 1e-10, max_steps=2)


def test_max_steps_is_a_stability_error_naming_max_steps():
    with pytest.raises(
        jaxrod.StabilityError,
        match=r"^solve: Adaptive: an interval dt = 0\.05 needed more than max_steps = 2 internal steps .*"
        r"the maximum number of solver steps was reached, .*Try increasing max_steps",
    ):
        jaxrod.solve(scene(), 0.1, 0.05, stepper=STEPPER)


def test_nonfinite_rates_are_a_stability_error_naming_them():
    with pytest.raises(
        jaxrod.StabilityError,
        match=r"^solve: Adaptive: the rates turned non-finite \(NaN or inf\) at a trial step inside an "
        r"interval dt = 0\.05",
    ):
        jaxrod.solve(scene(1e-3), 0.1, 0.05, stepper=STEPPER)
