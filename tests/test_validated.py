"""The validation memo (volpipe/validated.py): a tree that passed its schema is not validated
again; anything else is, every time."""
from __future__ import annotations

import os
from pathlib import Path

import jsonschema
import pytest

from volpipe import configkit, validated

ROOT = Path(__file__).resolve().parents[1]
from volpipe.errors import SceneError
from volpipe.scene import Scene

SCHEMA = {"type": "object", "properties": {"step": {"type": "number", "minimum": 0},
                                           "names": {"type": "array"}},
          "additionalProperties": False}


@pytest.fixture
def memo(tmp_path, monkeypatch):
    monkeypatch.setenv(validated.ENV_DIR, str(tmp_path / "cache"))
    return tmp_path / "cache" / "validated"


@pytest.fixture
def calls(monkeypatch):
    """How many times jsonschema validated a tree."""
    n = []
    real = jsonschema.Draft202012Validator

    def counting(schema):
        n.append(1)
        return real(schema)
    monkeypatch.setattr(jsonschema, "Draft202012Validator", counting)
    return n


def test_a_passed_tree_is_validated_once(memo, calls):
    tree = {"step": 0.5, "names": ["a"]}
    configkit.validate(tree, SCHEMA)
    configkit.validate({"names": ["a"], "step": 0.5}, SCHEMA)  # the same document
    assert len(calls) == 1
    assert [p.name for p in memo.iterdir()] == [validated.key(tree, SCHEMA)]
    assert oct(memo.stat().st_mode & 0o777) == "0o700"


def test_a_failing_tree_is_validated_and_reported_every_time(memo, calls):
    for _ in range(2):
        with pytest.raises(ValueError, match=r"step: got -1"):
            configkit.validate({"step": -1}, SCHEMA)
    assert len(calls) == 2
    assert not memo.exists() or list(memo.iterdir()) == []


def test_other_values_types_and_schemas_have_other_keys(memo, calls):
    base = validated.key({"step": 1}, SCHEMA)
    assert len(base) == 64
    assert validated.key({"step": 1.0}, SCHEMA) != base  # JSON tells 1 and 1.0 apart
    assert validated.key({"step": True}, SCHEMA) != base
    assert validated.key({"step": 1}, {**SCHEMA, "required": ["step"]}) != base
    # not plain JSON: no key, so always validated
    for tree in ({"names": ("a",)}, {1: "x"}, {"step": object()}):
        assert validated.key(tree, SCHEMA) is None
    with pytest.raises(ValueError, match="names"):  # a tuple is no JSON array
        configkit.validate({"names": ("a",)}, SCHEMA)
    with pytest.raises(ValueError, match="names"):
        configkit.validate({"names": ("a",)}, SCHEMA)
    assert len(calls) == 2


def test_the_nan_check_runs_on_a_known_tree(memo):
    configkit.validate({"step": 1.0}, SCHEMA, finite=True)
    with pytest.raises(ValueError, match="expected a finite number"):
        configkit.validate({"step": float("nan")}, SCHEMA, finite=True)


def test_a_directory_others_may_write_is_not_trusted(tmp_path, monkeypatch, calls):
    monkeypatch.setenv(validated.ENV_DIR, str(tmp_path))
    d = tmp_path / "validated"
    d.mkdir(mode=0o777)
    os.chmod(d, 0o777)
    tree = {"step": 2}
    (d / validated.key(tree, SCHEMA)).touch()  # planted by someone else
    configkit.validate(tree, SCHEMA)
    assert len(calls) == 1
    assert validated.memo_dir() is None


def test_a_group_writable_directory_is_not_used(tmp_path, monkeypatch, calls):
    monkeypatch.setenv(validated.ENV_DIR, str(tmp_path))
    d = tmp_path / "validated"
    d.mkdir()
    os.chmod(d, 0o770)
    assert validated.memo_dir() is None
    tree = {"step": 3}
    (d / validated.key(tree, SCHEMA)).touch()
    configkit.validate(tree, SCHEMA)
    assert len(calls) == 1


def test_turned_off_by_an_empty_cache_dir(monkeypatch, calls):
    monkeypatch.setenv(validated.ENV_DIR, "")
    for _ in range(2):
        configkit.validate({"step": 4}, SCHEMA)
    assert len(calls) == 2 and validated.memo_dir(create=True) is None


def test_the_memo_is_bounded(memo, monkeypatch):
    monkeypatch.setattr(validated, "MAX_ENTRIES", 10)
    for i in range(25):
        configkit.validate({"step": i}, SCHEMA)
    n = len(list(memo.iterdir()))
    assert 1 <= n <= 10
    assert validated.known(validated.key({"step": 24}, SCHEMA))  # the newest stays


def test_an_unwritable_memo_only_means_validating(tmp_path, monkeypatch, calls):
    monkeypatch.setenv(validated.ENV_DIR, str(tmp_path / "file"))
    (tmp_path / "file").write_text("not a directory")
    for _ in range(2):
        configkit.validate({"step": 5}, SCHEMA)
    assert len(calls) == 2


def test_a_scene_error_is_still_raised_after_its_fixed_form_passed(memo, tmp_path):
    text = (ROOT / "configs/scenes/temperature_mip.yaml").read_text()
    good = tmp_path / "s.yaml"
    good.write_text(text)
    Scene.from_yaml(good)
    assert Scene.from_yaml(good).render["step"] == 0.5
    assert len(list(memo.iterdir())) >= 1
    bad = tmp_path / "b.yaml"
    bad.write_text(text.replace("step: 0.5", "step: -1"))
    with pytest.raises(SceneError, match=r"b\.yaml: render\.step: got -1"):
        Scene.from_yaml(bad)
