"""Fluid models as objects (issue 17): each model owns its part of the step, so a model of one's own is
one class, and every stepper and driver runs it unchanged.

`Hurried` is a quasi-static model whose rates are twice those of `Dry` (half the drags). Its flow at
time t is Dry's at 2t, and in floating point the identity is exact step by step: a step Δt of Hurried
computes Xⁿ + (½Δt)(2U), Dry's step 2Δt computes Xⁿ + (½·2Δt)U, and scaling by 2 is exact in binary.
So `Midpoint` and `RKC` runs of Hurried agree with the Dry runs of twice the step to round-off.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxrod


class Hurried(jaxrod.AbstractQuasiStatic):
    """A user-defined model: rates twice those of `jaxrod.Dry(drag, rotational_drag)`."""

    dry: jaxrod.Dry

    def rates(self, scene, rod, t):
        U, W = self.dry.rates(scene, rod, t)
        return 2 * U, 2 * W

    def stable_dt(self, scene):
        return 0.5 * self.dry.stable_dt(scene)

    def attributes(self):
        return {"fluid.drag": float(self.dry.drag) / 2}


ROD = jaxrod.ring(24, 1.0, 2.0, perturbation=(2, 0.05))
MOD = jaxrod.Moduli([1.0, 1.0, 0.8], 30.0)
DRY = jaxrod.Dry(1.0, 1.5)


@pytest.mark.parametrize("stepper", [jaxrod.Midpoint(), jaxrod.RKC()], ids=["midpoint", "rkc"])
def test_a_user_fluid_model_runs_in_every_stepper(stepper, tmp_path):
    """Hurried with Δt against Dry with 2Δt, 40 steps: equal to 1e-13 (round-off of the rates'
    evaluation order; the identity of the module docstring). `simulate` writes its attributes and
    kind, and `stable_dt` is the model's own (half Dry's)."""
    fast = jaxrod.Scene(ROD, MOD, Hurried(DRY))
    slow = jaxrod.Scene(ROD, MOD, DRY)
    dt = 0.4 * jaxrod.stable_dt(fast) if isinstance(stepper, jaxrod.Midpoint) else 2e-3
    a = jaxrod.simulate(fast, 40 * dt, dt, out=tmp_path / "h.h5", progress=False, stepper=stepper)
    b = jaxrod.solve(slow, 80 * dt, 2 * dt, stepper=stepper)
    np.testing.assert_allclose(a.X, b.X, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.D, b.D, rtol=0, atol=1e-13)
    attrs = jaxrod.io.attributes(tmp_path / "h.h5")
    assert attrs["scene.kind"] == "hurried" and attrs["fluid.drag"] == 0.5
    assert jaxrod.stable_dt(fast) == pytest.approx(0.5 * jaxrod.stable_dt(slow), rel=1e-15)


def test_the_grid_models_report_their_state_and_defaults():
    """What the drivers ask of each model: the fluid state (u at rest for NS, none otherwise), whether
    rates exist, the default checkpoint segment of `solve`, the kind."""
    g = jaxrod.Grid(8, 4.0)
    rod = jaxrod.scene.centered(jaxrod.ring(16, 1.0, 1.0), 4.0)
    ns = jaxrod.Scene(rod, MOD, jaxrod.NavierStokes(g, 1.0, 0.1, advect=False))
    st = jaxrod.Scene(rod, MOD, jaxrod.Stokes(g, 0.1))
    assert ns.u.shape == (3, 8, 8, 8) and float(jnp.abs(ns.u).max()) == 0.0 and st.u is None
    assert (ns.kind, st.kind, jaxrod.Scene(rod, MOD, DRY).kind) == ("unsteady-stokes", "stokes", "dry")
    assert not ns.fluid.quasi_static and st.fluid.quasi_static and DRY.quasi_static
    assert (ns.fluid.checkpoint_every, st.fluid.checkpoint_every) == (16, 4)
    with pytest.raises(TypeError, match=r"rates: defined for the quasi-static models"):
        ns.fluid.rates(ns, rod, 0.0)
    with pytest.raises(ValueError, match=r"simulate: the RKC stepper integrates the rates of a quasi-static"):
        jaxrod.simulate(ns, 0.02, 0.01, stepper=jaxrod.RKC(), progress=False)
