"""Sweeps: config validation, the point grid, the analysis helpers, the size-nesting claim
and a tiny end-to-end run (reference → points → collect) without peers."""
from __future__ import annotations

import copy
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import volpipe
from volpipe import sweep as S

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "configs" / "sweeps" / "default.yaml"

TINY_SCENE = {
    "fields": ["v02"],
    "camera": {"projection": "perspective", "azimuth": 30, "elevation": 25, "distance": 2.8},
    "image": {"width": 24, "height": 24},
    "render": {"step": 1.0, "early_termination": 0.99},
    "transfer": {"v02": {"range": [0, 1], "colormap": "viridis",
                         "opacity": [[0, 0], [0.1, 0], [0.5, 0.1], [1, 0.2]]}},
}


def _tiny(**kw):
    cfg = {"name": "tiny", "scene": copy.deepcopy(TINY_SCENE),
           "input": {"kind": "synthetic", "resolution": 16}, "timesteps": [24095],
           "reference": {"max_refinements": 1, "epsilon": 5.0},
           "grid": [{"step": [2.0, 1.0, 0.5]}, {"image_size": [12, 24]}],
           "peers": {"vtk": {"enabled": False}, "yt": {"enabled": False}}}
    cfg.update(kw)
    return cfg


def test_default_sweep_validates_and_plans():
    cfg = S.load_sweep(DEFAULT)
    ids = [p["id"] for p in S.points(cfg)]
    assert len(ids) == len(set(ids)) == 19
    assert "ffloat32_s0.5" in ids and "px32" in ids and "ess0" in ids
    peers = S.peers(cfg)
    assert {p["kind"] for p in peers} == {"vtk", "yt"}
    assert cfg["repeats"] >= 5


def test_points_union_of_block_products_without_duplicates():
    cfg = S.load_sweep(_tiny(grid=[{"step": [1.0, 0.5], "precision": ["float32", "float64"]},
                                   {"step": [0.5], "precision": ["float64"]}]))
    ids = [p["id"] for p in S.points(cfg)]
    assert ids == ["ffloat32_s1", "ffloat64_s1", "ffloat32_s0.5", "ffloat64_s0.5"]
    sc = S.point_scene(cfg, S.points(cfg)[3])
    assert sc.render["step"] == 0.5 and sc.render["precision"] == "float64"


@pytest.mark.parametrize("change, match", [
    # one message style for every config (volpipe.configkit.error_message)
    ({"stepz": 1}, r"unknown key\(s\) \['stepz'\]"),
    ({"repeats": 3}, r"^repeats: got 3, expected a number >= 5"),
    ({"repeats": "five"}, r"^repeats: got 'five' \(string\), expected type integer"),
    ({"metric": "psnr"}, r"^metric: got 'psnr', expected one of \['delta_e2000_p95'"),
    ({"grid": [{"step": [0.0]}]}, r"^grid\[0\]\.step\[0\]: got 0.0, expected a number > 0"),
    ({"grid": [{"interpolation": ["cubic"]}]}, r"grid\[0\]\.interpolation\[0\]: got 'cubic'"),
    ({"grid": [{"image_size": [16]}]}, r"grid\[0\]\.image_size: got 16, expected a divisor.*24"),
    ({"grid": [{"image_size": [8]}]}, r"grid\[0\]\.image_size\[0\]: got 8, expected a number >= 11"),
    ({"reference": {"step": 0.5}}, r"^reference\.step: got 0.5, expected a number > 0 and <= 0.0625"),
    ({"input": {"kind": "file"}}, r"^input\.path: missing"),
    ({"scene": {"fields": ["v02"]}}, r"^scene:.*transfer"),
])
def test_bad_config_errors_name_the_key(change, match):
    with pytest.raises(S.SweepError, match=match):
        S.load_sweep(_tiny(**change))


def test_missing_config_file(tmp_path):
    with pytest.raises(S.SweepError, match="not found"):
        S.load_sweep(tmp_path / "nope.yaml")


def test_pareto_front_and_recommend():
    rows = [{"kind": "volpipe", "id": i, "time_ms": t, "delta_e2000_p95": e}
            for i, t, e in [("a", 1, 5.0), ("b", 2, 3.0), ("c", 3, 4.0), ("d", 4, 1.0),
                            ("e", 5, 0.5), ("f", 5, 2.0)]]
    rows.append({"kind": "vtk", "id": "v", "time_ms": 0.5, "delta_e2000_p95": 0.1})
    rows.append({"kind": "volpipe", "id": "small", "time_ms": 0.1, "delta_e2000_p95": 0.1,
                 "image_size": 32})  # another image size: never recommended
    vp = [r for r in rows if r["kind"] == "volpipe" and "image_size" not in r]
    assert [r["id"] for r in S.pareto_front(vp)] == ["a", "b", "d", "e"]
    twins = [{"time_ms": 1.0, "e": 1.0}, {"time_ms": 1.1, "e": 1.0 - 1e-9}]
    assert len(S.pareto_front(twins, metric="e")) == 1  # float32/float64 twins tie
    assert S.recommend(rows, threshold=1.0)["id"] == "d"   # peers are never recommended
    assert S.recommend(rows, threshold=0.6)["id"] == "e"
    assert S.recommend(rows, threshold=0.1) is None


def test_fit_order_recovers_a_power_law():
    s = np.array([2.0, 1.0, 0.5, 0.25])
    p, c = S.fit_order(s, 3.0 * s ** 2)
    assert p == pytest.approx(2.0) and c == pytest.approx(3.0)
    assert math.isnan(S.fit_order([1.0], [1.0])[0])


def test_box_filtered_reference_is_the_converged_render_at_the_smaller_size():
    """The claim error-vs-size rests on: n x n strata of 2W pixels nest in 2n x 2n of W."""
    from volpipe.synth import generate
    ts = generate("yA31", 24095, resolution=16, fields=["v02"])
    sc = volpipe.Scene.from_dict(TINY_SCENE).with_overrides(
        {"render.precision": "float64", "render.early_termination": 1.0})
    big = volpipe.render(sc.with_overrides({"image.width": 48, "image.height": 48,
                                            "image.supersample": 2}), ts).rgba
    small = volpipe.render(sc.with_overrides({"image.supersample": 4}), ts).rgba
    np.testing.assert_allclose(S._downsample(big, 24), small, atol=2e-6)


def test_tiny_sweep_end_to_end(tmp_path):
    cfg = S.load_sweep(_tiny(out_dir=str(tmp_path)))
    ref = S.run_reference(cfg, 24095, tmp_path / "ref.exr", tmp_path / "ref.json",
                          progress=None)
    assert ref["converged"] and json.loads((tmp_path / "ref.json").read_text())["levels"]
    recs = []
    for p in S.points(cfg):
        r = S.run_point(cfg, p["id"], 24095, tmp_path / "ref.exr", tmp_path / f"{p['id']}.json")
        assert len(r["time_ms_all"]) == cfg["repeats"] and r["time_ms"] > 0
        assert r["samples"] > 0 and np.isfinite(r["delta_e2000_p95"])
        recs.append(tmp_path / f"{p['id']}.json")
    rows = {json.loads(p.read_text())["id"]: json.loads(p.read_text()) for p in recs}
    # coarser steps are worse against the converged reference
    assert rows["s2"]["rmse"] > rows["s1"]["rmse"] > rows["s0.5"]["rmse"]
    assert rows["px12"]["image_size_used"] == 12
    summary = S.collect(cfg, recs, tmp_path / "out", references=[tmp_path / "ref.json"])
    assert summary["reference"][0]["converged"] and summary["reference"][0]["fails_by"] == 0.0
    wall = summary["wall"]  # first start to last end, at least the jobs' own time
    assert wall["jobs"] == 6 and wall["span_s"] >= wall["jobs_s"] * 0.999 > 0
    for f in ("results.csv", "table.md", "pareto.png", "error_vs_step.png", "error_vs_size.png",
              "summary.json"):
        assert (tmp_path / "out" / f).stat().st_size > 0, f
    with open(tmp_path / "out" / "results.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 5
    assert summary["pareto"] and summary["points"] == 5
    assert summary["convergence_order"]["float32"]["rmse"] > 0.3
    from volpipe.cli import main
    csv_path = str(tmp_path / "out" / "results.csv")
    assert main(["sweep", "recommend", csv_path, "--threshold", "1000"]) == 0
    assert main(["sweep", "recommend", csv_path, "--threshold", "1e-12"]) == 1
    with pytest.raises(S.SweepError, match="sweep point 'nope' is not in the sweep"):
        S.run_point(cfg, "nope", 24095, tmp_path / "ref.exr", tmp_path / "x.json")


def test_vtk_peer_record(tmp_path):
    pytest.importorskip("pyvista")
    cfg = S.load_sweep(_tiny(grid=[{"step": [1.0]}],
                             peers={"vtk": {"mappers": ["fixed_point"], "steps": [1.0]},
                                    "yt": {"enabled": False}}))
    assert [p["id"] for p in S.peers(cfg)] == ["vtk-fixed_point-s1"]
    S.run_reference(cfg, 24095, tmp_path / "ref.exr", tmp_path / "ref.json", progress=None)
    r = S.run_peer(cfg, "vtk-fixed_point-s1", 24095, tmp_path / "ref.exr", tmp_path / "v.json")
    assert r["label"] == "VTK fixed_point" and len(r["time_ms_all"]) == cfg["repeats"]
    assert any("15-bit" in n for n in r["notes"])
    # the same scene: close to the reference, far from an empty image
    assert r["delta_e2000_p95"] < 10 and r["rmse"] < 0.05
    with pytest.raises(S.SweepError, match="sweep peer 'yt-n1' is not in the sweep"):
        S.run_peer(cfg, "yt-n1", 24095, tmp_path / "ref.exr", tmp_path / "y.json")


def test_yt_peer_matches_a_constant_field():
    """yt's emission-absorption with volpipe's extinction: a constant medium (where yt's
    first-order, cell-based and compositing-order differences vanish) matches the closed form."""
    pytest.importorskip("yt")
    from volpipe import Grid, Timestep, Volume
    from volpipe.peers.ytrender import yt_render
    g = Grid((16, 16, 16))
    ts = Timestep({"f": Volume(np.full(g.shape, 0.5, np.float32), g, name="f")})
    sc = volpipe.Scene.from_dict({
        "fields": ["f"], "image": {"width": 15, "height": 15},
        "camera": {"projection": "perspective", "position": [7.5, 7.5, 60.0],
                   "focal_point": [7.5, 7.5, 7.5], "view_angle": 10.0},
        "render": {"step": 0.25, "early_termination": 1.0, "precision": "float64"},
        "transfer": {"f": {"range": [0, 1], "color": [1.0, 0.5, 0.25],
                           "opacity": [[0, 0.05], [1, 0.05]]}}})
    y = yt_render(sc, ts, num_samples=8, repeats=1, warmup=1)
    want = -math.expm1(15 * math.log1p(-0.05))
    c = y["rgba"][7, 7]
    assert c[3] == pytest.approx(want, rel=5e-3)  # first order at 8 samples per cell
    np.testing.assert_allclose(c[:3], np.array([1.0, 0.5, 0.25]) * c[3], rtol=1e-4)
    with pytest.raises(ValueError, match="yt peer: render.mode 'mip'"):
        yt_render(sc.with_overrides({"render.mode": "mip"}), ts)
