"""Time integration: the rod update.

- `step`: one step of a scene (`step`, `rates`) and what the drivers read off a state;
- `steppers`: the interface `AbstractStepper` and `Midpoint`; `chebyshev` (`RKC`) and `adaptive`
  (`Adaptive`) are the steppers for stiff and for error-controlled quasi-static runs;
- `timestep`: the stability limit of the explicit step (`stable_dt`) and the check of `simulate`;
- `drivers`: `solve` (pure, differentiable) and `simulate` (files, progress, resume).
"""
