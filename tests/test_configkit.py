"""The config toolkit (volpipe.configkit): one dotted-path setter for scenes (--set),
workflow overrides and keyframes; one error style; one default filler.

The first block pins what the two setters did before they were merged (scene
``with_overrides`` and ``workflow.keyframes.set_path``); the tests marked CHANGED say
where the merged setter deliberately differs from one of them.
"""
from __future__ import annotations

import pytest

from volpipe import configkit
from volpipe.scene import Scene, SceneError
from volpipe.workflow.keyframes import KeyframeError, apply_overrides, scene_at, set_path

BASE = {"fields": ["f"], "transfer": {"f": {"range": [0, 1], "opacity": [[0, 0], [1, 1]]}}}


# -- scene --set: the camera form switch ------------------------------------------------------
def test_scene_set_position_switches_an_orbit_to_the_explicit_form():
    s = Scene.from_dict({**BASE, "camera": {"azimuth": 30, "elevation": 10}})
    e = s.with_overrides({"camera.position": [0, 0, 10]})
    assert e.camera["position"] == [0, 0, 10]
    assert not {"azimuth", "elevation", "distance"} & set(e.camera)


def test_scene_set_orbit_key_switches_an_explicit_camera_to_an_orbit():
    s = Scene.from_dict({**BASE, "camera": {"position": [0, 0, 10], "focal_point": [0, 0, 0]}})
    o = s.with_overrides({"camera.azimuth": 45})
    assert o.camera["azimuth"] == 45 and o.camera.get("position") is None
    assert o.camera.get("focal_point") is None and o.camera["distance"] == 3.5  # default back


def test_scene_set_other_keys_keep_the_camera_form():
    s = Scene.from_dict({**BASE, "camera": {"position": [0, 0, 10]}})
    assert s.with_overrides({"camera.view_angle": 20}).camera["position"] == [0, 0, 10]


def test_scene_set_bad_paths_name_the_key():
    s = Scene.from_dict(BASE)
    with pytest.raises(SceneError, match=r"render\.\.step"):
        s.with_overrides({"render..step": 1})
    with pytest.raises(SceneError, match=r"render\.step\.x"):
        s.with_overrides({"render.step.x": 1})


# -- workflow keyframes / overrides: list indices -------------------------------------------
def test_keyframe_set_path_list_index_and_negative_index():
    tree = {"transfer": {"f": {"opacity": [[0, 0], [1, 1]]}}}
    set_path(tree, "transfer.f.opacity.1.1", 0.5)
    set_path(tree, "transfer.f.opacity.-2.1", 0.25)
    assert tree["transfer"]["f"]["opacity"] == [[0, 0.25], [1, 0.5]]


def test_keyframe_set_path_copies_the_value():
    v = [1, 2, 3]
    tree = {}
    set_path(tree, "image.background", v)
    v.append(4)
    assert tree == {"image": {"background": [1, 2, 3]}}


def test_keyframe_set_path_replaces_none_by_a_mapping():
    tree = {"camera": None}
    set_path(tree, "camera.view_angle", 20)
    assert tree == {"camera": {"view_angle": 20}}


# -- CHANGED: one setter for both ------------------------------------------------------------
def test_changed_scene_set_reaches_list_items():
    """CHANGED: ``--set transfer.f.opacity.1.1=0.5`` used to fail ('holds [...], not a
    mapping'); the merged setter indexes lists as the keyframes always did."""
    s = Scene.from_dict(BASE).with_overrides({"transfer.f.opacity.1.1": "0.5"})
    assert s.transfer["f"]["opacity"] == [[0, 0], [1, 0.5]]
    with pytest.raises(SceneError, match=r"index 5 out of range"):
        Scene.from_dict(BASE).with_overrides({"transfer.f.opacity.5.1": 0.5})


def test_changed_workflow_overrides_switch_the_camera_form():
    """CHANGED: a workflow ``set: {camera.position: ...}`` (or a keyframed camera.position)
    on an orbit scene kept the orbit keys, so the scene failed validation ('either the
    explicit form or an orbit'); it now switches forms exactly as ``--set`` does."""
    scene = {**BASE, "camera": {"azimuth": 30, "elevation": 10}}
    out = apply_overrides(scene, {"camera.position": [0, 0, 10]})
    assert out["camera"] == {"position": [0, 0, 10]}
    Scene.from_dict(out)  # valid now
    back = apply_overrides(out, {"camera.azimuth": 5})
    assert back["camera"] == {"azimuth": 5}
    kf = {"keys": [{"timestep": 0, "set": {"camera.position": [0, 0, 10]}},
                   {"timestep": 10, "set": {"camera.position": [0, 0, 20]}}]}
    assert scene_at(scene, 5, keyframes=kf)["camera"] == {"position": [0, 0, 15.0]}


def test_keyframe_errors_are_still_keyframe_errors():
    with pytest.raises(KeyframeError, match="index 5 out of range"):
        set_path({"a": [1]}, "a.5", 1)


# -- one gradient rule for the renderer and the workflow ---------------------------------------
@pytest.mark.parametrize("mode, shading, levoy, want", [
    ("composite", "none", False, []),
    ("composite", "none", True, ["g"]),
    ("composite", "phong", False, ["f", "g"]),
    ("isosurface", "phong", False, ["f"]),
    ("isosurface", "none", True, []),
    ("mip", "phong", True, []),        # CHANGED for the workflow: it cached these, unread
    ("minip", "phong", False, []),
    ("average", "phong", True, []),
])
def test_gradient_fields_one_rule(tmp_path, mode, shading, levoy, want):
    import yaml

    from volpipe.render import api
    from volpipe.scene import gradient_fields
    from volpipe.workflow import plan
    tr = {"f": {"range": [0, 1]}, "g": {"range": [0, 1]}}
    if levoy:
        tr["g"]["levoy"] = [{"value": 0.5, "radius": 1}]
    d = {"fields": ["f", "g"], "transfer": tr, "shading": {"model": shading},
         "render": {"mode": mode, "isovalue": 0.5}}
    assert gradient_fields(d) == want
    assert api.gradient_fields(Scene.from_dict(d)) == want
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(d))
    cfg = {"scenes": {"s": {"file": str(tmp_path / "s.yaml")}}}
    assert plan.gradient_fields(cfg, "s") == want


def test_one_of_names_the_alternative_of_the_values_type():
    # An alternative whose type is wrong says nothing about the value: a string is told
    # what the string form wants; a value of neither type is told both forms.
    sch = {"properties": {"m": {"oneOf": [
        {"description": "an integer edge from 1 to 256", "type": "integer", "minimum": 1,
         "maximum": 256},
        {"description": "'auto'", "type": "string", "const": "auto"}]}}}
    for value, want in (("x", "m: got 'x', expected 'auto'"),
                        (0, "m: got 0, expected a number >= 1 and <= 256"),
                        (3.5, "m: got 3.5, expected one of the forms "
                              "['an integer edge from 1 to 256', \"'auto'\"]"),
                        (True, "m: got True, expected one of the forms")):
        with pytest.raises(ValueError) as exc:
            configkit.validate({"m": value}, sch)
        assert str(exc.value).startswith(want), (value, str(exc.value))
    configkit.validate({"m": "auto"}, sch)
    configkit.validate({"m": 8}, sch)
