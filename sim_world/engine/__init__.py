"""The fast headless engine: numba kernels (:mod:`.kernels`), the run driver (:mod:`.simulation`).

The plain-Python reference world (:mod:`.reference`).
"""
