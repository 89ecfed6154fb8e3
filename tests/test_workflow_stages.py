"""Stage functions: range modes, crop/downsample, convert, pooled stats, planning."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from volpipe.volume import Grid, Timestep, Volume
from volpipe.workflow import plan
from volpipe.workflow.config import ConfigError, load_config
from volpipe.workflow.ranges import (RangeError, apply_ranges, percentile_from_histogram,
                                     rescale_transfer, resolve_range)
from volpipe.workflow.resample import crop, crop_indices, downsample


def _ts(arrays, grid=None, tid=3):
    grid = grid or Grid(tuple(reversed(next(iter(arrays.values())).shape)), (0.0, 0.0, 0.0), (1.0, 2.0, 4.0))
    return Timestep({k: Volume(v, grid, name=k) for k, v in arrays.items()}, timestep=tid, run="yA31")


# ----------------------------------------------------------------------------- ranges

def test_fixed_range():
    assert resolve_range({"mode": "fixed", "range": [0.1, 0.9]}, "v02") == (0.1, 0.9)


def test_timestep_range_is_numpy_percentile_of_finite_values():
    rng = np.random.default_rng(1)
    data = rng.normal(size=(6, 7, 8)).astype(np.float32)
    data[0, 0, :3] = np.nan
    lo, hi = resolve_range({"mode": "timestep", "percentiles": [2, 97]}, "f", data=data)
    fin = data[np.isfinite(data)]
    assert (lo, hi) == pytest.approx(tuple(np.percentile(fin, [2, 97])))


def test_timestep_range_log_scale_uses_positive_values():
    data = np.array([-5.0, 0.0, 10.0, 100.0, 1000.0], np.float32).reshape(1, 1, 5)
    lo, hi = resolve_range({"mode": "timestep", "percentiles": [0, 100]}, "prs", scale="log10", data=data)
    assert (lo, hi) == (10.0, 1000.0)
    with pytest.raises(RangeError, match="no positive values"):
        resolve_range({"mode": "timestep"}, "prs", scale="log10", data=-np.ones((1, 1, 2)))


def test_constant_field_range_is_widened_not_degenerate():
    lo, hi = resolve_range({"mode": "timestep"}, "v03", data=np.zeros((2, 2, 2), np.float32))
    assert lo == 0.0 and hi > lo


def test_global_range_from_stats_table_and_missing_stats():
    st = {"percentiles": {"1": 0.5, "99": 7.0}, "percentiles_positive": {"1": 0.6, "99": 7.0}}
    assert resolve_range({"mode": "global", "percentiles": [1, 99]}, "f", stats=st) == (0.5, 7.0)
    assert resolve_range({"mode": "global", "percentiles": [1, 99]}, "f", scale="log10", stats=st) == (0.6, 7.0)
    with pytest.raises(RangeError, match="needs the run's stats"):
        resolve_range({"mode": "global"}, "f")


def test_percentile_from_histogram_within_one_bin():
    rng = np.random.default_rng(2)
    x = rng.gamma(2.0, size=20000)
    counts, edges = np.histogram(x, bins=512)
    for q in (0.5, 10, 50, 90, 99.5):
        assert abs(percentile_from_histogram(counts, edges, q) - np.percentile(x, q)) <= edges[1] - edges[0]


def test_rescale_keeps_features_at_the_same_fraction_of_the_range():
    tf = {"range": [0.0, 10.0], "opacity": [[0.0, 0.0], [7.0, 0.5], [10.0, 1.0]],
          "primitives": [{"type": "gaussian", "center": 5.0, "width": 1.0, "height": 0.3}]}
    out = rescale_transfer(tf, (100.0, 300.0))
    assert out["range"] == [100.0, 300.0]
    assert out["opacity"] == [[100.0, 0.0], [240.0, 0.5], [300.0, 1.0]]
    assert out["primitives"][0]["center"] == pytest.approx(200.0)
    assert out["primitives"][0]["width"] == pytest.approx(20.0)
    assert tf["range"] == [0.0, 10.0]  # not modified
    assert rescale_transfer(tf, (100.0, 300.0), rescale=False)["opacity"] == tf["opacity"]


def test_rescale_in_log10_scale_is_affine_in_decades():
    tf = {"range": [1e4, 1e8], "scale": "log10",
          "primitives": [{"type": "gaussian", "center": 1e6, "width": 0.5, "height": 0.1}]}
    out = rescale_transfer(tf, (1e2, 1e10))  # 4 decades -> 8 decades
    assert math.log10(out["primitives"][0]["center"]) == pytest.approx(6.0)  # mid stays mid
    assert out["primitives"][0]["width"] == pytest.approx(1.0)


def test_apply_ranges_reports_what_was_used():
    ts = _ts({"tev": np.linspace(0, 1, 64, dtype=np.float32).reshape(4, 4, 4)})
    scene = {"fields": ["tev"], "transfer": {"tev": {"range": [0, 2], "opacity": [[0, 0], [2, 1]]}}}
    out, used = apply_ranges(scene, {"tev": {"mode": "timestep", "percentiles": [0, 100]}}, timestep=ts)
    assert used["tev"] == [0.0, 1.0]
    assert out["transfer"]["tev"]["opacity"] == [[0.0, 0], [1.0, 1]]
    with pytest.raises(RangeError, match="no transfer entry for field 'v02'"):
        apply_ranges(scene, {"v02": {"mode": "fixed", "range": [0, 1]}})


# ----------------------------------------------------------------------------- resample

def test_crop_snaps_outwards_to_grid_points():
    grid = Grid((10, 10, 10), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    sz, sy, sx = crop_indices(grid, [2.5, 4.5, 0.0, 9.0, 3.0, 3.0 + 1e-12 + 1.0])
    assert (sx.start, sx.stop) == (2, 6)
    assert (sy.start, sy.stop) == (0, 10)
    assert (sz.start, sz.stop) == (3, 5)
    data = np.arange(1000, dtype=np.float32).reshape(10, 10, 10)
    out = crop(_ts({"f": data}, grid), [2.5, 4.5, 0.0, 9.0, 3.0, 4.0])
    assert out.grid.origin == (2.0, 0.0, 3.0) and out.grid.dims == (4, 10, 2)
    assert np.array_equal(out["f"].data, data[3:5, 0:10, 2:6])
    with pytest.raises(ValueError, match="does not overlap"):
        crop_indices(grid, [20, 30, 0, 1, 0, 1])
    with pytest.raises(ValueError, match="not increasing"):
        crop_indices(grid, [3, 2, 0, 1, 0, 1])


def test_stride_downsampling():
    data = np.random.default_rng(0).random((7, 8, 9)).astype(np.float32)
    ts = _ts({"f": data})
    out = downsample(ts, 2, method="stride")
    assert out.grid.dims == (5, 4, 4)
    assert out.grid.spacing == (2.0, 4.0, 8.0) and out.grid.origin == ts.grid.origin
    assert np.array_equal(out["f"].data, data[::2, ::2, ::2])


def test_box_downsampling_against_naive_mean():
    data = np.random.default_rng(0).random((7, 8, 9)).astype(np.float32)
    data[0, 0, 0] = np.nan
    data[4:6, 2:4, 0:2] = np.nan  # a whole block
    out = downsample(_ts({"f": data}), 2, method="box")
    assert out.grid.dims == (4, 4, 3)
    assert out.grid.origin == (0.5, 1.0, 2.0)  # block centres (spacing 1, 2, 4)
    want = np.empty((3, 4, 4))
    for k in range(3):
        for j in range(4):
            for i in range(4):
                block = data[2 * k:2 * k + 2, 2 * j:2 * j + 2, 2 * i:2 * i + 2].astype(np.float64)
                fin = block[np.isfinite(block)]
                want[k, j, i] = fin.mean() if fin.size else np.nan
    assert np.allclose(out["f"].data, want, equal_nan=True, atol=1e-6)
    assert np.isnan(out["f"].data[2, 1, 0])


def test_downsample_errors():
    ts = _ts({"f": np.zeros((2, 2, 2), np.float32)})
    with pytest.raises(ValueError, match="at least 3 points"):
        downsample(ts, 3, method="box")
    with pytest.raises(ValueError, match="'median'"):
        downsample(ts, 2, method="median")
    assert downsample(ts, 1) is ts


# ----------------------------------------------------------------------------- convert + stats

def _write_entries(tmp_path, n=3):
    from volpipe.io import write_vti
    from volpipe.workflow.stages import convert_timestep
    rng = np.random.default_rng(5)
    grid = Grid((6, 5, 4), (-1.0, 0.0, 2.0), (0.5, 1.0, 2.0))
    entries, raw = [], []
    for t in range(n):
        prs = rng.lognormal(10 + t, 1.0, size=grid.shape).astype(np.float32)
        v02 = rng.random(grid.shape).astype(np.float32) - 0.2
        ts = Timestep({"prs": Volume(prs, grid, name="prs"), "v02": Volume(v02, grid, name="v02"),
                       "tev": Volume(np.zeros(grid.shape, np.float32), grid, name="tev")},
                      timestep=t * 100, run="yA31")
        src = tmp_path / f"pv_insitu_6x5x4_{t * 100:05d}.vti"
        write_vti(ts, src)
        entry = tmp_path / "store" / f"{t * 100:05d}"
        convert_timestep(src, entry, fields=["prs", "v02"], run="yA31", timestep=t * 100)
        entries.append(entry)
        raw.append({"prs": prs, "v02": v02})
    return entries, raw


def test_convert_keeps_only_the_fields_asked_for(tmp_path):
    from volpipe.io import read_store
    entries, raw = _write_entries(tmp_path, n=1)
    ts = read_store(entries[0])
    assert sorted(ts.names) == ["prs", "v02"]
    assert np.array_equal(ts["prs"].data, raw[0]["prs"])
    assert ts.timestep == 0 and ts.run == "yA31"


def test_convert_with_crop_and_downsample(tmp_path):
    from volpipe.io import read_store, write_vti
    from volpipe.workflow.stages import convert_timestep
    grid = Grid((8, 8, 8), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    data = np.arange(512, dtype=np.float32).reshape(8, 8, 8)
    write_vti(Timestep({"f": Volume(data, grid, name="f")}), tmp_path / "a_00001.vti")
    convert_timestep(tmp_path / "a_00001.vti", tmp_path / "e", fields=["f"],
                     crop=[2, 7, 0, 7, 0, 3], downsample=2, method="stride")
    ts = read_store(tmp_path / "e")
    assert np.array_equal(ts["f"].data, data[0:4, 0:8, 2:8][::2, ::2, ::2])
    assert ts.grid.origin == (2.0, 0.0, 0.0) and ts.grid.spacing == (2.0, 2.0, 2.0)


def test_pooled_stats_against_numpy(tmp_path):
    from volpipe.workflow.stages import run_stats
    entries, raw = _write_entries(tmp_path)
    out = tmp_path / "stats.json"
    res = run_stats(entries, out, fields=["prs", "v02"], percentiles=[0, 1, 50, 99, 100], bins=4096)
    assert json.loads(out.read_text()) == json.loads(json.dumps(res))
    assert res["timesteps"] == [0, 100, 200]
    for f in ("prs", "v02"):
        pooled = np.concatenate([r[f].ravel() for r in raw]).astype(np.float64)
        fs = res["fields"][f]
        assert fs["min"] == pytest.approx(pooled.min()) and fs["max"] == pytest.approx(pooled.max())
        assert fs["mean"] == pytest.approx(pooled.mean(), rel=1e-5)
        assert fs["finite"] == pooled.size
        # The histogram percentile lies in the bin of the target rank: within one bin width
        # of the order statistics that bracket it (np.percentile interpolates between them).
        srt = np.sort(pooled)
        width = (pooled.max() - pooled.min()) / 4096
        for q in (1, 50, 99):
            r = q / 100 * (srt.size - 1)
            lo, hi = srt[max(0, math.floor(r) - 1)], srt[min(srt.size - 1, math.ceil(r) + 1)]
            assert lo - width <= fs["percentiles"][f"{q:g}"] <= hi + width
        pos = np.sort(pooled[pooled > 0])
        ratio = 10 ** ((math.log10(pos.max()) - math.log10(pos.min())) / 4096)
        for q in (1, 50, 99):
            r = q / 100 * (pos.size - 1)
            lo, hi = pos[max(0, math.floor(r) - 1)], pos[min(pos.size - 1, math.ceil(r) + 1)]
            assert lo / ratio <= fs["percentiles_positive"][f"{q:g}"] <= hi * ratio
        assert len(fs["per_timestep"]) == 3
        assert sum(fs["histogram"]["counts"]) == pooled.size


def test_gradient_stats_against_numpy(tmp_path):
    from volpipe.workflow.stages import gradient_stats
    entries, raw = _write_entries(tmp_path, n=1)
    res = gradient_stats(entries[0], "prs", tmp_path / "g.json", bins=16)
    f = raw[0]["prs"].astype(np.float64)
    gz, gy, gx = np.gradient(f, 2.0, 1.0, 0.5)  # spacing (x, y, z) = (0.5, 1, 2)
    mag = np.sqrt(gx ** 2 + gy ** 2 + gz ** 2)
    assert res["max"] == pytest.approx(mag.max(), rel=1e-4)
    assert res["percentiles"]["50"] == pytest.approx(np.percentile(mag, 50), rel=1e-4)
    h = np.asarray(res["histogram2d"]["counts"])
    assert h.shape == (16, 16) and h.sum() == f.size
    assert json.loads((tmp_path / "g.json").read_text())["finite"] == f.size


# ----------------------------------------------------------------------------- planning

def _cfg(tmp_path, **scene_extra):
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    return load_config({
        "runs": {"yA31": {"source": "synth", "synth": {"resolution": 16, "timesteps": 5}}},
        "scenes": {"w": {"file": str(root / "configs/scenes/water_asteroid.yaml"), **scene_extra},
                   "t": {"file": str(root / "configs/scenes/temperature_mip.yaml")}},
        "data_dir": str(tmp_path / "data"), "reports_dir": str(tmp_path / "rep")})


def test_selection_forms(tmp_path):
    ids = [0, 10, 20, 30, 40, 50, 60]
    assert plan._select(ids, {}, where="x") == ids
    assert plan._select(ids, {"ids": [50, 10]}, where="x") == [10, 50]
    assert plan._select(ids, {"first": 15, "last": 55, "stride": 2}, where="x") == [20, 40]
    assert plan._select(ids, {"count": 3}, where="x") == [0, 30, 60]


def test_selection_errors_name_the_key_the_value_and_what_was_expected(tmp_path):
    # The one error style (volpipe/errors.py): '<key>: got <value>, expected <what>'.
    ids = [0, 10, 20, 30, 40, 50, 60]
    with pytest.raises(ConfigError) as e:
        plan._select(ids, {"ids": [15]}, where="scenes.w.timesteps")
    assert str(e.value) == ("scenes.w.timesteps.ids: got timestep id(s) [15] that are not "
                            "available, expected ids from [0, 10, 20, 30, 40, 50, 60]")
    with pytest.raises(ConfigError) as e:
        plan._select(ids, {"first": 61}, where="x")
    assert str(e.value) == ("x: got {'first': 61}, which keeps none of the 7 available "
                            "timesteps (ids 0..60), expected a selection that keeps at least one")
    with pytest.raises(ConfigError, match=r"^x: got 'ids' together with \['count'\], expected "):
        plan._select(ids, {"ids": [10], "count": 2}, where="x")
    with pytest.raises(ConfigError, match=r"^x: got 'ids' together with \['stride'\]"):
        plan._select(ids, {"ids": [10], "stride": 2}, where="x")
    # A files run whose pattern matches nothing names the run's key and the pattern.
    cfg = {"runs": {"r": {"source": "files", "dir": str(tmp_path), "pattern": "none_*.vti"}}}
    with pytest.raises(ConfigError, match=r"^runs\.r: got dir/pattern '.*none_\*\.vti', which "
                                          r"matches no file, expected timestep files like "):
        plan.run_ids(cfg, "r")
    # A compared timestep the scene does not render names the compare key.
    a = _cfg(tmp_path, timesteps={"ids": [0, 12494]}, compare={"timesteps": [24989]})
    with pytest.raises(ConfigError) as e:
        plan.compare_ids(a, "w", "yA31")
    assert str(e.value) == ("scenes.w.compare.timesteps: got timesteps [24989] that scene 'w' "
                            "does not render for run 'yA31', expected some of [0, 12494]")


def test_label_format_errors_name_the_config_key():
    from types import SimpleNamespace

    from volpipe.workflow import rulefuncs

    class Frames(list):  # Snakemake's InputFiles: a list with named entries
        def keys(self):
            return []

    w = SimpleNamespace(run="r", scene="s")
    good = rulefuncs.labels({"animate": {"label": "{scene} {run} t={timestep} c{camera}"}}, "animate")
    assert good(w, Frames(["f/00010.png", "f/00020_c003.png"])) == \
        '["s r t=10 c0", "s r t=20 c3"]'
    bad = rulefuncs.labels({"animate": {"label": "{run} {nope}"}}, "animate")
    with pytest.raises(ConfigError, match=r"^animate\.label: got '\{run\} \{nope\}', which "
                                          r"cannot be formatted \(KeyError\('nope'\)\), expected "):
        bad(w, Frames(["f/00010.png"]))


def test_job_specs_change_only_for_the_edited_scene(tmp_path):
    a = _cfg(tmp_path)
    b = _cfg(tmp_path, set={"render.step": 0.25})
    ids = plan.run_ids(a, "yA31")
    assert ids == [0, 12494, 24989, 37484, 49978]
    for t in ids:
        assert plan.job_spec(a, "t", "yA31", t)["hash"] == plan.job_spec(b, "t", "yA31", t)["hash"]
        assert plan.job_spec(a, "w", "yA31", t)["hash"] != plan.job_spec(b, "w", "yA31", t)["hash"]


def test_keyframed_camera_per_timestep(tmp_path):
    kf = {"keys": [{"timestep": 20000, "set": {"camera.azimuth": 0}},
                   {"timestep": 30000, "set": {"camera.azimuth": 90}}]}
    a = _cfg(tmp_path, keyframes=kf)
    specs = {t: plan.job_spec(a, "w", "yA31", t) for t in plan.run_ids(a, "yA31")}
    assert specs[0]["scene"]["camera"]["azimuth"] == 0
    assert specs[24989]["scene"]["camera"]["azimuth"] == pytest.approx(90 * 4989 / 10000)
    assert specs[49978]["scene"]["camera"]["azimuth"] == 90
    assert specs[0]["scene"] == specs[12494]["scene"]  # held before the first key


def test_gradient_fields_only_for_shaded_or_gradient_tfs(tmp_path):
    cfg = _cfg(tmp_path)
    assert plan.gradient_fields(cfg, "w") == [] and plan.gradient_fields_for_run(cfg, "yA31") == []
    cfg = _cfg(tmp_path, set={"shading.model": "phong"})
    assert plan.gradient_fields(cfg, "w") == ["v02", "v03"] and plan.gradient_fields(cfg, "t") == []
    cfg = _cfg(tmp_path, set={"shading.model": "none"})
    assert plan.gradient_fields(cfg, "w") == []


def test_fields_and_resources(tmp_path):
    cfg = _cfg(tmp_path)
    assert plan.fields_for_run(cfg, "yA31") == ["v02", "v03", "tev"]
    assert plan.store_variant(cfg) == "full"
    cfg["convert"]["downsample"] = 2
    assert plan.store_variant(cfg) == "ds2-stride"
    assert plan.grid_points(cfg, "yA31") == (8 ** 3, 16 ** 3)
    cfg["resources"]["mem_min_mb"] = 64
    cfg["resources"]["mem_factor"] = 1.0
    small = plan.mem_mb_render(cfg, "w", "yA31")
    cfg["scenes"]["w"]["set"] = {"image.width": 4096, "image.height": 4096}
    assert plan.mem_mb_render(cfg, "w", "yA31") - small == pytest.approx(
        4 * 6 * (4096 * 4096 - 512 * 512) / 2 ** 20, abs=2)
    # gradients: 57 B per stored point (8³ after downsampling) plus 200 MB, at least the minimum
    assert plan.mem_mb_gradients(cfg, "yA31") == math.ceil((57 * 8 ** 3 + 200e6) / 2 ** 20)
    cfg["runs"]["yA31"]["synth"]["resolution"] = 300
    cfg["convert"]["downsample"] = 1
    cfg["resources"]["mem_factor"] = 2.0
    # above the 2.24 GB peak RSS measured for one 300³ field (docs/workflow.md, contest scale)
    assert plan.mem_mb_gradients(cfg, "yA31") > 2242


# ----------------------------------------------------------------------------- compare planning

def test_compare_timestep_selection_and_scene_overrides(tmp_path):
    cfg = _cfg(tmp_path)
    ids = plan.run_ids(cfg, "yA31")                       # [0, 12494, 24989, 37484, 49978]
    assert plan.compare_ids(cfg, "w", "yA31") == [24989]  # default: the middle one
    for sel, want in (("first", [0]), ("last", [49978]), ("all", ids), ([12494, 49978], [12494, 49978])):
        c = _cfg(tmp_path)
        c["compare"]["timesteps"] = sel
        assert plan.compare_ids(c, "w", "yA31") == want
    c = _cfg(tmp_path, compare={"timesteps": "last", "mappers": ["smart"]})
    assert plan.compare_ids(c, "w", "yA31") == [49978] and plan.compare_ids(c, "t", "yA31") == [24989]
    assert plan.compare_settings(c, "w")["mappers"] == ["smart"]
    assert plan.compare_settings(c, "t")["mappers"] == ["gpu", "fixed_point"]
    c = _cfg(tmp_path, compare={"enabled": False})
    assert plan.compare_ids(c, "w", "yA31") == [] and plan.compare_ids(c, "t", "yA31") == [24989]
    # an even number of scene timesteps: the later of the two middle ones
    c = _cfg(tmp_path, timesteps={"ids": [0, 12494]})
    assert plan.compare_ids(c, "w", "yA31") == [12494]
    # targets: 5 files per compared timestep and mapper
    assert len(plan.compare_targets(cfg)) == 2 * 2 * 5


def test_compare_timesteps_must_be_rendered(tmp_path):
    c = _cfg(tmp_path, compare={"timesteps": [12494, 5]})
    with pytest.raises(ConfigError, match=r"^scenes\.w\.compare\.timesteps: got timesteps \[5\] that "):
        plan.compare_ids(c, "w", "yA31")
    c = _cfg(tmp_path)
    c["compare"]["timesteps"] = [7]
    with pytest.raises(ConfigError, match=r"^compare\.timesteps: got timesteps \[7\] .*expected some of"):
        plan.compare_ids(c, "t", "yA31")


@pytest.mark.parametrize("edit, expect", [
    ({"compare": {"timesteps": "mid"}}, r"compare\.timesteps.*'mid'"),
    ({"compare": {"mappers": ["vtk"]}}, r"compare\.mappers\[0\].*'vtk'.*\['gpu', 'fixed_point', 'smart'\]"),
    ({"compare": {"mappers": []}}, r"compare\.mappers"),
    ({"compare": {"repeats": 0}}, r"compare\.repeats"),
    ({"report": {"embed": "yes"}}, r"report\.embed.*'yes'.*boolean"),
    ({"gradients": {"cache": 1}}, r"gradients\.cache"),
])
def test_compare_report_gradient_config_errors(tmp_path, edit, expect):
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    d = {"runs": {"yA31": {"source": "synth", "synth": {"resolution": 16, "timesteps": 5}}},
         "scenes": {"w": {"file": str(root / "configs/scenes/water_asteroid.yaml")}}, **edit}
    with pytest.raises(ConfigError, match=expect):
        load_config(d)


def test_gradient_cache_written_atomically_and_equal_to_gradient(tmp_path):
    from volpipe.render.gradient import gradient
    from volpipe.io import read_store
    from volpipe.workflow.stages import gradient_stats, load_gradient_cache
    entries, raw = _write_entries(tmp_path, n=1)
    cache = tmp_path / "prs.grad.npy"
    res = gradient_stats(entries[0], "prs", tmp_path / "g.json", bins=8, cache_out=cache)
    vol = read_store(entries[0], fields=["prs"])["prs"]
    g = load_gradient_cache(cache, vol)
    assert isinstance(g, np.memmap) and g.dtype == np.float32
    np.testing.assert_array_equal(g, gradient(vol))
    assert res["cache"] == str(cache)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    np.save(tmp_path / "bad.npy", np.zeros((3, 2, 2, 2), np.float32))
    with pytest.raises(ValueError, match=r"bad\.npy.*shape \(3, 2, 2, 2\).*expected \(3, "):
        load_gradient_cache(tmp_path / "bad.npy", vol)


def test_cached_gradients_go_to_a_renderer_that_takes_them(tmp_path, capsys):
    """The render stage hands cached gradients over only through a ``gradients=`` keyword;
    a renderer without it computes its own (and the log says the cache was not used)."""
    from volpipe.io import read_store
    from volpipe.workflow.stages import _cached_gradients, gradient_stats
    entries, _ = _write_entries(tmp_path, n=1)
    gradient_stats(entries[0], "prs", tmp_path / "g.json", cache_out=tmp_path / "prs.grad.npy")
    ts = read_store(entries[0], fields=["prs"])

    def takes(scene, timestep, *, camera=None, gradients=None):
        pass

    def old(scene, timestep, *, camera=None):
        pass

    kw = _cached_gradients(takes, {"prs": tmp_path / "prs.grad.npy"}, ts)
    assert list(kw["gradients"]) == ["prs"] and kw["gradients"]["prs"].shape[0] == 3
    assert _cached_gradients(old, {"prs": tmp_path / "prs.grad.npy"}, ts) == {}
    assert "cached ones are not used" in capsys.readouterr().err
