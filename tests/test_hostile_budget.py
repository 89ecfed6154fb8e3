"""Bounded work (docs/hostile.md): a samples budget checked before rendering, with a
``render.max_samples`` override, and a memory check covering the whole job (render buffers,
encoding and writing), naming image.width / image.height."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hostile import assert_refused, leftovers, run_cli

from volpipe import render
from volpipe.io import write
from volpipe.render.budget import (ENCODE_BYTES_PER_PIXEL, ENCODE_SLACK, check_budget,
                                   check_job_memory, estimate_job_memory, samples_bound)
from volpipe.scene import Scene, SceneError
from volpipe.volume import Grid, Timestep, Volume

ROOT = Path(__file__).resolve().parents[1]
GRID = Grid((11, 11, 11))  # extent 10³: diagonal 10·√3


def _scene(**render_keys):
    img = render_keys.pop("image", {"width": 8, "height": 4, "supersample": 2})
    return Scene.from_dict({"fields": ["v"], "transfer": {"v": {"range": [0, 1],
                                                                  "opacity": [[0, 0], [1, 0.2]]}},
                            "image": img, "render": render_keys})


def test_samples_bound_closed_form():
    s = _scene(step=0.5)
    per_ray = math.floor(10 * math.sqrt(3) / 0.5) + 2  # 36
    assert samples_bound(s, GRID) == 8 * 4 * 2 * 2 * per_ray == 4608
    anis = Grid((11, 6, 3), spacing=(1.0, 2.0, 0.5))  # step in voxels of the smallest spacing
    diag = math.sqrt(10 ** 2 + 10 ** 2 + 1 ** 2)
    assert samples_bound(s, anis) == 128 * (math.floor(diag / 0.25) + 2)


@pytest.mark.parametrize("az, el", [(0, 0), (30, 20), (135, -60)])
def test_the_bound_bounds_what_the_renderer_takes(az, el):
    rng = np.random.default_rng(1)
    ts = Timestep({"v": Volume(rng.random(GRID.shape, dtype=np.float32), GRID, name="v")})
    s = _scene(step=0.3, early_termination=1.0, empty_space_skipping=False).with_overrides(
        {"camera.azimuth": az, "camera.elevation": el, "camera.distance": 1.2})
    res = render(s, ts)
    assert 0 < res.stats["samples"] <= samples_bound(s, GRID)


def test_max_samples_refuses_and_overrides():
    s = _scene(step=0.5, max_samples=4000)
    with pytest.raises(SceneError) as e:
        check_budget(s, GRID)
    msg = str(e.value)
    for words in ("render.step 0.5", "image.width 8", "image.height 4", "image.supersample 2",
                  "(11, 11, 11)", "4.61e+03 samples", "render.max_samples 4e+03", "expected"):
        assert words in msg, msg
    assert check_budget(s.with_overrides({"render.max_samples": 4608}), GRID) == 4608
    assert check_budget(s.with_overrides({"render.max_samples": None}), GRID) == 4608
    with pytest.raises(SceneError, match=r"render.max_samples: got 0, expected a number > 0"):
        s.with_overrides({"render.max_samples": 0})


def test_tiny_step_is_refused_by_the_cli_before_rendering(tmp_path, capsys):
    write(Timestep({"v": Volume(np.zeros(GRID.shape, np.float32), GRID, name="v")}),
          tmp_path / "v.vti")
    scene = tmp_path / "s.yaml"
    scene.write_text("fields: [v]\ntransfer: {v: {range: [0, 1]}}\nrender: {step: 1e-9}\n")
    out = tmp_path / "o.png"
    rc, err = run_cli(capsys, "render", scene, tmp_path / "v.vti", "--out", out)
    assert_refused(rc, err, str(scene), "render.step 1e-09", "image.width 512",
                   "image.height 512", "render.max_samples 1e+11", "expected a larger render.step")
    assert not out.exists() and not leftovers(tmp_path)
    # the user who means it (a small image, a cap raised on the command line) gets the render
    rc, err = run_cli(capsys, "render", scene, tmp_path / "v.vti", "--out", out,
                      "--set", "render.step=1e-3", "--set", "image.width=4",
                      "--set", "image.height=4", "--set", "render.max_samples=1e6")
    assert rc == 0, err
    assert out.exists()


def test_job_memory_counts_encoding_and_names_the_image_keys():
    s = _scene(image={"width": 8192, "height": 8192})
    px = 8192 * 8192
    est = estimate_job_memory(s, GRID, outputs=["png", "exr"])
    assert est["render"] == px * 5 * 4  # float32 RGBA + depth
    assert est["encode"] == px * (ENCODE_BYTES_PER_PIXEL["png"] + ENCODE_BYTES_PER_PIXEL["exr"]) \
        + ENCODE_SLACK
    assert est["total"] == est["render"] + est["encode"] + est["gradients"] + est["fields"]
    assert estimate_job_memory(s, GRID, outputs=[])["encode"] == 0
    # the render buffers alone fit in 1.5 GiB; the whole job does not
    assert est["render"] < 1.5 * 2 ** 30 < est["total"]
    with pytest.raises(SceneError) as e:
        check_job_memory(s, GRID, outputs=["png", "exr"], available=int(1.5 * 2 ** 30))
    msg = str(e.value)
    for words in ("image.width/image.height: 8192x8192", "encoding png/exr", "1.50 GiB",
                  "expected a smaller image"):
        assert words in msg, msg
    assert check_job_memory(s, GRID, outputs=["exr"], available=2 ** 40)["total"] < 2 ** 40
    with pytest.raises(ValueError, match=r"outputs: got \['tiff'\]"):
        estimate_job_memory(s, GRID, outputs=["tiff"])


def test_huge_image_under_a_memory_limit_is_refused_before_rendering(tmp_path):
    """The issue's case, one size up: under ``ulimit -v`` 3.5 GB a 16384² PNG + EXR job that
    must hold the whole image (``image.bbox`` draws over it, so it cannot render in bands:
    ``volpipe.render.tiled``) is refused at once, with no traceback and nothing written."""
    write(Timestep({"v": Volume(np.zeros(GRID.shape, np.float32), GRID, name="v")}),
          tmp_path / "v.vti")
    scene = tmp_path / "s.yaml"
    scene.write_text("fields: [v]\ntransfer: {v: {range: [0, 1]}}\n"
                     "image: {width: 16384, height: 16384, bbox: true}\nrender: {step: 4}\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = (f"ulimit -v 3500000; exec {sys.executable} -m volpipe.cli render {scene} "
           f"{tmp_path / 'v.vti'} --out {tmp_path / 'o.png'} --exr {tmp_path / 'o.exr'}")
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "MemoryError" not in r.stderr
    assert "image.width/image.height: 16384x16384" in r.stderr and "whole job" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml", "v.vti"]
