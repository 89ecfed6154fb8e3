"""Multi-scene sweeps (configs/sweeps/contest.yaml), dotted grid axes, the analysis behind the
trade plots and the cheapest-time table (hand-computed cases), the local convergence order,
and yt's plane-parallel lens against closed forms (skipped without yt)."""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

import volpipe
from volpipe import sweep as S

ROOT = Path(__file__).resolve().parents[1]
CONTEST = ROOT / "configs" / "sweeps" / "contest.yaml"

SCENE = {"fields": ["v02"], "image": {"width": 16, "height": 16},
         "transfer": {"v02": {"range": [0, 1], "opacity": [[0, 0], [1, 0.2]]}}}


def _multi(**kw):
    cfg = {"name": "multi", "input": {"resolution": 8},
           "scenes": {"a": {"scene": copy.deepcopy(SCENE)},
                      "b": {"scene": copy.deepcopy(SCENE), "overrides": {"image.width": 8},
                            "peers": {"yt": {"enabled": False}}}},
           "overrides": {"render.step": 0.5},
           "grid": [{"step": [1.0, 0.5]}, {"render.interpolation": ["nearest"]}],
           "peers": {"vtk": {"mappers": ["gpu"], "steps": [1.0]}, "yt": {"num_samples": [1]}}}
    cfg.update(kw)
    return cfg


def test_contest_config_plans_three_scenes_at_contest_size():
    cfg = S.load_sweep(CONTEST)
    assert S.scene_names(cfg) == ["water", "surface", "mix"]
    assert cfg["input"]["resolution"] == 300 and cfg["input"]["cache"]
    for name in S.scene_names(cfg):
        sc = S.select_scene(cfg, name)
        scene = S.base_scene(sc)
        assert (scene.image["width"], scene.image["height"]) == (1024, 1024)
        assert scene.camera["projection"] == "orthographic"  # yt's plane-parallel lens
        kinds = {p["id"].split("-")[0] for p in S.peers(sc)}
        assert kinds == ({"vtk"} if name == "mix" else {"vtk", "yt"})
    assert S.base_scene(S.select_scene(cfg, "mix")).fields == ["v02", "v03", "tev"]


def test_select_scene_merges_overrides_and_peers():
    cfg = S.load_sweep(_multi())
    b = S.select_scene(cfg, "b")
    assert b["scene_id"] == "b" and "scenes" not in b
    assert b["overrides"] == {"render.step": 0.5, "image.width": 8}
    assert not b["peers"]["yt"]["enabled"] and b["peers"]["vtk"]["mappers"] == ["gpu"]
    assert S.base_scene(b).image["width"] == 8 and S.base_scene(b).render["step"] == 0.5
    assert [p["id"] for p in S.peers(b)] == ["vtk-gpu-s1"]
    assert S.load_sweep(_multi(), scene="a")["scene_id"] == "a"
    with pytest.raises(S.SweepError,
                       match=r"--scene 'c' is not one of the sweep's scenes \['a', 'b'\]"):
        S.load_sweep(_multi(), scene="c")
    with pytest.raises(S.SweepError, match="several scenes"):
        S.base_scene(cfg)
    with pytest.raises(S.SweepError, match="give one of them"):
        S.load_sweep(_multi(scene=copy.deepcopy(SCENE)))


def test_dotted_scene_keys_are_grid_axes():
    cfg = S.load_sweep(_multi(), scene="a")
    ids = [p["id"] for p in S.points(cfg)]
    assert ids == ["s1", "s0.5", "interpolation-nearest"]
    sc = S.point_scene(cfg, S.points(cfg)[2])
    assert sc.render["interpolation"] == "nearest" and sc.render["step"] == 0.5
    # a value the scene schema refuses stops at load time, naming the point and the key
    with pytest.raises(S.SweepError, match=r"sweep point 'mode-bogus': .*render.mode"):
        S.load_sweep(_multi(grid=[{"render.mode": ["bogus"]}]))
    with pytest.raises(S.SweepError, match=r"grid\[0\]: unknown key"):
        S.load_sweep(_multi(grid=[{"nonsense": [1]}]))
    bad = _multi()
    bad["scenes"]["b"]["peers"] = {"vtk": {"stepz": [1.0]}}  # per-scene peer keys are checked
    with pytest.raises(S.SweepError, match="scenes.b.peers.vtk"):
        S.load_sweep(bad)


def _row(i, t, e, kind="volpipe", flip=None, **kw):
    return {"kind": kind, "id": i, "time_ms": t, "delta_e2000_p95": e,
            "flip_mean": e / 10 if flip is None else flip, **kw}


ROWS = [_row("a", 10, 2.0), _row("b", 20, 0.9), _row("c", 30, 0.95), _row("d", 40, 0.4),
        _row("p", 15, 0.8, integration="preintegrated"),
        _row("small", 1, 0.1, image_size=8),  # another image size: never counted
        _row("v1", 5, 1.5, "vtk", label="VTK gpu"), _row("v2", 25, 0.7, "vtk", label="VTK gpu"),
        _row("y", 50, 3.0, "yt", label="yt")]


def test_cheapest_per_renderer_hand_computed():
    got = S.cheapest(ROWS, thresholds=(1.0, 0.5))
    assert list(got) == ["volpipe post", "volpipe preintegrated", "VTK gpu", "yt"]
    ids = {g: {t: (r["id"] if r else None) for t, r in by.items()} for g, by in got.items()}
    assert ids == {"volpipe post": {1.0: "b", 0.5: "d"},
                   "volpipe preintegrated": {1.0: "p", 0.5: None},
                   "VTK gpu": {1.0: "v2", 0.5: None}, "yt": {1.0: None, 0.5: None}}
    # the Pareto front of post rows and the recommendation, by hand
    post = [r for r in ROWS if S.renderer_group(r) == "volpipe post" and "image_size" not in r]
    assert [r["id"] for r in S.pareto_front(post)] == ["a", "b", "d"]
    assert [r["id"] for r in S.pareto_front(post, metric="flip_mean")] == ["a", "b", "d"]
    assert S.recommend(ROWS, threshold=1.0)["id"] == "p"  # preintegrated is cheaper at 1.0
    assert S.recommend(ROWS, threshold=0.5)["id"] == "d"
    assert S.recommend(ROWS, threshold=0.3) is None


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0])
def test_local_orders_of_a_power_law(p):
    s = [2.0, 1.0, 0.5, 0.25]
    got = S.local_orders(s, [3.0 * x ** p for x in s])
    assert [g["steps"] for g in got] == [[2.0, 1.0], [1.0, 0.5], [0.5, 0.25]]
    assert [g["order"] for g in got] == pytest.approx([p, p, p], rel=1e-12)
    # unsorted input, a floor and a zero error
    got = S.local_orders([0.5, 2.0, 1.0, 0.25], [1.0, 4.0, 2.0, 0.0])
    assert [g["order"] for g in got] == pytest.approx([1.0, 1.0])


def test_trade_plot_written_atomically(tmp_path):
    from volpipe.report.trade import trade_plot
    out = trade_plot(ROWS, tmp_path / "trade.png", threshold=1.0, title="t", dpi=30)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trade.png"]  # no temporaries
    trade_plot(ROWS, tmp_path / "none.png", threshold=0.01, dpi=30)  # no recommendation
    assert (tmp_path / "none.png").stat().st_size > 0


def test_collect_scenes_table_and_wall(tmp_path):
    cfg = S.load_sweep(_multi())
    t0 = 1000.0
    summaries = {}
    for name, rows in (("a", ROWS), ("b", [r for r in ROWS if r["kind"] == "volpipe"])):
        summaries[name] = {
            "cheapest": {g: {f"{x:g}": r for x, r in by.items()}
                         for g, by in S.cheapest(rows).items()},
            "best": {}, "local_order": {}, "convergence_order": {}, "recommended": None,
            "reference": [], "wall": {"span_s": 5.0, "jobs_s": 4.0, "jobs": 2,
                                      "first_start_unix": t0, "last_end_unix": t0 + 5}}
    summaries["b"]["wall"] = {**summaries["b"]["wall"], "first_start_unix": t0 + 1,
                              "last_end_unix": t0 + 7}
    s = S.collect_scenes(cfg, summaries, tmp_path, started_unix=t0 - 2)
    assert s["wall_s"] == 9.0 and s["jobs_s"] == 8.0  # run start to the last job's end
    # a resumed run starts after its first job: the first job's start counts
    assert S.collect_scenes(cfg, summaries, tmp_path, started_unix=t0 + 3)["wall_s"] == 7.0
    table = (tmp_path / "table.md").read_text()
    assert table == s["table"]
    lines = table.splitlines()
    assert len(lines) == 2 + 2 * len(S.TABLE_GROUPS)
    assert lines[2] == "| a | volpipe post | 20 ms (`b`, 0.90) | 40 ms (`d`, 0.40) |"
    assert "| a | VTK gpu | 25 ms (`v2`, 0.70) | no points |" in lines
    assert "| b | yt | not rendered (yt: one field, no shading) |" in table
    # volpipe's cheapest over the best peer's at each threshold: 15 ms / 25 ms at 1.0
    assert s["scenes"]["a"]["ratio_to_best_peer"] == {"1": pytest.approx(0.6), "0.5": None}
    assert json.loads((tmp_path / "summary.json").read_text())["name"] == "multi"


# ------------------------------------------------------------------ yt, plane-parallel lens
def _slab_scene(z_camera: float, opacity: float = 0.3):
    return volpipe.Scene.from_dict({
        "fields": ["f"], "image": {"width": 9, "height": 9},
        "camera": {"projection": "orthographic", "position": [7.5, 7.5, z_camera],
                   "focal_point": [7.5, 7.5, 7.5], "parallel_scale": 3.0},
        "render": {"step": 0.05, "early_termination": 1.0, "precision": "float64"},
        "transfer": {"f": {"range": [0, 1], "colormap": "viridis",
                           "opacity": [[0, opacity], [1, opacity]]}}})


def _closed_form(tf, values_front_to_back, sigma, n=200_001):
    """Emission–absorption along a ray through point values 1 voxel apart, linear between
    them (trilinear on a ray along an axis): ∫ σ c(v) e^{−σ s} ds, by quadrature fine enough
    for 1e-6 (the colour is the only part without a closed form)."""
    s = np.linspace(0.0, len(values_front_to_back) - 1.0, n)
    v = np.interp(s, np.arange(len(values_front_to_back)), values_front_to_back)
    w = sigma * np.exp(-sigma * s)
    rgb = np.trapezoid(w[:, None] * tf.color_at(v), s, axis=0)
    return rgb, -math.expm1(-sigma * s[-1])


@pytest.fixture(scope="module")
def yt_render():
    pytest.importorskip("yt")
    from volpipe.peers.ytrender import yt_render
    return yt_render


def test_yt_plane_parallel_constant_box(yt_render):
    from volpipe import Grid, Timestep, Volume
    g = Grid((16, 16, 16))
    ts = Timestep({"f": Volume(np.full(g.shape, 0.5, np.float32), g, name="f")})
    y = yt_render(_slab_scene(60.0, 0.05), ts, num_samples=8, repeats=1, warmup=1)
    want = -math.expm1(15 * math.log1p(-0.05))  # 15 voxels of opacity 0.05 on every ray
    a = y["rgba"][..., 3]
    assert a == pytest.approx(np.full(a.shape, want), rel=5e-3)  # yt is first order
    assert any("opposite side" in n for n in y["notes"])


@pytest.mark.parametrize("z_camera", [60.0, -45.0])
def test_yt_plane_parallel_two_slabs_front_to_back(yt_render, z_camera):
    """docs/sweep.md's two-slab case: yt's raw plane-parallel view shows the far slab's
    colour; through the opposite view it must match the closed form from either side."""
    from volpipe import Grid, Timestep, Volume
    g = Grid((16, 16, 16))
    z = np.arange(16, dtype=np.float32)[:, None, None] * np.ones((1, 16, 16), np.float32)
    data = np.where(z < 8, 0.25, 0.75).astype(np.float32)
    ts = Timestep({"f": Volume(data, g, name="f")})
    sc = _slab_scene(z_camera)
    tf = sc.transfer_functions(g)["f"]
    col = data[:, 8, 8][::-1] if z_camera > 0 else data[:, 8, 8]
    rgb, alpha = _closed_form(tf, col, -math.log(0.7))
    v = volpipe.render(sc, ts).rgba[4, 4]
    np.testing.assert_allclose(v[:3], rgb, atol=2e-3)  # the closed form is volpipe's answer
    y = yt_render(sc, ts, num_samples=8, repeats=1, warmup=1)["rgba"][4, 4]
    assert y[3] == pytest.approx(alpha, rel=2e-3)
    # yt's vertex averaging blurs the step between the slabs by about a voxel: a few 1e-2 in
    # colour; the far slab's colour in front would be off by ~0.4
    np.testing.assert_allclose(y[:3], rgb, atol=0.03)


def test_cached_synthetic_input_is_the_generated_timestep(tmp_path):
    from volpipe.synth import generate
    cfg = S.load_sweep(_multi(out_dir=str(tmp_path), input={"resolution": 8, "cache": True}),
                       scene="a")
    a = S.load_timestep(cfg, 24095, ["v02", "v03"])
    files = sorted(p.name for p in (tmp_path / "multi" / "_input").iterdir())
    assert files == ["yA31_t24095_n8_seed0_v02.npy", "yA31_t24095_n8_seed0_v03.npy"]
    b = S.load_timestep(cfg, 24095, ["v03"])  # read back, not generated again
    want = generate("yA31", 24095, resolution=8, fields=["v02", "v03"])
    for f in ("v02", "v03"):
        np.testing.assert_array_equal(a[f].data, want[f].data)
        assert a[f].grid == want[f].grid and a[f].units == want[f].units
    np.testing.assert_array_equal(b["v03"].data, want["v03"].data)


def test_recommend_cli_names_the_integrator(tmp_path, capsys):
    import csv
    from volpipe.cli import main
    with open(tmp_path / "r.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["kind", "id", "step", "integration", "time_ms",
                                           "delta_e2000_p95"])
        w.writeheader()
        w.writerow({"kind": "volpipe", "id": "a", "step": 0.5, "integration": "post",
                    "time_ms": 20, "delta_e2000_p95": 0.4})
        w.writerow({"kind": "volpipe", "id": "b", "step": 2, "integration": "preintegrated",
                    "time_ms": 5, "delta_e2000_p95": 0.45})
    assert main(["sweep", "recommend", str(tmp_path / "r.csv"), "--threshold", "0.5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("b: 5.00 ms") and "--set render.step=2" in out
    assert "--set render.integration=preintegrated" in out
    assert main(["sweep", "recommend", str(tmp_path / "r.csv"), "--threshold", "0.42"]) == 0
    assert "render.integration" not in capsys.readouterr().out  # post is the default
