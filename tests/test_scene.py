"""Scenes: schema defaults, overrides, hashing, and an error naming the key for every bad value."""
from __future__ import annotations

from pathlib import Path

import pytest

from volpipe import Grid
from volpipe.scene import Scene, SceneError, load_schema

ROOT = Path(__file__).resolve().parents[1]
BASE = {"fields": ["v02"], "transfer": {"v02": {"range": [0, 1]}}}


def test_defaults_filled_and_round_trip():
    s = Scene.from_dict(BASE)
    d = s.to_dict()
    assert d["render"] == {"mode": "composite", "step": 0.5, "interpolation": "trilinear",
                           "precision": "float32", "early_termination": 0.99, "jitter": False,
                           "seed": 0, "isovalue": None, "empty_space_skipping": True,
                           "macrocell": "auto", "max_samples": 1e11, "integration": "post",
                           "step_mode": "fixed",
                           "adaptive": {"max_change": 0.01, "max_step": 4}}
    assert d["image"]["width"] == 512 and d["camera"]["distance"] == 3.5
    assert d["transfer"]["v02"]["scale"] == "linear"
    assert Scene.from_dict(d) == s and Scene.from_dict(d).hash() == s.hash()
    assert s.fields == ["v02"]


def test_every_schema_key_has_description_and_default():
    def walk(node, path):
        for k, sub in node.get("properties", {}).items():
            assert "description" in sub, f"{path}{k}"
            if path + k not in ("fields", "transfer.range") and k not in ("fields", "range"):
                assert "default" in sub or k == "type", f"{path}{k} has no default"
            walk(sub, f"{path}{k}.")
        add = node.get("additionalProperties")
        if isinstance(add, dict):
            walk(add, path)
    walk(load_schema(), "")


def test_hash_stable_and_sensitive():
    a = Scene.from_dict(BASE)
    b = Scene.from_dict({"transfer": {"v02": {"range": [0, 1]}}, "fields": ["v02"]})
    assert a.hash() == b.hash() and len(a.hash()) == 16
    assert a.with_overrides({"render.step": 0.25}).hash() != a.hash()


def test_overrides_parse_yaml():
    s = Scene.from_dict(BASE).with_overrides({"render.step": "0.25", "camera.azimuth": "45",
                                              "image.background": "[1, 1, 1]",
                                              "render.jitter": "true"})
    assert s.render["step"] == 0.25 and s.camera["azimuth"] == 45
    assert s.image["background"] == [1, 1, 1] and s.render["jitter"] is True
    e = s.with_overrides({"camera.position": "[0, 0, 10]"})
    assert e.camera["position"] == [0, 0, 10] and "azimuth" not in e.camera
    with pytest.raises(SceneError, match="render.step"):
        s.with_overrides({"render.step": "-1"})


def test_example_scenes_validate():
    paths = sorted((ROOT / "configs" / "scenes").glob("*.yaml"))
    names = {p.stem for p in paths}
    assert {"water_asteroid", "temperature_mip", "pressure", "asteroid_shaded"} <= names
    g = Grid((10, 8, 6), (-2.3e6, -5e5, -1.2e6), (5.1e5, 4e5, 4.8e5))
    for p in paths:
        s = Scene.from_yaml(p)
        s.camera_for(g)
        s.transfer_functions(g)


def test_camera_for_orbit_and_explicit_agree():
    g = Grid((10, 8, 6), (0, 0, 0), (1, 1, 1))
    orb = Scene.from_dict({**BASE, "camera": {"azimuth": 30, "elevation": 10, "distance": 3}})
    c = orb.camera_for(g)
    exp = Scene.from_dict({**BASE, "camera": {"position": list(c.position),
                                              "focal_point": list(c.focal_point)}})
    assert exp.camera_for(g) == c
    dflt = Scene.from_dict({**BASE, "camera": {"position": [4.5, 3.5, 40]}})
    assert dflt.camera_for(g).focal_point == g.center


BAD = [
    ({"render": {"step": 0}}, "render.step"),
    ({"render": {"step": "fine"}}, "render.step"),
    ({"render": {"mode": "xray"}}, "render.mode"),
    ({"render": {"interpolation": "cubic"}}, "render.interpolation"),
    ({"render": {"precision": "float16"}}, "render.precision"),
    ({"render": {"early_termination": 1.5}}, "render.early_termination"),
    ({"render": {"early_termination": 0}}, "render.early_termination"),
    ({"render": {"jitter": "yes"}}, "render.jitter"),
    ({"render": {"seed": -1}}, "render.seed"),
    ({"render": {"mode": "isosurface"}}, "render.isovalue"),
    ({"render": {"steps": 1}}, "render"),
    ({"image": {"width": 0}}, "image.width"),
    ({"image": {"height": 2.5}}, "image.height"),
    ({"image": {"supersample": 9}}, "image.supersample"),
    ({"image": {"background": [0, 0]}}, "image.background"),
    ({"image": {"background": [0, 0, 2]}}, "image.background[2]"),
    ({"camera": {"projection": "fisheye"}}, "camera.projection"),
    ({"camera": {"view_angle": 0}}, "camera.view_angle"),
    ({"camera": {"view_angle": 180}}, "camera.view_angle"),
    ({"camera": {"parallel_scale": -1}}, "camera.parallel_scale"),
    ({"camera": {"distance": 0}}, "camera.distance"),
    ({"camera": {"elevation": 90}}, "camera.elevation"),
    ({"camera": {"position": [0, 0, 1], "azimuth": 10}}, "camera"),
    ({"camera": {"position": [0, 0, 1], "focal_point": [0, 0, 1]}}, "camera.position"),
    ({"camera": {"position": [0, 5, 0], "focal_point": [0, 0, 0]}}, "camera.view_up"),
    ({"camera": {"focal_point": [0, 0, 0]}}, "camera.focal_point"),
    ({"camera": {"position": [0, 1]}}, "camera.position"),
    ({"fields": []}, "fields"),
    ({"fields": ["v02", "v02"]}, "fields"),
    ({"transfer": {}}, "transfer"),
    ({"transfer": {"v03": {"range": [0, 1]}}}, "transfer.v03"),
    ({"transfer": {"v02": {}}}, "transfer.v02"),
    ({"transfer": {"v02": {"range": [1, 0]}}}, "transfer.v02.range"),
    ({"transfer": {"v02": {"range": [0, 1], "scale": "log10"}}}, "transfer.v02.range"),
    ({"transfer": {"v02": {"range": [0, 1], "scale": "ln"}}}, "transfer.v02.scale"),
    ({"transfer": {"v02": {"range": [0, 1], "colormap": "nope"}}}, "transfer.v02.colormap"),
    ({"transfer": {"v02": {"range": [0, 1], "color": [2, 0, 0]}}}, "transfer.v02.color[0]"),
    ({"transfer": {"v02": {"range": [0, 1], "opacity": [[0, 2]]}}}, "transfer.v02.opacity[0]"),
    ({"transfer": {"v02": {"range": [0, 1], "opacity": [[0.5, 0], [0.2, 1]]}}}, "transfer.v02.opacity[1]"),
    ({"transfer": {"v02": {"range": [0, 1], "primitives": [{"type": "blob"}]}}}, "transfer.v02.primitives[0].type"),
    ({"transfer": {"v02": {"range": [0, 1], "primitives": [{"type": "tent", "center": 0.5}]}}},
     "transfer.v02.primitives[0].width"),
    ({"transfer": {"v02": {"range": [0, 1], "opacity_unit": 0}}}, "transfer.v02.opacity_unit"),
    ({"transfer": {"v02": {"range": [0, 1], "weight": -1}}}, "transfer.v02.weight"),
    ({"transfer": {"v02": {"range": [0, 1], "color_field": "tev"}}}, "transfer.v02.color_field"),
    ({"transfer": {"v02": {"range": [0, 1], "opacityy": []}}}, "transfer.v02"),
    ({"colour": 1}, "colour"),
]


@pytest.mark.parametrize("patch,key", BAD, ids=[k for _, k in BAD])
def test_bad_values_name_the_key(patch, key):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for sec, val in patch.items():
        if isinstance(val, dict) and isinstance(d.get(sec), dict) and sec != "transfer":
            d[sec].update(val)
        else:
            d[sec] = val
    with pytest.raises(SceneError) as e:
        Scene.from_dict(d)
    msg = str(e.value)
    assert key in msg, msg
    assert "expected" in msg or "unknown" in msg or "missing" in msg, msg


def test_yaml_errors(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("fields: [v02\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        Scene.from_yaml(p)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(SceneError, match="mapping"):
        Scene.from_yaml(p)
    p.write_text("fields: [v02]\ntransfer: {v02: {range: [0, 1]}}\nrender: {step: -2}\n")
    with pytest.raises(SceneError, match=r"s.yaml: render.step: got -2"):
        Scene.from_yaml(p)
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        Scene.from_yaml(tmp_path / "nope.yaml")
