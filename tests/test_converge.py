"""The converged reference: closed form, convergence record, non-convergence, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest

import volpipe
from volpipe import Grid, Timestep, Volume
from volpipe.converge import converged_reference, reference_scene


def _ts(data):
    data = np.asarray(data, np.float32)
    g = Grid((data.shape[2], data.shape[1], data.shape[0]))
    return Timestep({"f": Volume(data, g, name="f")})


def _scene(ts, **img):
    c = ts.grid.center
    return volpipe.Scene.from_dict({
        "fields": ["f"],
        "camera": {"projection": "orthographic", "position": [c[0], c[1], 100.0],
                   "focal_point": list(c), "parallel_scale": 6.0},
        "image": {"width": 12, "height": 12, **img},
        "render": {"step": 2.0, "precision": "float32", "early_termination": 0.9, "jitter": True},
        "transfer": {"f": {"range": [0, 1], "color": [1.0, 0.5, 0.25],
                           "opacity": [[0, 0.0], [1, 0.2]]}}})


def test_reference_scene_settings():
    ts = _ts(np.full((4, 4, 4), 0.5))
    s = reference_scene(_scene(ts), step=1 / 32, supersample=4)
    assert s.render["precision"] == "float64" and s.render["early_termination"] == 1.0
    assert s.render["jitter"] is False and s.render["step"] == 1 / 32
    assert s.image["supersample"] == 4 and s.image["width"] == 12


def test_constant_field_converges_to_the_closed_form():
    ts = _ts(np.full((16, 16, 16), 0.5))  # box 0..15; the 12x12 view spans -0.5..15.5 in x, y
    ref = converged_reference(_scene(ts), ts, epsilon=0.05, max_refinements=1)
    assert ref.converged and len(ref.levels) == 2
    assert ref.levels[1]["step"] == ref.levels[0]["step"] / 2
    assert ref.levels[1]["supersample"] == 2 * ref.levels[0]["supersample"]
    assert ref.change < 0.05
    want = -math.expm1(15 * math.log1p(-0.1))  # a = 0.1 at f = 0.5, chord 15 voxels
    inner = ref.rgba[2:-2, 2:-2, 3]  # pixels whose footprint lies inside the box
    np.testing.assert_allclose(inner, want, rtol=1e-6)
    np.testing.assert_allclose(ref.rgba[2:-2, 2:-2, :3],
                               np.broadcast_to(np.array([1, 0.5, 0.25]) * want, (8, 8, 3)), rtol=1e-6)
    s = ref.summary()
    assert s["converged"] and s["step"] == 1 / 32 and s["supersample"] == 4


def test_non_convergence_is_reported():
    rng = np.random.default_rng(1)
    ts = _ts(rng.random((9, 9, 9)))
    ref = converged_reference(_scene(ts), ts, epsilon=1e-9, max_refinements=1)
    assert not ref.converged
    assert ref.change >= 1e-9 and np.isfinite(ref.change)
    assert np.all(np.isfinite(ref.rgba))


def test_supersampling_is_capped_at_the_schema_limit():
    ts = _ts(np.full((4, 4, 4), 0.5))
    ref = converged_reference(_scene(ts), ts, supersample=8, epsilon=1.0, max_refinements=2)
    assert len(ref.levels) == 1 and not ref.converged  # no finer level to compare with


@pytest.mark.parametrize("kw, match", [
    ({"step": 0.1}, r"converge step: got 0\.1"),
    ({"step": 0.0}, r"converge step"),
    ({"supersample": 0}, r"converge supersample: got 0"),
    ({"supersample": 9}, r"converge supersample"),
    ({"epsilon": -1.0}, r"converge epsilon: got -1\.0"),
    ({"epsilon": math.nan}, r"converge epsilon"),
    ({"max_refinements": 0}, r"converge max_refinements: got 0"),
])
def test_bad_settings(kw, match):
    ts = _ts(np.full((4, 4, 4), 0.5))
    with pytest.raises(ValueError, match=match):
        converged_reference(_scene(ts), ts, **kw)


def test_image_too_small_for_the_metrics():
    ts = _ts(np.full((4, 4, 4), 0.5))
    with pytest.raises(ValueError, match=r"image 8x8.*11x11"):
        converged_reference(_scene(ts, width=8, height=8), ts)


def test_cli_converge(tmp_path, capsys):
    import yaml

    from volpipe.cli import main
    from volpipe.io import write
    ts = _ts(np.full((6, 6, 6), 0.5))
    vol = write(ts, tmp_path / "c.vti")
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(_scene(ts).to_dict()))
    rc = main(["converge", str(scene), str(vol), "--exr", str(tmp_path / "r.exr"),
               "--json", str(tmp_path / "r.json"), "--epsilon", "0.5", "--max-refinements", "1"])
    assert rc == 0 and (tmp_path / "r.exr").stat().st_size > 0
    import json
    rec = json.loads((tmp_path / "r.json").read_text())
    assert rec["converged"] and len(rec["levels"]) == 2
    rc = main(["converge", str(scene), str(vol), "--exr", str(tmp_path / "r.exr"),
               "--step", "0.5"])
    assert rc == 2 and "converge step: got 0.5" in capsys.readouterr().err
