"""Local illumination of volume samples: Phong and Blinn–Phong.

The model (one white light of intensity 1, no attenuation) for a sample of straight
(not premultiplied) linear colour ``c`` and opacity ``α``::

    n = ∇f / |∇f|                    (two-sided: flipped so that n·v ≥ 0)
    v = −d                           (d: unit ray direction; v points to the eye)
    l = −d  (headlight)  or  l = −L / |L|  (directional light travelling along L)
    diffuse  = max(0, n·l)
    phong    : r = 2(n·l)n − l,   spec = max(0, r·v)^p
    blinn    : h = (l + v)/|l + v|, spec = max(0, n·h)^p
    spec = 0 where n·l ≤ 0        (no highlight from a light behind the surface)

    c_out = c·(ka + kd·diffuse) + ks·spec          (straight colour; white specular)

Premultiplied form (what the renderer composites): ``α·c_out = (α·c)·(ka + kd·diffuse)
+ α·ks·spec`` — the specular term **is multiplied by α**. A sample reflects in
proportion to its opacity; adding ``ks·spec`` unweighted would make the image depend
on the step size (α per step shrinks with Δs, the number of steps grows) and would
light up nearly transparent noise.

Zero gradient: where ``|∇f| ≤ min_gradient`` (default 0, i.e. exactly zero) the
normal is undefined and the sample keeps its unshaded emission ``c_out = c``
(no ambient darkening), never NaN. Results are not clamped (linear HDR; with the
defaults ``ka + kd + ks = 1``, so ``c ≤ 1`` stays ≤ 1).

One-sided mode (``two_sided=False``) uses the outward normal ``n = −∇f/|∇f|``
(pointing from high to low values, out of a dense object) without flipping.

Kernels take the shading parameters as one float64 array (see :data:`N_PARAMS` and
the ``P_*`` indices) built by :meth:`Shading.to_array`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Mapping

import numpy as np
from numba import njit

from ._numba_cache import install as _install_cache

_install_cache()  # cached kernels keyed by all renderer sources (see _numba_cache)

from .kernels.sampling import ft

__all__ = ["Shading", "MODELS", "lighting_terms", "shade_straight", "shade_premultiplied",
           "N_PARAMS", "MODEL_NONE", "MODEL_PHONG", "MODEL_BLINN_PHONG"]

MODEL_NONE, MODEL_PHONG, MODEL_BLINN_PHONG = 0, 1, 2
MODELS = {"none": MODEL_NONE, "phong": MODEL_PHONG, "blinn-phong": MODEL_BLINN_PHONG}
LIGHT_HEADLIGHT, LIGHT_DIRECTIONAL = 0, 1

# Layout of the float64 parameter array the kernels take.
P_MODEL, P_KA, P_KD, P_KS, P_SHININESS, P_LIGHT, P_LX, P_LY, P_LZ, P_TWO_SIDED, P_MIN_GRAD = range(11)
N_PARAMS = 11


@njit(cache=True, inline="always")
def _pow(base, p):
    """``base ** p`` for base > 0: exact repeated squaring when p is an integer up to 256
    (the usual shininess; a libm pow costs more than the whole sample), else pow."""
    ip = int(p) if p <= 256.0 else -1
    if ip == p:
        r = ft(1.0, base)
        b = base
        while ip > 0:
            if ip & 1:
                r *= b
            b *= b
            ip >>= 1
        return r
    return base ** p


@njit(cache=True, inline="always", error_model="numpy")
def lighting_terms(params, gx, gy, gz, dx, dy, dz):
    """Multiplier and specular term of one sample, in the float type of ``gx``.

    Parameters
    ----------
    params : float array (N_PARAMS,)
        From :meth:`Shading.to_array` (in the working precision inside the renderer).
    gx, gy, gz : float
        The (trilinearly sampled) gradient at the sample, world units, x/y/z order.
    dx, dy, dz : float
        Unit ray direction (eye → sample) in world coordinates.

    Returns
    -------
    (m, s) : floats of gx's type
        Straight colour out is ``c·m + s``; premultiplied is ``(α·c)·m + α·s``.
        ``(1, 0)`` for model none or ``|∇f| ≤ min_gradient``. The squared gradient
        norm is float64 in both precisions (it overflows float32 for |∇f| > 1.8e19).
    """
    one = ft(1.0, gx)
    zero = ft(0.0, gx)
    model = int(params[P_MODEL])
    if model == MODEL_NONE:
        return one, zero
    g2 = np.float64(gx) * np.float64(gx) + np.float64(gy) * np.float64(gy) \
        + np.float64(gz) * np.float64(gz)
    gmin = np.float64(params[P_MIN_GRAD])
    if not (g2 > gmin * gmin) or not (g2 > 0.0):  # also catches NaN gradients
        return one, zero
    g = math.sqrt(g2)
    nx = ft(np.float64(gx) / g, gx)
    ny = ft(np.float64(gy) / g, gx)
    nz = ft(np.float64(gz) / g, gx)
    vx = -ft(dx, gx)
    vy = -ft(dy, gx)
    vz = -ft(dz, gx)
    if params[P_LIGHT] == LIGHT_HEADLIGHT:
        lx, ly, lz = vx, vy, vz
    else:
        lx = -ft(params[P_LX], gx)
        ly = -ft(params[P_LY], gx)
        lz = -ft(params[P_LZ], gx)
    ndv = nx * vx + ny * vy + nz * vz
    if params[P_TWO_SIDED] != 0.0:
        if ndv < 0.0:
            nx, ny, nz, ndv = -nx, -ny, -nz, -ndv
    else:
        nx, ny, nz, ndv = -nx, -ny, -nz, -ndv
    ndl = nx * lx + ny * ly + nz * lz
    ka = ft(params[P_KA], gx)
    kd = ft(params[P_KD], gx)
    ks = ft(params[P_KS], gx)
    if ndl <= 0.0:
        return ka, zero
    if ks == 0.0:
        return ka + kd * ndl, zero
    if model == MODEL_PHONG:
        # r = 2(n·l)n − l; r·v = 2(n·l)(n·v) − l·v
        base = ft(2.0, gx) * ndl * ndv - (lx * vx + ly * vy + lz * vz)
    else:
        hx = lx + vx
        hy = ly + vy
        hz = lz + vz
        h2 = hx * hx + hy * hy + hz * hz
        if h2 > 0.0:
            base = (nx * hx + ny * hy + nz * hz) / math.sqrt(h2)
        else:  # light straight against the view: no half vector, no highlight
            base = zero
    spec = _pow(base, ft(params[P_SHININESS], gx)) if base > 0.0 else zero
    return ka + kd * ndl, ks * spec


@njit(cache=True, inline="always")
def shade_straight(params, r, g, b, gx, gy, gz, dx, dy, dz):
    """Shaded straight colour ``c·m + s`` of a sample (see :func:`lighting_terms`).

    A device function in the working precision (the float type of ``gx``).

    Parameters
    ----------
    params : float array (N_PARAMS,)
        From :meth:`Shading.to_array`.
    r, g, b : float
        Straight (not premultiplied) linear colour of the sample.
    gx, gy, gz : float
        Gradient at the sample (value units per world unit, x/y/z order).
    dx, dy, dz : float
        Unit ray direction (eye → sample), world coordinates.

    Returns
    -------
    tuple of float (r, g, b)
        The shaded straight colour, unclamped.
    """
    m, s = lighting_terms(params, gx, gy, gz, dx, dy, dz)
    return r * m + s, g * m + s, b * m + s


@njit(cache=True, inline="always")
def shade_premultiplied(params, pr, pg, pb, a, gx, gy, gz, dx, dy, dz):
    """Shaded premultiplied colour ``(α·c)·m + α·s`` of a sample of opacity ``a``.

    Parameters
    ----------
    params : float array (N_PARAMS,)
        As :func:`shade_straight`.
    pr, pg, pb : float
        Premultiplied linear colour ``α·c`` of the sample (working precision).
    a : float
        Its opacity ``α`` (weights the specular term).
    gx, gy, gz, dx, dy, dz : float
        Gradient and unit ray direction, as :func:`shade_straight`.

    Returns
    -------
    tuple of float (r, g, b)
        The shaded premultiplied colour, unclamped, in the float type of ``gx``.
    """
    m, s = lighting_terms(params, gx, gy, gz, dx, dy, dz)
    sa = s * a
    return pr * m + sa, pg * m + sa, pb * m + sa


def _number(cfg, key, path, default, *, lo=0.0, lo_open=False):
    val = cfg.get(key, default)
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) \
            or val < lo or (lo_open and val == lo):
        cond = f"> {lo}" if lo_open else f">= {lo}"
        raise ValueError(f"{path}.{key}: expected a finite number {cond}, got {val!r}")
    return float(val)


@dataclass(frozen=True)
class Shading:
    """Illumination settings of a render (defaults: the course assignment's).

    Parameters
    ----------
    model : {"phong", "blinn-phong", "none"}
    ambient, diffuse, specular : float
        ``ka``, ``kd``, ``ks`` (≥ 0).
    shininess : float
        Specular exponent ``p`` (> 0).
    light : "headlight" or (x, y, z)
        Light at the camera (``l = v``), or a directional light travelling along
        the given world vector (like sun rays; ``headlight`` equals a directional
        light along the ray direction).
    two_sided : bool
        Flip the normal toward the viewer (default) or use ``−∇f/|∇f|`` as is.
    min_gradient : float
        ``|∇f|`` (value units per world unit) at or below which a sample is left
        unshaded. Default 0: only an exactly zero gradient.
    """

    model: Literal["phong", "blinn-phong", "none"] = "phong"
    ambient: float = 0.1
    diffuse: float = 0.7
    specular: float = 0.2
    shininess: float = 10.0
    light: object = "headlight"
    two_sided: bool = True
    min_gradient: float = 0.0

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"shading.model: expected one of {sorted(MODELS)}, got {self.model!r}")
        cfg = {"ambient": self.ambient, "diffuse": self.diffuse, "specular": self.specular,
               "shininess": self.shininess, "min_gradient": self.min_gradient}
        for key in ("ambient", "diffuse", "specular", "min_gradient"):
            object.__setattr__(self, key, _number(cfg, key, "shading", None))
        object.__setattr__(self, "shininess", _number(cfg, "shininess", "shading", None, lo_open=True))
        if not isinstance(self.two_sided, bool):
            raise ValueError(f"shading.two_sided: expected true or false, got {self.two_sided!r}")
        if isinstance(self.light, str):
            if self.light != "headlight":
                raise ValueError(f"shading.light: expected 'headlight' or {{direction: [x, y, z]}}, "
                                 f"got {self.light!r}")
        else:
            d = np.asarray(self.light, dtype=float).ravel() if _is_vector(self.light) else None
            if d is None or d.size != 3 or not np.all(np.isfinite(d)) or not np.linalg.norm(d) > 0:
                raise ValueError(f"shading.light.direction: expected three finite numbers, not all "
                                 f"zero, got {self.light!r}")
            object.__setattr__(self, "light", tuple(float(x) for x in d))

    @property
    def enabled(self) -> bool:
        """Whether shading needs gradients at all."""
        return self.model != "none"

    def to_array(self) -> np.ndarray:
        """The parameter array the kernels take.

        Returns
        -------
        float64 array (N_PARAMS,)
            Indexed by the ``P_*`` constants: model code, ka, kd, ks, shininess, light
            kind, the unit light direction (x, y, z; directional light only), two-sided
            flag (1 or 0), min_gradient.
        """
        p = np.zeros(N_PARAMS, dtype=np.float64)
        p[P_MODEL] = MODELS[self.model]
        p[P_KA], p[P_KD], p[P_KS], p[P_SHININESS] = self.ambient, self.diffuse, self.specular, self.shininess
        if self.light == "headlight":
            p[P_LIGHT] = LIGHT_HEADLIGHT
        else:
            d = np.asarray(self.light, dtype=np.float64)
            p[P_LIGHT] = LIGHT_DIRECTIONAL
            p[P_LX:P_LZ + 1] = d / np.linalg.norm(d)
        p[P_TWO_SIDED] = 1.0 if self.two_sided else 0.0
        p[P_MIN_GRAD] = self.min_gradient
        return p

    @classmethod
    def from_config(cls, cfg, *, path: str = "shading") -> "Shading":
        """Build from a scene's ``shading`` mapping.

        Parameters
        ----------
        cfg : mapping, str or None
            Keys ``model``, ``ambient``, ``diffuse``, ``specular``, ``shininess``,
            ``light`` (``headlight`` or ``{direction: [x, y, z]}``), ``two_sided``,
            ``min_gradient``, each defaulting as the class's parameters. A string is
            the model name alone; ``None`` is model none.
        path : str
            Key path named in errors.

        Returns
        -------
        Shading

        Raises
        ------
        ValueError
            For an unknown key, model or light, or a value outside its range, naming
            the key path and the value.
        """
        if cfg is None:
            return cls(model="none")
        if isinstance(cfg, str):  # shorthand: `shading: phong`
            cfg = {"model": cfg}
        if not isinstance(cfg, Mapping):
            raise ValueError(f"{path}: expected a mapping or a model name, got {cfg!r}")
        allowed = {"model", "ambient", "diffuse", "specular", "shininess", "light", "two_sided",
                   "min_gradient"}
        extra = sorted(set(cfg) - allowed)
        if extra:
            raise ValueError(f"{path}: unknown key(s) {extra}; allowed: {sorted(allowed)}")
        model = cfg.get("model", "phong")
        if model not in MODELS:
            raise ValueError(f"{path}.model: expected one of {sorted(MODELS)}, got {model!r}")
        light = cfg.get("light", "headlight")
        if isinstance(light, Mapping):
            if set(light) != {"direction"}:
                raise ValueError(f"{path}.light: expected 'headlight' or {{direction: [x, y, z]}}, "
                                 f"got {light!r}")
            d = light["direction"]
            if not _is_vector(d) or len(d) != 3:
                raise ValueError(f"{path}.light.direction: expected three finite numbers, not all "
                                 f"zero, got {d!r}")
            light = tuple(d)
        elif light != "headlight":
            raise ValueError(f"{path}.light: expected 'headlight' or {{direction: [x, y, z]}}, "
                             f"got {light!r}")
        kw = {"model": model, "light": light}
        for key, default in (("ambient", 0.1), ("diffuse", 0.7), ("specular", 0.2),
                             ("min_gradient", 0.0)):
            kw[key] = _number(cfg, key, path, default)
        kw["shininess"] = _number(cfg, "shininess", path, 10.0, lo_open=True)
        two = cfg.get("two_sided", True)
        if not isinstance(two, bool):
            raise ValueError(f"{path}.two_sided: expected true or false, got {two!r}")
        kw["two_sided"] = two
        return cls(**kw)


def _is_vector(x) -> bool:
    if isinstance(x, (str, bytes, Mapping)):
        return False
    try:
        vals = list(x)
    except TypeError:
        return False
    return all(isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
               for v in vals)
