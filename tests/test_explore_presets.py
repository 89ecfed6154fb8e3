"""The explorer's ParaView presets: load into a layer, save a layer, paths confined to the data
directory, and a loaded scene's preset files inlined into the state (same colours)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from explore_http import post as _post

from volpipe.explore.state import scene_to_state, state_to_scene
from volpipe.render.transfer import TransferFunction
from volpipe.scene import Scene
from volpipe.volume import Grid, Timestep, Volume

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

PRESETS = [
    {"Name": "Cool to Warm", "ColorSpace": "Diverging", "NanColor": [1, 1, 0],
     "RGBPoints": [-1, 0.23137254902, 0.298039215686, 0.752941176471,
                   0, 0.865, 0.865, 0.865, 1, 0.705882352941, 0.0156862745098, 0.149019607843],
     "Points": [-1, 0, 0.5, 0, 1, 0.8, 0.5, 0]},
    {"Name": "Sharp", "ColorSpace": "Lab", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1],
     "Points": [0, 0, 0.3, 0.5, 1, 1, 0.5, 0]},
]


@pytest.fixture(scope="module")
def datadir(tmp_path_factory):
    from volpipe.io import write
    root = tmp_path_factory.mktemp("expp")
    g = Grid((8, 8, 8), spacing=(0.25, 0.25, 0.25))
    v = np.linspace(0, 1, 8 ** 3, dtype=np.float32).reshape(g.shape)
    write(Timestep({"v": Volume(v, g, name="v")}, timestep=3, source="ramp"),
          root / "ramp_8x8x8_00003.vti")
    (root / "presets.json").write_text(json.dumps(PRESETS))
    return root


@pytest.fixture(scope="module")
def server(datadir):
    from volpipe.explore.app import Explorer, ExplorerServer
    ex = Explorer(datadir)
    with ExplorerServer(ex) as srv:
        yield srv, ex


def _state(layer):
    return {"timestep": 0, "camera": {"position": [0.0, 0.0, 9.0], "focal_point": [0.0, 0.0, 0.0],
                                      "view_up": [0.0, 1.0, 0.0], "view_angle": 30.0,
                                      "projection": "perspective"},
            "image": {"width": 16, "height": 16}, "render": {"mode": "composite", "step": 0.5},
            "layers": [layer], "shading": {"enabled": False}}


LAYER = {"field": "v", "enabled": True, "range": [0.2, 0.9], "scale": "linear",
         "colormap": "viridis", "color": None, "opacity_mode": "points",
         "points": [[0.2, 0.0], [0.9, 0.5]], "channels": [], "levoy": [], "triangles": [], "extra": {}}


def test_list_load_and_save_a_preset(server, datadir):
    srv, ex = server
    code, r = _post(srv, "/api/preset/list", {"path": "presets.json"})
    assert code == 200 and [p["name"] for p in r["presets"]] == ["Cool to Warm", "Sharp"]
    code, r = _post(srv, "/api/preset/load", {"path": "presets.json", "name": "Cool to Warm",
                                              "layer": LAYER})
    assert code == 200, r
    layer = r["layer"]
    assert layer["colormap"]["space"] == "diverging" and layer["colormap"]["relative"] is True
    assert layer["colormap"]["nan_color"] == [1, 1, 0] and len(layer["colorbar"]) == 64
    assert layer["points"] == [[0.2, 0.0], [0.9, 0.8]]   # the preset's Points on the layer's range
    # the layer's scene has the preset's colours, rescaled onto the layer's range
    d = state_to_scene(_state(layer))
    tf = TransferFunction.from_dict(d["transfer"]["v"], key="v", default_unit=1.0)
    ref = TransferFunction(range=(0.2, 0.9), colormap={"file": str(datadir / "presets.json"),
                                                        "name": "Cool to Warm"})
    assert np.allclose(tf.bake(256)[:, :3], ref.bake(256)[:, :3], atol=1e-12)
    # uploaded text; a preset with midpoints / sharpness is sampled into editor points
    code, r = _post(srv, "/api/preset/load", {"json": json.dumps(PRESETS), "name": "Sharp",
                                              "layer": LAYER})
    assert code == 200 and "sampled at 256 values" in r["note"] and len(r["layer"]["points"]) == 256
    sharp = TransferFunction(range=(0.2, 0.9), colormap="gray",
                             opacity={"points": [[0, 0, 0.3, 0.5], [1, 1]], "relative": True})
    pts = np.array(r["layer"]["points"])
    assert np.allclose(pts[:, 1], sharp.opacity_of(pts[:, 0]), atol=1e-12)
    # save the layer as a preset into the file: a new name is added, the others kept
    code, r = _post(srv, "/api/preset/save", {"state": _state(layer), "layer": 0, "name": "mine",
                                              "path": "presets.json"})
    assert code == 200 and r["path"] == "presets.json"
    from volpipe.colormaps import read_presets
    names = [p.name for p in read_presets(datadir / "presets.json")]
    assert names == ["Cool to Warm", "Sharp", "mine"]
    back = TransferFunction(range=(0.2, 0.9), colormap={"file": str(datadir / "presets.json"),
                                                         "name": "mine"})
    assert np.abs(back.bake(1024)[:, :3] - tf.bake(1024)[:, :3]).max() < 1 / 255
    # saving again replaces it; without a path the JSON comes back for a download
    code, r = _post(srv, "/api/preset/save", {"state": _state(layer), "layer": 0, "name": "mine",
                                              "path": "presets.json"})
    assert [p.name for p in read_presets(datadir / "presets.json")] == ["Cool to Warm", "Sharp", "mine"]
    code, r = _post(srv, "/api/preset/save", {"state": _state(LAYER), "layer": 0})
    assert code == 200 and json.loads(r["json"])[0]["Name"] == "v" and "path" not in r


def test_preset_paths_stay_in_the_data_directory(server, datadir, tmp_path):
    srv, ex = server
    outside = tmp_path / "p.json"
    outside.write_text(json.dumps(PRESETS))
    for body in ({"path": str(outside), "layer": LAYER}, {"path": "../p.json", "layer": LAYER}):
        code, err = _post(srv, "/api/preset/load", body)
        assert code == 400 and "outside the data directory" in err["error"]
    code, err = _post(srv, "/api/preset/save", {"state": _state(LAYER), "path": str(outside)})
    assert code == 400 and "outside the data directory" in err["error"]
    code, err = _post(srv, "/api/preset/load", {"path": "presets.json", "name": "nope", "layer": LAYER})
    assert code == 400 and "no preset named 'nope'" in err["error"]
    # a browser state cannot name a file; a scene may, inside the data directory only
    code, err = _post(srv, "/api/scene", {"state": _state(dict(LAYER, colormap={"file": str(outside)}))})
    assert code == 400 and "file references are not taken from the browser" in err["error"]
    secret = tmp_path / "secret.txt"
    secret.write_text("do not show\n")
    yaml_text = (f"fields: [v]\ntransfer:\n  v:\n    range: [0, 1]\n    colormap: {{file: {secret}}}\n")
    code, err = _post(srv, "/api/load", {"yaml": yaml_text})
    assert code == 400 and "outside the data directory" in err["error"] and "do not show" not in err["error"]
    ok = "fields: [v]\ntransfer:\n  v:\n    range: [0, 1]\n    colormap: {file: presets.json, name: Sharp}\n"
    code, r = _post(srv, "/api/load", {"yaml": ok})
    assert code == 200 and r["state"]["layers"][0]["colormap"]["space"] == "lab"


def test_scene_with_preset_files_becomes_an_inline_state(datadir):
    d = {"fields": ["v"], "transfer": {"v": {
        "range": [1e-3, 10.0], "scale": "log10",
        "colormap": {"file": "presets.json", "name": "Cool to Warm"},
        "opacity": {"file": "presets.json", "name": "Cool to Warm"}}}}
    scene = Scene.from_dict(d, base_dir=datadir)
    state = scene_to_state(scene, Grid((8, 8, 8)))
    layer = state["layers"][0]
    assert "file" not in layer["colormap"] and layer["colormap"]["relative"] is True
    back = state_to_scene(dict(state, layers=[layer]))
    a = TransferFunction.from_dict(scene.transfer["v"], key="v", default_unit=1.0)
    b = TransferFunction.from_dict(back["transfer"]["v"], key="v", default_unit=1.0)
    assert np.allclose(a.bake(512)[:, :3], b.bake(512)[:, :3], atol=1e-12)
    assert np.allclose(a.bake(512)[:, 3], b.bake(512)[:, 3], atol=1e-12)  # midpoints 0.5: exact
