"""volpipe's Numba ray-casting kernels, split by concern.

- :mod:`.inputs`: the named inputs (NamedTuples of arrays) and the march kinds;
- :mod:`.sampling`: working precision, jitter, the ray–box chord, trilinear stencils;
- :mod:`.classify`: value → LUT row;
- :mod:`.composite`: the sample model, compositing, empty-space skipping;
- one march per ray mode: :mod:`.march_composite` (one field), :mod:`.march_mix`
  (several fields mixed, 2-D primitives, shading), :mod:`.march_extreme` (MIP/MinIP),
  :mod:`.march_average`, :mod:`.march_iso`;
- :mod:`.driver`: tiles, primary rays, supersampling, the kind dispatch.

Everything here is prepared and validated by :mod:`volpipe.render.api`; nothing here
raises for user input.
"""
from .._numba_cache import install as _install_cache

_install_cache()  # before any kernel is decorated: cached kernels keyed by all renderer sources
