"""Output: saved frames (`trajectory`: `Trajectory`), the HDF5 files with their XDMF sidecar and
resume (`io`), and plots of a rod (`plot`)."""
