"""What a volpipe process pays before its first sample, and what it can skip.

Numba loads its NumPy implementations (``numba.np.arraymath``, ``numba.np.linalg``) at the
first compile or cache load of a process, and ``arraymath`` then probes for BLAS by
importing ``scipy.linalg.cython_blas``: about 0.5–0.8 s of SciPy import on this machine for
a library no volpipe kernel calls (they use no ``np.dot``, ``@`` or ``np.linalg``). A process
that only runs volpipe's kernels — the command line, one process per workflow job — can
skip that probe; Numba then reports ``np.dot`` inside jitted code as unavailable, in this
process only. Library users who import volpipe next to their own BLAS-using Numba code
never call this.
"""
from __future__ import annotations

import sys

_PROBE = "scipy.linalg.cython_blas"


def skip_blas_probe() -> bool:
    """Load Numba's NumPy implementations without its BLAS probe (module docstring).

    Returns
    -------
    bool
        True when the probe was skipped; False, having done nothing, when SciPy's BLAS
        or Numba's NumPy implementations were loaded already.
    """
    if _PROBE in sys.modules or "numba.np.arraymath" in sys.modules:
        return False
    sys.modules[_PROBE] = None  # the probe's import now fails at once (ImportError)
    try:
        import numba.np.arraymath  # noqa: F401 - loaded here, without the probe
        import numba.np.linalg  # noqa: F401
    finally:
        if sys.modules.get(_PROBE, 0) is None:
            del sys.modules[_PROBE]  # later real imports of SciPy's BLAS work as usual
    return True
