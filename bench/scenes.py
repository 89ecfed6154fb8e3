"""The scenes that ``bench/bench_render.py`` times, as :class:`volpipe.Scene` objects.

Two suites:

``classes`` (issue 13's scene classes; not tuned for skipping)
    One synthetic timestep, step 0.5 voxel, ``opacity_unit`` one voxel of the smallest
    spacing (the schema default), no jitter, trilinear, camera on the orbit at azimuth 30,
    elevation 25, **3.2** bounding-sphere radii from the centre (a fixed, stated camera, not
    one chosen for the bench). Keys:

    * ``dense``   v02 water, opacity ramp from 0 at v02 = 0 through 0.002 at 0.005 to 0.01
      at 1: every voxel holding any water (the ocean slab and the spray, about a quarter of
      the box) is visible, and a ray crossing the whole ocean keeps ~30 % transmittance;
    * ``noskip``  ``dense`` with empty-space skipping off (volpipe only: raw trilinear
      throughput);
    * ``sparse``  v03 asteroid material, opacity 0 below 0.05 (≈ 0.6 % of the voxels are
      visible at 128³);
    * ``mip``     maximum-intensity projection of tev over 0.02–0.7 eV;
    * ``shaded``  ``dense`` with Phong shading (ambient 0.1, diffuse 0.7, specular 0.2,
      shininess 10, headlight);
    * ``multi``   v02 (``dense``'s TF), v03 (``sparse``'s) and tev (opacity 0 below
      0.05 eV, ramp to 0.3 at 0.7) mixed per sample, unshaded. VTK draws them as three
      separate vtkVolumes (composited one over the other: the same work, not the same image).

``legacy`` (the suite of the README's first speed tables, kept so they can be rerun)
    Camera azimuth 30 / elevation 25 / distance 2.8; ``composite`` (v02 water TF from 0.1,
    skipping on), ``noskip`` (the same, skipping off), ``mip`` (tev), ``shaded``
    (``configs/scenes/asteroid_shaded.yaml``: three fields, Levoy surface on v02, Phong,
    jitter off), ``unshaded`` (the same, ``shading.model: none``).
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["SUITES", "VOLPIPE_ONLY", "GOALS", "CAMERA", "suite_scenes"]

SUITES = {
    "classes": ("dense", "noskip", "sparse", "mip", "shaded", "multi"),
    "legacy": ("composite", "noskip", "mip", "shaded", "unshaded"),
}
#: keys rendered by volpipe alone (VTK's casters have no switch for their own skipping)
VOLPIPE_ONLY = {"noskip"}
#: issue 13's goals per class key: volpipe ms / fixed_point ms at most this
GOALS = {"dense": 0.5, "sparse": 0.5, "mip": 0.5, "shaded": 0.7, "multi": 0.7}
#: issue 13's goal for ``noskip``: trilinear samples per second, skipping off, 2 cores
NOSKIP_GOAL = 2.5e8
#: the orbit camera of the ``classes`` suite (radii of the bounding sphere)
CAMERA = {"azimuth": 30.0, "elevation": 25.0, "distance": 3.2}

_DENSE_V02 = {"range": [0.0, 1.0], "colormap": "volpipe:water",
              "opacity": [[0.0, 0.0], [0.005, 0.002], [1.0, 0.01]]}
_SPARSE_V03 = {"range": [0.0, 1.0], "colormap": "volpipe:asteroid",
               "opacity": [[0.0, 0.0], [0.05, 0.0], [0.3, 0.4], [1.0, 0.8]]}
_MIP_TEV = {"range": [0.02, 0.7], "colormap": "volpipe:heat", "opacity": [[0.02, 1.0], [0.7, 1.0]]}
_MULTI_TEV = {"range": [0.02, 0.7], "colormap": "volpipe:heat",
              "opacity": [[0.0, 0.0], [0.05, 0.0], [0.7, 0.3]]}
_PHONG = {"model": "phong", "ambient": 0.1, "diffuse": 0.7, "specular": 0.2, "shininess": 10,
          "light": "headlight"}


def _classes(key: str, image: dict, precision: str):
    from volpipe import Scene
    render = {"mode": "composite", "step": 0.5, "precision": precision, "jitter": False,
              "interpolation": "trilinear", "empty_space_skipping": key != "noskip"}
    d = {"image": image, "camera": dict(CAMERA), "render": render}
    if key in ("dense", "noskip", "shaded"):
        d.update(fields=["v02"], transfer={"v02": _DENSE_V02})
        if key == "shaded":
            d["shading"] = dict(_PHONG)
    elif key == "sparse":
        d.update(fields=["v03"], transfer={"v03": _SPARSE_V03})
    elif key == "mip":
        render["mode"] = "mip"
        d.update(fields=["tev"], transfer={"tev": _MIP_TEV})
    elif key == "multi":
        d.update(fields=["v02", "v03", "tev"],
                 transfer={"v02": _DENSE_V02, "v03": _SPARSE_V03, "tev": _MULTI_TEV})
    return Scene.from_dict(d, source=f"bench classes.{key}")


def _legacy(key: str, image: dict, precision: str):
    from volpipe import Scene
    camera = {"azimuth": 30, "elevation": 25, "distance": 2.8}
    water = {"v02": {"range": [0.0, 1.0], "colormap": "viridis",
                     "opacity": [[0.0, 0.0], [0.1, 0.0], [0.5, 0.02], [1.0, 0.05]]}}
    if key in ("composite", "noskip"):
        return Scene.from_dict({"image": image, "camera": camera, "fields": ["v02"],
                                "transfer": water,
                                "render": {"mode": "composite", "step": 0.5, "precision": precision,
                                           "empty_space_skipping": key == "composite"}})
    if key == "mip":
        return Scene.from_dict({"image": image, "camera": camera, "fields": ["tev"],
                                "render": {"mode": "mip", "step": 0.5, "precision": precision},
                                "transfer": {"tev": dict(_MIP_TEV, colormap="inferno")}})
    path = Path(__file__).resolve().parents[1] / "configs" / "scenes" / "asteroid_shaded.yaml"
    ov = {"render.jitter": False, "render.precision": precision,
          "image.width": image["width"], "image.height": image["height"]}
    if key == "unshaded":
        ov["shading.model"] = "none"
    return Scene.from_yaml(path).with_overrides(ov)


def suite_scenes(suite: str, keys=None, *, size: int = 512, precision: str = "float32") -> dict:
    """``{key: Scene}`` of one suite at ``size × size`` pixels.

    Parameters
    ----------
    suite : {"classes", "legacy"}
    keys : sequence of str, optional
        A subset of ``SUITES[suite]`` (default: all, in the suite's order).
    size : int
        Image width and height in pixels.
    precision : {"float32", "float64"}

    Raises
    ------
    ValueError
        An unknown suite or key (the message lists the allowed ones).
    """
    if suite not in SUITES:
        raise ValueError(f"--suite: got {suite!r}, expected one of {list(SUITES)}")
    keys = SUITES[suite] if keys is None else tuple(keys)
    bad = [k for k in keys if k not in SUITES[suite]]
    if bad:
        raise ValueError(f"--scenes: got {bad} for suite {suite!r}, expected some of "
                         f"{list(SUITES[suite])}")
    image = {"width": int(size), "height": int(size)}
    make = _classes if suite == "classes" else _legacy
    return {k: make(k, image, precision) for k in keys}
