"""The fast headless engine: numba kernels (:mod:`.kernels`), the run driver
(:mod:`.simulation`), the plain-Python reference world (:mod:`.reference`)."""
