"""The renderer bench (bench/bench_render.py, bench/scenes.py): its scenes are the ones issue 13
describes, and the whole bench runs end to end on a tiny grid. Nothing here asserts on time."""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _load(name):
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def scenes():
    return _load("scenes")


@pytest.fixture(scope="module")
def ts32():
    from volpipe.synth import generate
    return generate("yA31", 24095, resolution=32, fields=["v02", "v03", "tev"])


def test_classes_follow_the_issue_scene_description(scenes, ts32):
    """Step 0.5 voxel, opacity unit one smallest spacing, no jitter, camera 3.2 radii away."""
    grid = ts32.grid
    sc = scenes.suite_scenes("classes", size=64)
    assert list(sc) == list(scenes.SUITES["classes"])
    radius = 0.5 * float(np.linalg.norm(grid.extent))
    for key, s in sc.items():
        r = s.render
        assert (r["step"], r["jitter"], r["interpolation"], r["precision"]) == \
            (0.5, False, "trilinear", "float32"), key
        assert r["empty_space_skipping"] == (key != "noskip"), key
        assert s.image["width"] == s.image["height"] == 64
        cam = s.camera_for(grid)
        d = np.linalg.norm(np.asarray(cam.position) - np.asarray(grid.center))
        assert d == pytest.approx(3.2 * radius, rel=1e-12), key
        for name, tf in s.transfer_functions(grid).items():
            assert tf.opacity_unit == pytest.approx(grid.min_spacing), (key, name)
    assert sc["mip"].render["mode"] == "mip"
    assert list(sc["multi"].transfer) == ["v02", "v03", "tev"]
    assert sc["shaded"].to_dict()["shading"]["model"] == "phong"
    assert sc["dense"].to_dict().get("shading", {}).get("model", "none") == "none"


def test_dense_shows_all_water_and_sparse_little(scenes, ts32):
    """``dense``: every voxel holding water has opacity > 0 (skipping can only skip air);
    ``sparse``: under 2 % of the voxels are visible."""
    sc = scenes.suite_scenes("classes", ["dense", "sparse"], size=8)
    v02 = ts32["v02"].data
    a = sc["dense"].transfer_functions(ts32.grid)["v02"].opacity_of(v02)
    assert (v02 > 0).mean() > 0.1  # the timestep has water to see
    assert np.all(a[v02 > 0] > 0) and np.all(a[v02 <= 0] == 0)
    v03 = ts32["v03"].data
    b = sc["sparse"].transfer_functions(ts32.grid)["v03"].opacity_of(v03)
    assert 0 < (b > 0).mean() < 0.02


def test_bad_suite_or_key_is_named(scenes):
    with pytest.raises(ValueError, match="--scenes.*'composite'.*classes"):
        scenes.suite_scenes("classes", ["composite"])
    with pytest.raises(ValueError, match="--suite.*'nope'"):
        scenes.suite_scenes("nope")


def test_bench_runs_end_to_end(tmp_path, capsys):
    """Every class on a 16³ grid at 24²: a row each, VTK's image of the same scene close to
    volpipe's, the ratios those of the medians, the Markdown table with every row."""
    pytest.importorskip("pyvista")
    bench = _load("bench_render")
    out = tmp_path / "b.json"
    assert bench.main(["--sizes", "16", "--images", "24", "--repeat", "2", "--markdown",
                       "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    rows = {r["scene"]: r for r in res["rows"]}
    assert list(rows) == ["dense", "noskip", "sparse", "mip", "shaded", "multi"]
    assert "fixed_point" not in rows["noskip"] and rows["noskip"]["volpipe"]["skipped"] == 0
    # Skipping changes only which samples are taken: the nominal count is the same.
    dv, nv = rows["dense"]["volpipe"], rows["noskip"]["volpipe"]
    assert dv["samples"] + dv["skipped"] == nv["samples"]
    table = capsys.readouterr().out
    for key, r in rows.items():
        vp = r["volpipe"]
        assert len(vp["times_ms"]) == 2 and vp["ms"] == pytest.approx(np.median(vp["times_ms"]))
        assert vp["kernel_ms"] <= vp["ms"] * (1 + 1e-9)
        assert f"| {key} | 16³, 24² |" in table
        if key == "noskip":
            continue
        fp = r["fixed_point"]
        assert "error" not in fp, fp
        assert fp["ms"] == pytest.approx(np.median(fp["times_ms"]))
        assert f"| {vp['ms'] / fp['ms']:.2f} |" in table
        # Same camera, TFs and sample distance: VTK's 8-bit image is close to volpipe's
        # (measured: mean alpha within 11 %, mean |Δ| under 12 % of the mean alpha).
        assert vp["mean_alpha"] > 1e-3, key
        assert fp["mean_alpha"] == pytest.approx(vp["mean_alpha"], rel=0.25), key
        assert fp["mean_abs_diff"] < 0.25 * vp["mean_alpha"], (key, fp["mean_abs_diff"])


def test_startup_bench_reads_the_timings_of_a_real_render(tmp_path, capsys):
    # bench/bench_startup.py runs `volpipe render --timings` processes and splits their
    # total; on this tree and a 12³ timestep its split must add up
    from volpipe.synth import write_run
    (vti,) = write_run(tmp_path, run="yA31", resolution=12, timesteps=[20000],
                       fields=["v02", "v03"], progress=False)
    bench = _load("bench_startup")
    t = bench.one(BENCH.parent, "configs/scenes/water_asteroid.yaml", str(vti),
                  str(tmp_path / "x.png"))
    assert (tmp_path / "x.png").is_file()
    assert t["total"] > t["render"] > 0 and t["write"] > 0
    assert t["outside"] == pytest.approx(t["total"] - t["render"] - t["write"])
    assert bench.main(["--input", str(vti), "--rounds", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 rounds" in out and "outside" in out
