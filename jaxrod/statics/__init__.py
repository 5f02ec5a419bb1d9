"""Statics: equilibria of the rod by Newton iteration on the energy (`relax`) and their linear
stability, with Michell's threshold of the twisted ring (`linear_stability`)."""
