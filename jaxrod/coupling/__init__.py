"""Immersed-boundary coupling, the rod ↔ fluid exchange of eqs. (93)–(98).

- `delta`: the regularized delta δ_c (`Delta`: the Peskin and cosine 4-point kernels of width c);
- `ib`: spreading and interpolation of forces and couples, with the supports shared between them;
- `exchange`: the two halves of one stage: loads spread onto the grid, velocities interpolated back;
- `hydrodynamic`: the effective translational and rotational radii of the delta (measured).
"""
