"""Let numba load its NumPy implementations without importing SciPy's BLAS first.

The first time numba compiles a function or loads one from its cache, it loads its
implementations (``CPUContext.refresh``), among them ``numba.np.arraymath``, whose module body
probes for a BLAS by importing
``scipy.linalg.cython_blas``. Importing ``scipy.linalg`` costs 0.2–0.3 s (measured here: a
quarter of a fresh process's import and first run), and evsim's kernels use no BLAS.

:func:`defer_blas_probe` has numba load them now with the probe answered "absent" (a ``None``
entry in ``sys.modules`` makes the import fail at once, without importing SciPy), removes the entry,
and sets numba's flag to what the probe would have found: SciPy installed, BLAS available. A
user's own jitted ``np.dot`` or ``np.linalg`` code in the same process behaves as before: numba
imports SciPy's BLAS when it compiles such code (``numba.np.linalg.ensure_blas``). Nothing is
done when the module or the BLAS is already imported, or when numba has no such flag.
"""

from __future__ import annotations

import importlib.util
import sys

_PROBE = "scipy.linalg.cython_blas"
_ARRAYMATH = "numba.np.arraymath"


def defer_blas_probe() -> bool:
    """Have numba load its implementations without importing SciPy's BLAS; True if this call
    did it."""
    if _ARRAYMATH in sys.modules or _PROBE in sys.modules:
        return False
    from numba.core.registry import cpu_target

    sys.modules[_PROBE] = None  # type: ignore[assignment]
    try:
        # numba's own first-use loading of its implementations, in its own order (rather than
        # importing numba.np.arraymath alone, ahead of the modules numba loads before it)
        cpu_target.target_context.refresh()
    finally:
        if _PROBE in sys.modules and sys.modules[_PROBE] is None:
            del sys.modules[_PROBE]
    import numba.np.arraymath as arraymath
    if not hasattr(arraymath, "_HAVE_BLAS"):  # pragma: no cover - numba changed its internals
        return False
    arraymath._HAVE_BLAS = importlib.util.find_spec("scipy") is not None
    return True
