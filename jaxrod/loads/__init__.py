"""Loads: the elastic energy of eq. (70) with its strains and curvatures (`energy`), and the forces
and couples from it by automatic differentiation (`loads`). New loads are new energy terms here."""
