"""Time integration: the rod update.

- `step`: one step of a scene (`step`, `rates`) and what the drivers read off a state;
- `steppers`: the interface `AbstractStepper` (eight members) and `Midpoint`; `chebyshev` (`RKC`) and
  `adaptive` (`Adaptive`) are the steppers for stiff and for error-controlled quasi-static runs;
- `timestep`: the stability limit of the explicit step (`stable_dt`) and the check of `simulate`;
- `engine`: the one run engine (the step, the frames, the diagnostic) of every driver;
- `drivers`: `solve` (pure, differentiable); `simulation`: `simulate` (files, progress, resume).
"""
