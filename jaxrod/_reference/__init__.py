"""References and problem builders shared by `tests/` and `scripts/` (internal: not exported from `jaxrod`,
no API page; the library itself never imports this package, `tests/test_layout.py` checks it).

- `reference_ib`: an independent NumPy implementation of the coupled immersed-boundary step;
- `hand_loads`: the discrete loads of eqs. (84)–(89) written by hand;
- `problems`: the bank of random rods and moduli, and the rod that relaxes to a helix;
- `results`: the machine description and the writing of a results file of `scripts/`;
- `contact`, `whirl`, `twirl`, `sediment`, `fit_ring`: the scenes and measurements of the validation
  studies of `scripts/validation/`, which the tests of `tests/validation/` and `tests/loads/` check.

The submodules are imported by name (`from jaxrod._reference.hand_loads import hand_rod_loads`); this
file imports none of them (`whirl` needs SciPy, a development dependency).
"""
