"""Inverse problems: the named parameters of a scene (`parameters`), fitting them to observed motion
by gradient (`fit`) and batches of scenes in one compiled call (`ensemble`)."""
