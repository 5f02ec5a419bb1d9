"""Steppers: the time-stepping methods as objects behind one interface (`AbstractStepper`).

| stepper | what | fluid models | Δt bound by `stable_dt` | reverse AD |
|---|---|---|---|---|
| `Midpoint()` | each model's explicit second-order step (`jaxrod.step`) | all | yes | yes |
| `RKC(...)` | Runge–Kutta–Chebyshev (`jaxrod.chebyshev`) | quasi-static | no | fixed `stages` |
| `Adaptive(...)` | diffrax Bogacki–Shampine 3(2), PID control | quasi-static | no | yes |

`jaxrod.solve`, `jaxrod.simulate`, `jaxrod.ensemble` and `jaxrod.fit` take one as `stepper=`; the
method strings `"midpoint"`, `"rkc"` and `"adaptive"` of `simulate(method=...)` are aliases of the
defaults.

**The interface.** A stepper is an `eqx.Module` whose settings are static fields. The drivers call

- `check(scene, where)` once, on the host: raise `ValueError` if the stepper does not apply to the scene;
- `init(scene, state)` once, inside `jit`: the data the stepper carries from step to step (`None` by
  default; RKC's power-iteration vector);
- `step(scene, state, dt, carry)` for every step, inside `jit`: `(state, carry)` after one step Δt;
- `start(scene, state, dt, carry)` instead of `step` for the first step of a run from t = 0 (not of a
  resumed one; default: `step`; RKC's start-up substeps);
- `prepare(scene, dt)` once on the host in `solve`, `fit` and `ensemble` when the scene is concrete: the
  stepper with whatever fixes the scan's structure chosen from the scene (default: itself; RKC's stage
  count);
- `verify(carry, dt, where, throw=..., trajectory=...)` on the host after a run with its final carry
  (default: nothing; RKC's stiffness guard), and `unstable(carry, dt)`, its condition as an array for
  `eqx.error_if` when the run is traced;

and read the class attributes `name` (the method string written to files) and `explicit` (Δt is bound
by the explicit stability limit, so `check_dt` compares it with `jaxrod.stable_dt`), and the properties
`differentiable` (reverse mode follows the step) and `evaluations_per_step` (the default checkpoint
segments of `solve` hold about the same work for every stepper); `attributes()` are
the settings written to files and compared on resume. A new method is one subclass
(see the documentation's *Extending jaxrod* page).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from ..scene import Scene
from ..scene.state import State


class AbstractStepper(eqx.Module):
    """The interface of a time-stepping method (module docstring)."""

    name: ClassVar[str] = "stepper"
    explicit: ClassVar[bool] = False

    @property
    def differentiable(self) -> bool:
        """Whether reverse-mode AD (`jax.grad`, `jaxrod.fit`) can go through the step."""
        return True

    @property
    def evaluations_per_step(self) -> float:
        """About how many rate evaluations a step costs (2, the midpoint's, by default): the default
        checkpoint segments of `solve` hold the same work whatever the stepper."""
        return 2.0

    def check(self, scene: Scene, where: str) -> None:
        """Raise `ValueError` unless the stepper applies to `scene` (called once, on the host)."""

    def init(self, scene: Scene, state: State):
        """The data carried from step to step, from the initial state (`None`: nothing)."""
        return None

    def step(self, scene: Scene, state: State, dt, carry):
        """One step Δt: `(state, carry)` → `(state, carry)`. Pure and jittable."""
        raise NotImplementedError(f"{type(self).__name__} defines no step")

    def start(self, scene: Scene, state: State, dt, carry):
        """The first step of a run from t = 0 (default: `step`)."""
        return self.step(scene, state, dt, carry)

    def prepare(self, scene: Scene, dt) -> AbstractStepper:
        """The stepper for a run of the concrete `scene` at `dt`, with the settings that fix the scan's
        structure chosen (default: itself)."""
        return self

    def verify(self, carry, dt, where: str, *, throw: bool = True, trajectory=None) -> None:
        """Check a finished run from its final `carry` on the host: raise (or, with `throw=False`, warn)
        if its steps were not to be trusted (default: nothing)."""

    def unstable(self, carry, dt):
        """`verify`'s error condition as a boolean array, for `eqx.error_if` in a traced run."""
        return jnp.zeros((), bool)

    def __str__(self) -> str:
        """One line: `Name(field=value, ...)` (for error messages; `repr` spans several lines)."""
        fields = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in dataclasses.fields(self))
        return f"{type(self).__name__}({fields})"

    def attributes(self) -> dict:
        """`run.method` and the settings, as flat file attributes (`jaxrod.io`)."""
        out = {"run.method": self.name}
        for field in dataclasses.fields(self):
            v = getattr(self, field.name)
            out[f"run.{self.name}.{field.name}"] = -1 if v is None else v
        return out


class AbstractQuasiStaticStepper(AbstractStepper):
    """A stepper that integrates the rates (U, Ω) = −M ∂E of a quasi-static model (`Stokes`, `Dry`)."""

    def check(self, scene: Scene, where: str) -> None:
        if not scene.fluid.quasi_static:
            raise ValueError(
                f"{where}: the {type(self).__name__} stepper integrates the rates of a quasi-static scene "
                f"(Stokes, Dry); a {type(scene.fluid).__name__} scene has a fluid state: use "
                "jaxrod.Midpoint()."
            )


class Midpoint(AbstractStepper):
    """The explicit second-order step of each fluid model, `scene.fluid.step` (`jaxrod.step`): the
    midpoint rule on the rod and the rotation group for `Stokes` and `Dry`, the Lai–Peskin IB step for
    `NavierStokes` (`jaxrod.scene.fluids`). Δt is bound by `jaxrod.stable_dt`. No settings."""

    name: ClassVar[str] = "midpoint"
    explicit: ClassVar[bool] = True

    def step(self, scene: Scene, state: State, dt, carry):
        return scene.fluid.step(scene, state, dt), carry
