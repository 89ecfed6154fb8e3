"""The explorer without a browser: state ↔ scene mapping, path refusal, bad input, API."""
from __future__ import annotations

import json
import os
import urllib.error
import urllib.request

import numpy as np
import pytest
from explore_http import get as _get, post as _post

from volpipe.explore.data import DataDir, ExploreError, histogram_1d, histogram_2d
from volpipe.explore.state import capabilities, scene_to_state, state_to_scene
from volpipe.scene import Scene
from volpipe.volume import Grid, Timestep, Volume

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")


# --------------------------------------------------------------------------- fixtures
def _ball(n=16):
    """f = 1 − r/R on a 16³ grid with anisotropic spacing (v), and a second field (w)."""
    grid = Grid((n, n, n), origin=(-1.0, -2.0, -0.5), spacing=(2.0 / (n - 1), 4.0 / (n - 1), 1.0 / (n - 1)))
    z, y, x = np.meshgrid(*(grid.origin[i] + np.arange(n) * grid.spacing[i] for i in (2, 1, 0)),
                          indexing="ij")
    r = np.sqrt(x ** 2 + (y / 2) ** 2 + (z * 2) ** 2)
    v = Volume((1 - r).astype(np.float32), grid, name="v")
    w = Volume((x + 1.5).astype(np.float32), grid, name="w")
    e = Volume(np.full(grid.shape, np.nan, np.float32), grid, name="empty")  # no finite value
    return Timestep({"v": v, "w": w, "empty": e}, timestep=7, source="ball")


@pytest.fixture(scope="module")
def datadir(tmp_path_factory):
    from volpipe.io import write
    root = tmp_path_factory.mktemp("exp")
    ts = _ball()
    for tid in (200, 30):   # written out of order: the explorer sorts by id
        write(ts, root / f"ball_16x16x16_{tid:05d}.vti")
    (root / "notes.txt").write_text("not a volume")
    return root


def _state(**layer):
    base = {"field": "v", "enabled": True, "range": [0.0, 1.0], "scale": "linear",
            "colormap": "viridis", "color": None, "opacity_mode": "points",
            "points": [[0.0, 0.0], [1.0, 0.5]], "channels": [], "levoy": [], "triangles": [],
            "extra": {}}
    base.update(layer)
    return {"timestep": 0, "camera": {"position": [0.0, 0.0, 9.0], "focal_point": [0.0, 0.0, 0.0],
                                      "view_up": [0.0, 1.0, 0.0], "view_angle": 30.0,
                                      "projection": "perspective"},
            "image": {"width": 24, "height": 20}, "render": {"mode": "composite", "step": 0.5},
            "layers": [base], "shading": {"enabled": False}}


# --------------------------------------------------------------------------- state → scene
def test_points_are_sorted_and_duplicates_keep_the_last():
    s = _state(points=[[0.8, 0.3], [0.2, 0.1], [0.8, 0.9], [0.5, 2.0]])
    d = state_to_scene(s)
    assert d["transfer"]["v"]["opacity"] == [[0.2, 0.1], [0.5, 1.0], [0.8, 0.9]]  # 2.0 clipped
    assert d["fields"] == ["v"]
    assert d["camera"]["position"] == [0.0, 0.0, 9.0]
    assert "azimuth" not in d["camera"]
    assert Scene.from_dict(d).to_dict() == d  # canonical: what Save writes is what render reads


def test_channels_map_to_gaussian_primitives_exactly():
    chans = [{"enabled": True, "mean": 0.3, "width": 0.05, "height": 0.4},
             {"enabled": False, "mean": 0.9, "width": 0.1, "height": 1.0},
             {"enabled": True, "mean": 0.7, "width": 0.1}]
    d = state_to_scene(_state(opacity_mode="channels", channels=chans))
    tf = d["transfer"]["v"]
    assert tf["opacity"] == []
    assert tf["primitives"] == [
        {"type": "gaussian", "center": 0.3, "width": 0.05, "height": 0.4},
        {"type": "gaussian", "center": 0.7, "width": 0.1, "height": 1.0}]
    # and the transfer function evaluates to the sum of the two Gaussians
    f = Scene.from_dict(d).transfer_functions(Grid((2, 2, 2)))["v"]
    v = np.linspace(0, 1, 11)
    want = 0.4 * np.exp(-0.5 * ((v - 0.3) / 0.05) ** 2) + np.exp(-0.5 * ((v - 0.7) / 0.1) ** 2)
    np.testing.assert_allclose(f.opacity_of(v), np.clip(want, 0, 1), rtol=1e-12)


def test_all_channels_off_means_no_opacity_not_the_default_ramp():
    d = state_to_scene(_state(opacity_mode="channels",
                              channels=[{"enabled": False, "mean": 0.5, "width": 0.1}]))
    f = Scene.from_dict(d).transfer_functions(Grid((2, 2, 2)))["v"]
    assert np.all(f.opacity_of(np.linspace(0, 1, 7)) == 0)


def test_layers_fields_modes_and_extras():
    s = _state()
    s["layers"].append(dict(s["layers"][0], field="w", range=[0.5, 2.5], color=[0.2, 0.3, 0.4],
                            extra={"weight": 2.0, "color_field": "v", "color_range": [0, 1]}))
    s["layers"].append(dict(s["layers"][0], field="u", enabled=False))  # off: ignored
    s["render"] = {"mode": "mip", "step": 0.25, "isovalue": 0.3}
    d = state_to_scene(s, available_fields=["v", "w"])
    assert d["fields"] == ["v", "w"]
    assert d["transfer"]["w"]["weight"] == 2.0 and d["transfer"]["w"]["color"] == [0.2, 0.3, 0.4]
    assert d["render"]["mode"] == "mip" and d["render"]["isovalue"] is None  # stale isovalue dropped
    s["render"] = {"mode": "isosurface", "isovalue": 0.3}
    assert state_to_scene(s)["render"]["isovalue"] == 0.3


def test_2d_and_shading_only_where_the_schema_has_them():
    from volpipe.scene import load_schema
    s = _state(levoy=[{"value": 0.5, "radius": 1.0}],
               triangles=[{"value": 0.5, "width": 0.1, "gradient": 1.0}])
    s["shading"] = {"enabled": True, "model": "blinn-phong", "ambient": 0.2}
    d = state_to_scene(s, caps={"shading": False, "tf2d": False})
    assert d.get("shading", {}).get("model", "none") == "none"
    assert not d["transfer"]["v"].get("levoy") and not d["transfer"]["v"].get("triangles")
    caps = capabilities()
    schema = load_schema()
    entry = schema["properties"]["transfer"]["additionalProperties"]["properties"]
    assert caps["shading"] == ("shading" in schema["properties"])
    assert caps["tf2d"] == ("levoy" in entry and "triangles" in entry)
    if caps["shading"] and caps["tf2d"]:
        d = state_to_scene(s)
        assert d["shading"]["model"] == "blinn-phong" and d["shading"]["ambient"] == 0.2
        assert d["transfer"]["v"]["levoy"] == [{"value": 0.5, "radius": 1.0}]
        assert d["transfer"]["v"]["triangles"][0]["gradient"] == 1.0
        # and back: the UI state holds them again
        st = scene_to_state(Scene.from_dict(d), Grid((4, 4, 4)))
        assert st["shading"]["enabled"] and st["shading"]["model"] == "blinn-phong"
        assert state_to_scene(st)["transfer"] == d["transfer"]
        s["shading"]["enabled"] = False
        assert state_to_scene(s)["shading"]["model"] == "none"


@pytest.mark.parametrize("layer, state, match", [
    ({"range": [1.0, 0.0]}, {}, r"range: lo 1 >= hi 0"),
    ({"range": [0.5, 0.5]}, {}, r"lo 0.5 >= hi 0.5"),
    ({"range": [0.0, float("nan")]}, {}, r"range hi: got nan, expected a finite number"),
    ({"range": ["a", 1]}, {}, r"range lo: got 'a', expected a number"),
    ({"range": [0.0, 1.0], "scale": "log10"}, {}, r"lo 0 <= 0 with log10"),
    ({"scale": "sqrt"}, {}, r"scale: got 'sqrt'"),
    ({"field": ""}, {}, r"no field chosen"),
    ({"field": "nope"}, {}, r"field 'nope' is not in this timestep"),
    ({"points": [[0.1]]}, {}, r"points\[0\]: got \[0.1\], expected \[value, opacity\]"),
    ({"opacity_mode": "curves"}, {}, r"opacity_mode: got 'curves'"),
    ({"opacity_mode": "channels", "channels": [{"mean": 0.5, "width": 0}]}, {}, r"width: got 0"),
    ({"colormap": "no-such-map"}, {}, r"colormap"),
    ({"extra": {"bogus": 1}}, {}, r"unknown key\(s\) \['bogus'\]"),
    ({}, {"layers": []}, r"layers: none"),
    ({"enabled": False}, {}, r"all layers are switched off"),
    ({}, {"render": {"mode": "isosurface"}}, r"isosurface mode needs an isovalue"),
    ({}, {"render": {"mode": "xray"}}, r"render.mode: got 'xray'"),
    ({}, {"camera": {"position": [0, 5, 0], "focal_point": [0, 0, 0], "view_up": [0, 1, 0]}},
     r"view_up.*parallel"),
    ({}, {"image": {"width": 0}}, r"image.width: got 0"),
])
def test_bad_ui_input_is_a_clear_message(layer, state, match):
    s = _state(**layer)
    s.update(state)
    with pytest.raises(ExploreError, match=match):
        state_to_scene(s, available_fields=["v", "w"])


def test_duplicate_field_layers_are_refused():
    s = _state()
    s["layers"].append(dict(s["layers"][0]))
    with pytest.raises(ExploreError, match="already has a layer"):
        state_to_scene(s)


# --------------------------------------------------------------------------- scene → state → scene
def test_round_trip_renders_the_same_image():
    """An orbit scene, through the UI state and back (explicit camera), renders the same pixels."""
    from volpipe.render import render
    ts = _ball()
    scene = Scene.from_dict({
        "fields": ["v", "w"],
        "camera": {"azimuth": 35, "elevation": 20, "distance": 3.0},
        "image": {"width": 24, "height": 18}, "render": {"step": 0.5, "jitter": True, "seed": 3},
        "transfer": {"v": {"range": [0, 1], "opacity": [[0, 0], [1, 0.4]], "colormap": "magma"},
                     "w": {"range": [0.5, 2.5], "primitives": [{"type": "gaussian", "center": 1.5,
                                                                  "width": 0.2, "height": 0.3}],
                           "color": [0.1, 0.5, 0.9]}}})
    st = scene_to_state(scene, ts.grid)
    assert st["layers"][1]["opacity_mode"] == "channels"
    assert st["camera"]["position"] is not None
    back = Scene.from_dict(state_to_scene(st))
    assert back.transfer == scene.transfer
    a, b = render(scene, ts).rgba, render(back, ts).rgba
    assert a.max() > 0.05
    np.testing.assert_allclose(b, a, rtol=0, atol=2e-6)  # orbit → explicit camera: same rays


def test_scene_primitives_of_other_kinds_survive_the_round_trip():
    scene = Scene.from_dict({"fields": ["v"], "transfer": {"v": {
        "range": [0, 1], "opacity": [[0, 0], [1, 0.2]], "opacity_unit": 0.5,
        "primitives": [{"type": "step", "at": 0.5, "height": 0.1}]}}})
    st = scene_to_state(scene, Grid((4, 4, 4)))
    assert st["layers"][0]["opacity_mode"] == "points"
    assert Scene.from_dict(state_to_scene(st)).transfer == scene.transfer


# --------------------------------------------------------------------------- data directory
def test_datadir_orders_by_timestep_id_and_skips_other_files(datadir):
    d = DataDir(datadir)
    assert [t["id"] for t in d.timestep_labels()] == [30, 200]
    assert d.fields(0) == ["v", "w", "empty"]
    ts = d.load(1, ["w"])
    assert ts.names == ["w"] and ts.timestep == 200
    with pytest.raises(ExploreError, match=r"timestep: got 2, expected an index 0..1"):
        d.load(2, ["v"])
    with pytest.raises(ExploreError, match=r"\['zz'\] not in ball_16x16x16_00030.vti"):
        d.load(0, ["zz"])


def test_datadir_of_a_file_and_of_an_empty_directory(datadir, tmp_path):
    d = DataDir(datadir / "ball_16x16x16_00030.vti")
    assert d.root == datadir.resolve() and len(d) == 1
    with pytest.raises(ExploreError, match="holds no volume files"):
        DataDir(tmp_path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        DataDir(tmp_path / "missing")


def test_paths_outside_the_data_directory_are_refused(datadir, tmp_path):
    d = DataDir(datadir)
    assert d.safe_path("scenes/a.yaml") == datadir.resolve() / "scenes" / "a.yaml"
    assert d.safe_path(str(datadir / "b.yml")).name == "b.yml"
    for bad in ("../a.yaml", "scenes/../../a.yaml", "/etc/a.yaml", str(tmp_path / "a.yaml"), "~/a.yaml"):
        with pytest.raises(ExploreError, match="outside the data directory"):
            d.safe_path(bad)
    link = datadir / "out"
    if not link.exists():
        os.symlink(tmp_path, link)
    with pytest.raises(ExploreError, match="outside the data directory"):
        d.safe_path("out/a.yaml")   # a link that leads out
    with pytest.raises(ExploreError, match=r"suffix '.txt'"):
        d.safe_path("notes.txt")
    with pytest.raises(ExploreError, match="expected a file name"):
        d.safe_path("")
    with pytest.raises(ExploreError, match="not found"):
        d.safe_path("missing.yaml", must_exist=True)


# --------------------------------------------------------------------------- histograms
def test_histogram_1d_counts_and_messages():
    a = np.array([0.0, 0.1, 0.1, 1.0, np.nan, np.inf, -np.inf], np.float32)
    h = histogram_1d(a, bins=10)
    assert sum(h["counts"]) == 4 == h["finite"] and h["total"] == 7
    assert h["counts"][0] == 1 and h["counts"][1] == 2 and h["counts"][-1] == 1
    np.testing.assert_allclose(h["log_counts"], np.log10(1 + np.array(h["counts"])))
    lg = histogram_1d(np.array([1e-3, 1e-2, 1e-2, 0.0, -1.0]), scale="log10", bins=2)
    assert lg["counts"] == [1, 2] and lg["edges"][0] == pytest.approx(1e-3) and lg["positive_min"] == 1e-3
    sub = histogram_1d(a, bins=4, value_range=(0.0, 0.2))  # the TF's range: 1.0 is outside
    assert sub["counts"] == [1, 0, 2, 0] and sub["edges"][-1] == pytest.approx(0.2)
    assert sub["min"] == 0.0 and sub["max"] == 1.0  # the data's own range is still reported
    lgs = histogram_1d(np.array([1e-3, 1e-2, 1e-2, 1.0]), scale="log10", bins=2, value_range=(1e-3, 0.1))
    assert lgs["counts"] == [1, 2]
    for bad, msg in (((1.0, 0.0), "expected finite lo < hi"), (("a", 1), "expected \\[lo, hi\\]")):
        with pytest.raises(ExploreError, match=msg):
            histogram_1d(a, value_range=bad)
    with pytest.raises(ExploreError, match="lo 0 <= 0 with log10"):
        histogram_1d(a, scale="log10", value_range=(0, 1))
    assert "no finite values" in histogram_1d(np.full(5, np.nan))["message"]
    assert "constant" in histogram_1d(np.full(5, 2.0))["message"]
    assert "no values > 0" in histogram_1d(np.array([-1.0, 0.0]), scale="log10")["message"]
    with pytest.raises(ExploreError, match="scale: got 'ln'"):
        histogram_1d(a, scale="ln")


def test_histogram_2d_of_a_ramp_has_the_known_gradient():
    """f = 3 x (world units): |∇f| = 3 everywhere, values uniform over the x range."""
    n = 12
    grid = Grid((n, n, n), spacing=(0.5, 1.0, 2.0))
    x = np.arange(n) * 0.5
    vol = Volume(np.broadcast_to(3 * x, (n, n, n)).astype(np.float32), grid, name="ramp")
    h = histogram_2d(vol, bins=8)
    counts = 10 ** np.array(h["log_counts"]) - 1
    assert counts.sum() == pytest.approx(n ** 3, rel=1e-3)
    ge = np.array(h["gradient_edges"])
    col = np.searchsorted(ge, 3.0, side="right") - 1
    col = min(col, len(ge) - 2)
    assert counts[:, col].sum() == pytest.approx(n ** 3, rel=1e-3)  # every point at |∇f| = 3
    assert h["value_edges"][0] == 0.0 and h["value_edges"][-1] == pytest.approx(3 * x[-1])


# --------------------------------------------------------------------------- HTTP + WebSocket
@pytest.fixture(scope="module")
def server(datadir):
    from volpipe.explore.app import Explorer, ExplorerServer
    ex = Explorer(datadir)
    with ExplorerServer(ex) as srv:
        yield srv, ex


def test_api_info_histogram_and_errors(server):
    srv, ex = server
    code, info = _get(srv, "/api/info")
    assert code == 200 and info["fields"] == ["v", "w", "empty"] and len(info["timesteps"]) == 2
    assert "volpipe:water" in info["colormaps"] and len(info["colormaps"]["viridis"]) == 64
    assert info["state"]["layers"][0]["field"] == "v"
    code, h = _get(srv, "/api/histogram?timestep=1&field=w")
    assert code == 200 and sum(h["counts"]) == 16 ** 3
    code, h = _get(srv, "/api/histogram?timestep=0&field=empty")
    assert code == 200 and h["counts"] == [] and "no finite values" in h["message"]
    code, h = _get(srv, "/api/histogram2d?timestep=0&field=empty")
    assert code == 200 and "no finite values" in h["message"]
    code, h = _get(srv, "/api/histogram2d?timestep=0&field=v")
    assert code == 200 and len(h["log_counts"]) == 128 and h["gradient_max"] > 0
    code, h = _get(srv, "/api/histogram?timestep=0&field=w&lo=0.5&hi=1.5")
    assert code == 200 and h["edges"][0] == 0.5 and h["edges"][-1] == 1.5
    code, err = _get(srv, "/api/histogram?timestep=0&field=w&lo=2&hi=1")
    assert code == 400 and "lo < hi" in err["error"]
    code, err = _get(srv, "/api/histogram?timestep=0&field=zz")
    assert code == 400 and "field: got 'zz'" in err["error"]
    code, err = _get(srv, "/api/histogram?timestep=x&field=v")
    assert code == 400 and "timestep: got 'x'" in err["error"]
    code, err = _post(srv, "/api/scene", {"state": _state(range=[1, 0])})
    assert code == 400 and "lo 1 >= hi 0" in err["error"]


def test_api_save_writes_yaml_render_takes_and_refuses_outside(server, datadir, tmp_path):
    srv, ex = server
    st = _state()
    code, r = _post(srv, "/api/save", {"path": "scenes/s1.yaml", "state": st})
    assert code == 200, r
    p = datadir / "scenes" / "s1.yaml"
    assert Scene.from_yaml(p).to_dict() == state_to_scene(st)
    assert r["command"].startswith("volpipe render scenes/s1.yaml ball_16x16x16_00030.vti")
    target = tmp_path / "evil.yaml"
    code, err = _post(srv, "/api/save", {"path": str(target), "state": st})
    assert code == 400 and "outside the data directory" in err["error"] and not target.exists()
    code, err = _post(srv, "/api/save", {"path": "../evil.yaml", "state": st})
    assert code == 400 and not (datadir.parent / "evil.yaml").exists()
    code, err = _post(srv, "/api/load", {"path": "/etc/passwd"})
    assert code == 400 and "outside the data directory" in err["error"]
    code, back = _post(srv, "/api/load", {"path": "scenes/s1.yaml"})
    assert code == 200
    a, b = state_to_scene(back["state"]), state_to_scene(st)
    # loading makes the camera fully explicit: parallel_scale null becomes the sphere radius
    assert b["camera"].pop("parallel_scale") is None and a["camera"].pop("parallel_scale") > 0
    assert a == b
    code, err = _post(srv, "/api/load", {"yaml": "fields: [v]\ntransfer: {v: {range: [1, 0]}}"})
    assert code == 400 and "range" in err["error"]


def test_websocket_frames_and_bad_messages(server):
    from websockets.sync.client import connect

    from volpipe.io.images import to_srgb8
    from volpipe.render import render
    srv, ex = server
    with connect(srv.url.replace("http", "ws") + f"ws?token={srv.token}", open_timeout=30) as ws:
        ws.send("not json")
        assert "bad message" in json.loads(ws.recv(timeout=30))["message"]
        ws.send(json.dumps({"type": "render", "id": 1, "state": _state(range=[1, 0])}))
        m = json.loads(ws.recv(timeout=60))
        assert m["type"] == "error" and m["id"] == 1 and "lo 1 >= hi 0" in m["message"]
        st = _state()
        ws.send(json.dumps({"type": "render", "id": 2, "interactive": True, "state": st}))
        m = json.loads(ws.recv(timeout=60))
        ws.recv(timeout=60)
        assert m["stage"] == "preview" and m["step"] >= 2.0 and m["width"] <= 24
        # an empty (all-NaN) field renders as nothing, it does not break the session
        ws.send(json.dumps({"type": "render", "id": 3, "state": _state(field="empty")}))
        m = json.loads(ws.recv(timeout=60))
        empty = ws.recv(timeout=60)
        assert m["type"] == "frame" and m["id"] == 3
        from io import BytesIO

        from PIL import Image
        assert np.all(np.asarray(Image.open(BytesIO(empty)).convert("RGB")) == 0)
        ws.send(json.dumps({"type": "render", "id": 4, "interactive": False, "state": st}))
        m = json.loads(ws.recv(timeout=60))
        png = ws.recv(timeout=60)
        assert m["stage"] == "final" and (m["width"], m["height"]) == (24, 20)
    got = np.asarray(Image.open(BytesIO(png)).convert("RGB"))
    scene = Scene.from_dict(state_to_scene(st))
    want = to_srgb8(render(scene, ex.data.load(0, ["v"])).rgba, scene.image["background"])
    assert np.array_equal(got, want)  # the final frame is exactly the batch render


def test_preview_scene_scales_size_and_coarsens_step():
    from volpipe.explore.frames import preview_scene
    d = Scene.from_dict({"fields": ["v"], "image": {"width": 400, "height": 300, "supersample": 2},
                         "render": {"step": 0.5}, "transfer": {"v": {"range": [0, 1]}}}).to_dict()
    p = preview_scene(d, 0.25)
    assert (p.image["width"], p.image["height"], p.image["supersample"]) == (100, 75, 1)
    assert p.render["step"] == 2.0
    assert preview_scene(d, 1.0, min_step=0.1).render["step"] == 0.5


def test_cli_refuses_remote_host_without_flag(datadir, capsys):
    from volpipe.cli import main
    from volpipe.explore.app import check_host
    assert main(["explore", str(datadir), "--host", "0.0.0.0"]) == 2
    assert "--allow-remote" in capsys.readouterr().err
    assert check_host("0.0.0.0", allow_remote=True) == "0.0.0.0"
    assert check_host("::1", allow_remote=False) == "::1"
    assert main(["explore", str(datadir / "missing.vti")]) == 2


def test_start_scene_must_fit_the_data(datadir, tmp_path):
    from volpipe.explore.app import Explorer
    p = tmp_path / "s.yaml"
    p.write_text("fields: [rho]\ntransfer: {rho: {range: [0, 1]}}\n")
    with pytest.raises(ExploreError, match=r"fields \['rho'\] not in ball_16x16x16_00030.vti"):
        Explorer(datadir, scene_path=p)
    p.write_text("fields: [w]\ncamera: {azimuth: 10}\ntransfer: {w: {range: [0.5, 2.5]}}\n")
    ex = Explorer(datadir, scene_path=p)
    assert ex.start["layers"][0]["field"] == "w" and ex.start["camera"]["position"] is not None


def test_measure_runs_end_to_end():
    """The frame-rate tool (docs/explore.md's numbers) on a tiny grid: it must not rot."""
    from volpipe.explore.measure import measure
    r = measure(16, frames=3, width=32)
    assert r["previews"] == 3 and r["previews_per_s"] > 0 and r["preview_step"] >= 2.0


def test_real_sample_pig8_starts_and_renders(pig8):
    """The course skeleton's AVS field (one uint8 field, 256×256×180) opens with a usable state."""
    from volpipe.explore.app import Explorer
    from volpipe.render import render
    import warnings
    with warnings.catch_warnings():  # the reader's note about the file's trailing extents
        warnings.simplefilter("ignore", UserWarning)
        ex = Explorer(pig8)
    st = ex.start
    assert ex.data.root == pig8.parent.resolve() and st["layers"][0]["field"] == "scalar"
    assert st["layers"][0]["range"] == [0.0, 255.0]  # the data's finite range
    st["image"].update(width=32, height=32)
    scene = Scene.from_dict(state_to_scene(st, available_fields=ex.data.fields(0)))
    img = render(scene, ex.data.load(0, ["scalar"])).rgba
    assert img[..., 3].max() > 0.5 and img[0, 0, 3] == 0  # the pig in the middle, empty corner
