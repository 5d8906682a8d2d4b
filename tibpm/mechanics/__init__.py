"""Numpy/scipy mechanics of a bonded sample, no Taichi: the static network solver, the stable
time step, the volumetric terms' formulas, micro–macro factors, the layer wave and the linear
predictions of process loadings (through compliant walls too)."""
