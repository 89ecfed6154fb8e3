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
the ``P_*`` indices) built by :meth:`Shading.to_array`. The device functions that apply
the model (``lighting_terms``, ``shade_straight``, ``shade_premultiplied``) are in
:mod:`volpipe.render.kernels.lighting`; they stay importable from here, loaded on first
use, so this module (and validating a scene) imports no Numba.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Mapping

import numpy as np

__all__ = ["Shading", "MODELS", "lighting_terms", "shade_straight", "shade_premultiplied",
           "N_PARAMS", "MODEL_NONE", "MODEL_PHONG", "MODEL_BLINN_PHONG"]

MODEL_NONE, MODEL_PHONG, MODEL_BLINN_PHONG = 0, 1, 2
MODELS = {"none": MODEL_NONE, "phong": MODEL_PHONG, "blinn-phong": MODEL_BLINN_PHONG}
LIGHT_HEADLIGHT, LIGHT_DIRECTIONAL = 0, 1
_KERNEL_NAMES = ("lighting_terms", "shade_straight", "shade_premultiplied")


def __getattr__(name):
    # The device functions, from their kernel module on first use (imports Numba).
    if name in _KERNEL_NAMES:
        from .kernels import lighting
        return getattr(lighting, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

# Layout of the float64 parameter array the kernels take.
P_MODEL, P_KA, P_KD, P_KS, P_SHININESS, P_LIGHT, P_LX, P_LY, P_LZ, P_TWO_SIDED, P_MIN_GRAD = range(11)
N_PARAMS = 11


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
