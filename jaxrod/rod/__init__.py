"""The rod: centerline points X at half-integer nodes and orthonormal triads D at integer nodes
(`rod`: `Rod`, `Moduli`, `ring`/`straight`/`helix`), rotations of the triads (`rotation`) and the
tangent space of a configuration for linearizations (`tangent`)."""
