"""volpipe's one atomic text writer and one JSON writer (volpipe.io._common)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from volpipe.io._common import atomic_write_text, write_json


def test_write_json_converts_numpy_and_ends_with_a_newline(tmp_path):
    p = tmp_path / "d" / "a.json"
    write_json(p, {"n": np.int64(3), "x": np.float32(0.5), "a": np.arange(3)})
    assert p.read_text().endswith("}\n")
    assert json.loads(p.read_text()) == {"n": 3, "x": 0.5, "a": [0, 1, 2]}
    assert [q.name for q in p.parent.iterdir()] == ["a.json"]  # no temporary left


def test_write_json_nonfinite_choices(tmp_path):
    p = tmp_path / "a.json"
    with pytest.raises(ValueError):
        write_json(p, {"x": math.nan})
    assert not p.exists()  # nothing half-written
    write_json(p, {"x": [math.inf, 1.0], "y": np.float64("nan")}, nonfinite="null")
    assert json.loads(p.read_text()) == {"x": [None, 1.0], "y": None}
    write_json(p, {"x": math.nan}, nonfinite="allow")
    assert math.isnan(json.loads(p.read_text())["x"])
    with pytest.raises(ValueError, match=r"nonfinite: got 'drop'"):
        write_json(p, {}, nonfinite="drop")


def test_failed_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "a.json"
    write_json(p, {"v": 1})
    with pytest.raises(TypeError):
        write_json(p, {"v": object()})
    assert json.loads(p.read_text()) == {"v": 1}
    assert [q.name for q in tmp_path.iterdir()] == ["a.json"]


def test_atomic_write_text(tmp_path):
    p = tmp_path / "t.md"
    atomic_write_text(p, "a")
    assert p.read_text() == "a\n"
    atomic_write_text(p, "b", newline=False)
    assert p.read_text() == "b"
