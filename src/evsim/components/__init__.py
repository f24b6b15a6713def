"""Physical components of the powertrain, one module each, with compiled (numba) formulas."""

from evsim._numba_start import defer_blas_probe

defer_blas_probe()  # before any component is compiled or loaded from numba's cache
