"""Composite classification of one field through one channel (the common scene): colour
by the field's own LUT coordinate, no 2-D primitives, shaded or not.

The ray's loop is :func:`.composite.composite_ray`; the samples between two macrocell
look-ups run in one tight loop (:func:`run_one`) whose per-channel tests and LUT row
are hoisted. The payload is ``(lut row (n, 6), lo, inv, uselog, shade)`` with ``shade`` the
shading parameters, or ``None`` for the unshaded kind: the ``None`` picks, at compile
time, the value-only stencil and no lighting (:func:`value_and_gradient`,
:func:`lights`, :func:`lit_colour`). The loop reads the shading parameters as a tuple of
floats (:func:`as_params`), not the array: an array passed to an inlined function costs a
reference-count call each time, here per sample.
"""
from __future__ import annotations

from numba import njit, types
from numba.extending import overload

from ..shading import N_PARAMS
from .lighting import lighting_terms
from .classify import L_B, L_G, L_R, lerp, lut_index, lut_pos
from .composite import composite_sample, first_full, last_k, step_alpha, u_after
from .sampling import FASTMATH, ft, sample, sample4


def as_params(shade):  # pragma: no cover - overloaded
    """The shading parameters as a tuple of floats (``None`` stays ``None``).

    Parameters
    ----------
    shade : float array (N_PARAMS,) or None
        ``volpipe.render.shading.Shading.to_array`` in the working precision.

    Returns
    -------
    tuple of N_PARAMS floats, or None
    """
    raise NotImplementedError


def _as_params_impl():
    # (shade[0], …, shade[N_PARAMS - 1]), written out once at import
    src = ("def impl(shade):\n    return ("
           + ", ".join(f"shade[{i}]" for i in range(N_PARAMS)) + ",)\n")
    scope = {}
    exec(src, scope)  # noqa: S102 - a fixed source built from a constant
    return scope["impl"]


_AS_PARAMS = _as_params_impl()


@overload(as_params, inline="always")
def _as_params(shade):
    if isinstance(shade, types.NoneType):
        return lambda shade: None
    return _AS_PARAMS


def value_and_gradient(shade, vol, gx, gy, gz, nearest):  # pragma: no cover - overloaded
    """Component 0 and, when shaded, its gradient (components 1–3) from one stencil.

    Parameters
    ----------
    shade : tuple or None
        The shading parameters (:func:`as_params`); ``None`` samples the value only.
    vol : MarchVolume
        The volume.
    gx, gy, gz : float (working precision)
        Continuous grid index (x, y, z).
    nearest : bool
        Nearest-voxel instead of trilinear sampling.

    Returns
    -------
    (v, gx, gy, gz) : floats (working precision)
        The value and its gradient (world units); zeros for the gradient unshaded.
    """
    raise NotImplementedError


@overload(value_and_gradient, inline="always")
def _value_and_gradient(shade, vol, gx, gy, gz, nearest):
    if isinstance(shade, types.NoneType):
        def impl(shade, vol, gx, gy, gz, nearest):
            z = gx - gx
            return sample(vol, 0, gx, gy, gz, nearest), z, z, z
        return impl
    return lambda shade, vol, gx, gy, gz, nearest: sample4(vol, 0, gx, gy, gz, nearest)


def lights(shade, alpha):  # pragma: no cover - overloaded
    """Whether a sample is lit and composited.

    Parameters
    ----------
    shade : tuple or None
        The shading parameters; ``None``: always (a compile-time ``True``).
    alpha : float (working precision)
        The sample's segment opacity; shaded samples of zero opacity are skipped.

    Returns
    -------
    bool
    """
    raise NotImplementedError


@overload(lights, inline="always")
def _lights(shade, alpha):
    if isinstance(shade, types.NoneType):
        # unshaded: no test of alpha > 0. A zero opacity composites to nothing, and the
        # branch it would save mispredicts at every edge of the transfer function
        return lambda shade, alpha: True
    return lambda shade, alpha: alpha > 0  # lighting costs more than a branch


def lit_colour(shade, r, g, b, gxv, gyv, gzv, dx, dy, dz):  # pragma: no cover - overloaded
    """A sample's straight colour lit by the shading parameters.

    Parameters
    ----------
    shade : tuple or None
        The shading parameters; ``None`` returns the colour unchanged.
    r, g, b : float (working precision)
        Straight linear colour from the LUT.
    gxv, gyv, gzv : float (working precision)
        The sample's gradient (world units).
    dx, dy, dz : float (working precision)
        Unit ray direction, world coordinates.

    Returns
    -------
    (r, g, b) : floats (working precision)
        ``c · m + s`` with ``(m, s)`` of ``volpipe.render.kernels.lighting.lighting_terms``.
    """
    raise NotImplementedError


@overload(lit_colour, inline="always")
def _lit_colour(shade, r, g, b, gxv, gyv, gzv, dx, dy, dz):
    if isinstance(shade, types.NoneType):
        return lambda shade, r, g, b, gxv, gyv, gzv, dx, dy, dz: (r, g, b)

    def impl(shade, r, g, b, gxv, gyv, gzv, dx, dy, dz):
        m, sp = lighting_terms(shade, gxv, gyv, gzv, dx, dy, dz)
        return r * m + sp, g * m + sp, b * m + sp
    return impl


@njit(cache=True, forceinline=True, error_model="numpy", fastmath=FASTMATH)
def run_one(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
            k, u, lim, T, A, cr, cg, cb, depth_u):
    """Samples k, k+1, … of a one-field composite scene until u >= lim (at least one) or
    early termination.

    Parameters
    ----------
    payload : tuple
        ``(lut, lo, inv, uselog, shade)``: the channel's LUT (n, 6) (working precision,
        columns of :mod:`.classify`), its coordinate's offset and scale (float64) and log
        flag, and the shading parameters (``volpipe.render.shading``) or ``None``.
    vol : MarchVolume
        The volume; component 0 is the field, 1–3 its gradient when shaded.
    nearest : bool
        Nearest-voxel instead of trilinear sampling.
    dx, dy, dz : float (working precision)
        Unit ray direction, world coordinates (for the lighting).
    gex, gey, gez, gdx, gdy, gdz : float (working precision)
        Grid index of the chord's entry and the ray direction in index units per world
        length (:func:`.composite.ray_frame`).
    L, j, step, et : float (working precision)
        Chord length (world units), jitter offset, step Δs (world units) and the early
        termination opacity (>= 1: off).
    k, u : int64, float (working precision)
        Index and parameter (world units) of the first sample.
    lim : float (working precision)
        Stop before the first sample at or beyond it.
    T, A, cr, cg, cb : float64
        The ray's accumulators.
    depth_u : float (working precision)
        Where the opacity first reached 1/2, or < 0.

    Returns
    -------
    (k, u, T, A, cr, cg, cb, depth_u, ns, terminated)
        The next sample's index and parameter (the terminating one's, if terminated), the
        accumulators, the samples taken and whether the opacity reached ``et``. A
        non-finite value composites nothing.
    """
    lut, lo, inv, uselog, shade_arr = payload
    shade = as_params(shade_arr)
    n = lut.shape[0]
    k0 = k
    kl = last_k(k0, lim, j, step)
    # full steps: samples kf … ke of this run (k < kl: u_k+1 <= u_kl < lim <= L; only the
    # run's last sample can be the chord's last), tested per sample without floats
    kf = first_full(j, step)
    ke = kl if u_after(kl, j, step) < L else kl - 1
    for k in range(k0, kl + 1):
        u_next = u_after(k, j, step)
        v, gxv, gyv, gzv = value_and_gradient(shade, vol, gex + u * gdx, gey + u * gdy,
                                              gez + u * gdz, nearest)
        p = lut_pos(v, lo, inv, uselog, n)
        if p >= 0:
            li, lf = lut_index(p, n, step)
            alpha = step_alpha(lut, li, lf, (k >= kf) & (k <= ke), u, u_next, L)
            if lights(shade, alpha):
                r, g, b = lit_colour(shade, lerp(lut, li, lf, L_R), lerp(lut, li, lf, L_G),
                                     lerp(lut, li, lf, L_B), gxv, gyv, gzv, dx, dy, dz)
                T, A, cr, cg, cb, depth_u, term = composite_sample(T, A, cr, cg, cb, alpha, 1.0,
                                                                   r, g, b, depth_u, u, et)
                if term:
                    return k, u, T, A, cr, cg, cb, depth_u, k - k0 + 1, True
        u = u_next
    return kl + 1, u, T, A, cr, cg, cb, depth_u, kl - k0 + 1, False
