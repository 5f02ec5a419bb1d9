"""Analysis: analytic solutions of the rod (`analytic`), diagnostics of trajectories and files
(`diagnostics`: growth rates, mode series, writhe/twist/linking series, plots of a file) and the
topology of closed curves (`topology`: writhe, twist, linking number, mode amplitudes)."""
