"""Workflow config: schema completeness, validation messages, defaults, cross-checks."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from volpipe.workflow.config import (ConfigError, fill_defaults, load_config, schema,
                                     validate_config)

ROOT = Path(__file__).resolve().parents[1]


def _base():
    return {"runs": {"yA31": {"source": "synth", "synth": {"resolution": 32, "timesteps": 2}}},
            "scenes": {"water": {"file": str(ROOT / "configs/scenes/water_asteroid.yaml")}}}


def _walk(node, path, root):
    """Yield (path, node) for every property schema (following local $refs once)."""
    if "$ref" in node:
        ref = node["$ref"][2:].split("/")
        target = root
        for p in ref:
            target = target[p]
        node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    for key, sub in node.get("properties", {}).items():
        yield f"{path}.{key}", sub, node
        yield from _walk(sub, f"{path}.{key}", root)
    add = node.get("additionalProperties")
    if isinstance(add, dict):
        yield from _walk(add, f"{path}.*", root)
    items = node.get("items")
    if isinstance(items, dict):
        yield from _walk(items, f"{path}[]", root)


def test_schema_is_draft_2020_12_and_every_key_has_description_and_default():
    s = schema()
    assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    missing = []
    for path, sub, parent in _walk(s, "", s):
        resolved = sub
        if "$ref" in sub:
            target = s
            for p in sub["$ref"][2:].split("/"):
                target = target[p]
            resolved = {**target, **sub}
        required = path.rsplit(".", 1)[-1] in parent.get("required", [])
        if "description" not in resolved:
            missing.append(f"{path}: description")
        if "default" not in resolved and not required:
            missing.append(f"{path}: default")
    assert not missing, missing


def test_defaults_are_filled():
    cfg = fill_defaults(_base())
    assert cfg["data_dir"] == "data" and cfg["reports_dir"] == "reports"
    assert cfg["animate"]["formats"] == ["mp4", "gif"]
    assert cfg["runs"]["yA31"]["synth"]["seed"] == 0
    assert cfg["runs"]["yA31"]["synth"]["resolution"] == 32  # given values kept
    assert cfg["scenes"]["water"]["orbit"]["cameras"] == 0
    assert cfg["scenes"]["water"]["keyframes"] == {"interpolation": "linear", "keys": []}
    assert cfg["convert"]["downsample"] == 1


def test_defaults_match_snakemakes_validate():
    """snakemake.utils.validate (which the Snakefile also calls) fills the same defaults."""
    from snakemake.utils import validate
    from volpipe.workflow.config import SCHEMA_PATH
    mine = fill_defaults(_base())
    theirs = copy.deepcopy(_base())
    validate(theirs, str(SCHEMA_PATH))
    theirs.setdefault("name", None)
    mine.setdefault("name", None)
    assert theirs == mine


def test_unknown_key_names_path_value_and_allowed():
    cfg = _base()
    cfg["scenes"]["water"]["rnages"] = {}
    with pytest.raises(ConfigError) as e:
        validate_config(cfg)
    msg = str(e.value)
    assert "scenes.water" in msg and "'rnages'" in msg and "ranges" in msg and "keyframes" in msg


def test_unknown_top_level_key():
    cfg = _base()
    cfg["scene"] = {}
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['scene'\].*allowed keys are .*'scenes'"):
        validate_config(cfg)


def test_wrong_type_names_path_value_and_expected_type():
    cfg = _base()
    cfg["animate"] = {"fps": "fast"}
    with pytest.raises(ConfigError) as e:
        validate_config(cfg)
    msg = str(e.value)
    assert "animate.fps" in msg and "'fast'" in msg and "string" in msg and "number" in msg


def test_bad_enum_value_lists_allowed():
    cfg = _base()
    cfg["scenes"]["water"]["ranges"] = {"v02": {"mode": "globl"}}
    with pytest.raises(ConfigError) as e:
        validate_config(cfg)
    msg = str(e.value)
    assert "scenes.water.ranges.v02.mode" in msg and "'globl'" in msg
    assert "['fixed', 'global', 'timestep']" in msg


def test_out_of_range_value_names_bound():
    cfg = _base()
    cfg["runs"]["yA31"]["synth"]["resolution"] = 4
    with pytest.raises(ConfigError, match=r"runs\.yA31\.synth\.resolution.*4.*>= 8"):
        validate_config(cfg)


def test_bad_format_choice_in_list():
    cfg = _base()
    cfg["animate"] = {"formats": ["mp4", "avi"]}
    with pytest.raises(ConfigError, match=r"animate\.formats\[1\].*'avi'.*\['mp4', 'gif'\]"):
        validate_config(cfg)


def test_missing_required_key():
    cfg = _base()
    del cfg["scenes"]["water"]["file"]
    with pytest.raises(ConfigError, match=r"scenes\.water: missing required key\(s\) \['file'\]"):
        validate_config(cfg)


def test_source_file_prefix(tmp_path):
    p = tmp_path / "c.yaml"
    cfg = _base()
    cfg["stats"] = {"bins": 3}
    p.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match=rf"{p}.*stats\.bins.*3.*>= 16"):
        load_config(p)


def test_name_defaults_to_file_stem(tmp_path):
    p = tmp_path / "mystudy.yaml"
    p.write_text(yaml.safe_dump(_base()))
    assert load_config(p)["name"] == "mystudy"


def test_cross_checks():
    cfg = _base()
    cfg["scenes"]["water"]["runs"] = ["yZ99"]
    with pytest.raises(ConfigError, match=r"scenes\.water\.runs.*'yZ99'.*\['yA31'\]"):
        load_config(cfg)
    cfg = _base()
    cfg["scenes"]["water"]["ranges"] = {"v02": {"mode": "fixed"}}
    with pytest.raises(ConfigError, match=r"ranges\.v02\.range.*mode 'fixed' needs"):
        load_config(cfg)
    cfg["scenes"]["water"]["ranges"] = {"v02": {"mode": "fixed", "range": [1, 0]}}
    with pytest.raises(ConfigError, match=r"\[1, 0\].*lo < hi"):
        load_config(cfg)
    cfg["scenes"]["water"]["ranges"] = {"tev": {"mode": "global"}}
    with pytest.raises(ConfigError, match=r"ranges\.tev.*not used by the scene.*v02"):
        load_config(cfg)
    cfg = _base()
    cfg["scenes"]["water"]["file"] = "nope.yaml"
    with pytest.raises(ConfigError, match=r"nope\.yaml.*not found"):
        load_config(cfg)
    cfg = _base()
    cfg["runs"]["yA31"] = {"source": "files"}
    with pytest.raises(ConfigError, match=r"runs\.yA31\.dir.*missing"):
        load_config(cfg)


def test_bad_scene_override_is_caught_before_any_job():
    cfg = _base()
    cfg["scenes"]["water"]["set"] = {"render.mode": "xray"}
    with pytest.raises(ConfigError, match=r"water_asteroid\.yaml.*render\.mode.*xray"):
        load_config(cfg)


def test_bad_keyframe_value_is_caught():
    cfg = _base()
    cfg["scenes"]["water"]["keyframes"] = {"keys": [{"timestep": 5, "set": {"render.step": -1}}]}
    with pytest.raises(ConfigError, match=r"keyframe 5.*render\.step"):
        load_config(cfg)
    cfg["scenes"]["water"]["keyframes"] = {"keys": [{"timestep": 5, "set": {"render.step": 1}},
                                                    {"timestep": 5, "set": {"render.step": 2}}]}
    with pytest.raises(ConfigError, match=r"keyframes\.keys.*repeat"):
        load_config(cfg)


def test_orbit_needs_an_orbit_camera(tmp_path):
    scene = yaml.safe_load((ROOT / "configs/scenes/temperature_mip.yaml").read_text())
    scene["camera"] = {"position": [0, 0, 1e7]}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scene))
    cfg = _base()
    cfg["scenes"]["water"] = {"file": str(tmp_path / "s.yaml"), "orbit": {"cameras": 4}}
    with pytest.raises(ConfigError, match=r"scenes\.water\.orbit.*explicit.*orbit form"):
        load_config(cfg)


@pytest.mark.parametrize("name", ["default", "tiny"])
def test_shipped_configs_are_valid(name, monkeypatch):
    monkeypatch.chdir(ROOT)
    cfg = load_config(ROOT / "configs" / f"{name}.yaml")
    assert cfg["name"] == name


def test_contest_config_is_valid_against_the_schema():
    validate_config(yaml.safe_load((ROOT / "configs/contest.yaml").read_text()))
