"""Average march: the length-weighted mean of the first entry's field along the chord
(finite samples only), shown through its transfer function."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .composite import ray_frame, u_after
from .march_extreme import project
from .sampling import FASTMATH, sample


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ray(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out):
    """March one ray: the chord-length-weighted mean of its finite samples, through the LUT.

    The sums are float64 in both precisions (see :mod:`.composite`).

    Parameters
    ----------
    kind : Average
    vol, chans, cells, rayin, extra : NamedTuple
        The borrowed named inputs (:mod:`.inputs`); the first channel's component and LUT
        are read, ``cells`` and ``extra`` are not.
    ox, oy, oz, dx, dy, dz, t0, t1, h : float64
        The ray and its chord, as :func:`.composite.ray_frame` takes them.
    out : working float array (8,)
        Written where a sample is finite: ``out[0:4]`` the mean's premultiplied colour and
        opacity (:func:`.march_extreme.project`), ``out[4]`` the depth, which is the chord's
        entry ``t0``; ``out[5]`` 0 always.

    Returns
    -------
    int
        Samples taken, finite or not (only finite ones enter the mean).
    """
    gex, gey, gez, gdx, gdy, gdz, L, j = ray_frame(vol, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h)
    step = rayin.step
    c = chans.comp[0]
    vsum = 0.0
    lsum = 0.0
    k = 0
    u = step - step
    while u < L:
        u_next = u_after(k, j, step)
        seg = np.float64(min(u_next, L) - u)
        v = sample(vol, c, gex + u * gdx, gey + u * gdy, gez + u * gdz, rayin.nearest)
        if math.isfinite(v):
            vsum += np.float64(v) * seg
            lsum += seg
        k += 1
        u = u_next
    out[5] = 0
    if lsum > 0:
        project(chans, rayin, vsum / lsum, t0, out)
    return k
