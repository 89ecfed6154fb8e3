"""Images out (EXR/PNG with metadata), the render/slice CLI, slice views and the bbox overlay."""
from __future__ import annotations

import numpy as np
import pytest

import volpipe
from volpipe import Grid, Scene, Timestep, Volume
from volpipe.cli import main
from volpipe.io.images import ImageError, read_image, to_srgb8, write_exr, write_png
from volpipe.render.slices import bbox_overlay, slice_image


def small_result():
    g = Grid((8, 8, 8), (0, 0, 0), (1, 1, 1))
    f = np.linspace(0, 1, 512, dtype=np.float32).reshape(g.shape)
    s = Scene.from_dict({"fields": ["f"], "image": {"width": 9, "height": 7,
                                                    "background": [0.2, 0.2, 0.2]},
                         "transfer": {"f": {"range": [0, 1], "colormap": "viridis"}}})
    return volpipe.render(s, Timestep({"f": Volume(f, g, name="f")}))


def test_exr_round_trip_keeps_raw_floats_and_depth(tmp_path):
    res = small_result()
    p = write_exr(res, tmp_path / "a.exr")
    px, meta = read_image(p)
    assert meta["channels"] == ["R", "G", "B", "A", "Z"]
    assert px.dtype == np.float32 and px.shape == (7, 9, 5)
    assert np.array_equal(px[..., :4], res.rgba)
    assert np.array_equal(px[..., 4], res.depth)  # inf included
    assert meta["volpipe:scene_hash"] == res.scene.hash()
    assert meta["volpipe:samples"] == str(res.stats["samples"])
    assert meta["volpipe:version"] == volpipe.__version__
    assert "volpipe:render_s" not in meta  # timings go to the sidecar, not into the bytes
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary left behind


def test_png_is_srgb_over_background(tmp_path):
    res = small_result()
    p = write_png(res, tmp_path / "a.png")
    px, meta = read_image(p)
    assert meta["volpipe:scene_hash"] == res.scene.hash()
    codes = np.round(px * 255).astype(int)
    a = res.rgba[..., 3:4].astype(np.float64)
    lin = res.rgba[..., :3] + (1 - a) * 0.2
    enc = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    assert np.abs(codes - np.round(enc * 255)).max() <= 1
    # empty pixels show the background exactly: sRGB(0.2) = 124/255
    assert to_srgb8(np.zeros((1, 1, 4)), (0.2, 0.2, 0.2))[0, 0].tolist() == [124, 124, 124]
    with pytest.raises(ImageError, match="background"):
        to_srgb8(np.zeros((1, 1, 4)), (2, 0, 0))
    with pytest.raises(ImageError, match="RGBA"):
        write_png(np.zeros((3, 3)), tmp_path / "b.png")


def _srgb(lin):
    lin = np.clip(lin, 0, 1)
    return np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)


def _linear(enc):
    return np.where(enc <= 0.04045, enc / 12.92, ((enc + 0.055) / 1.055) ** 2.4)


def premultiplied(rng, shape):
    """Random valid premultiplied linear RGBA: colour <= alpha, alpha spanning 0..1."""
    a = rng.random(shape + (1,)) ** 2
    a[0, 0] = 0.0
    a[0, 1] = 1.0
    return np.concatenate([rng.random(shape + (3,)) * a, a], axis=2)


@pytest.mark.parametrize("background", [(0.0, 0.0, 0.0, 0.0), (0.8, 0.3, 0.1, 0.4),
                                        (1.0, 1.0, 1.0, 0.999)])
def test_transparent_png_composites_like_rendering_over_that_colour(tmp_path, background):
    # The PNG stores straight alpha and sRGB colour; compositing it over any colour k in
    # linear light must equal the render written over the opaque background
    # a·b + (1 − a)·k (what "b at opacity a over k" is), within one 8-bit code value.
    rng = np.random.default_rng(3)
    rgba = premultiplied(rng, (40, 50))
    scene = Scene.from_dict({"fields": ["f"], "image": {"background": list(background)},
                             "transfer": {"f": {"range": [0, 1]}}})
    p = write_png(rgba, tmp_path / "t.png", background=scene.image["background"])
    px, meta = read_image(p)
    assert meta["channels"] == ["R", "G", "B", "A"] and px.shape == (40, 50, 4)
    col, alpha = px[..., :3].astype(np.float64), px[..., 3:4].astype(np.float64)
    b, a_bg = np.asarray(background[:3]), background[3]
    assert alpha[0, 0, 0] == pytest.approx(a_bg, abs=1 / 65535)   # empty: the background's
    assert alpha[0, 1, 0] == 1.0
    for k in [(0, 0, 0), (1, 1, 1), (0.05, 0.5, 0.9), tuple(rng.random(3))]:
        over = _linear(col) * alpha + np.asarray(k) * (1 - alpha)
        got = np.round(_srgb(over) * 255)
        want = to_srgb8(rgba, tuple(a_bg * b + (1 - a_bg) * np.asarray(k))).astype(float)
        assert np.abs(got - want).max() <= 1, k


def test_background_alpha_one_is_plain_rgb_and_bad_backgrounds_name_the_key(tmp_path):
    rgba = premultiplied(np.random.default_rng(1), (6, 5))
    p = write_png(rgba, tmp_path / "o.png", background=(0.2, 0.4, 0.6, 1.0))
    px, meta = read_image(p)
    assert meta["channels"] == ["R", "G", "B"]
    assert np.array_equal(np.round(px * 255), to_srgb8(rgba, (0.2, 0.4, 0.6)))
    assert to_srgb8(rgba, (0.2, 0.4, 0.6, 0.5)).shape == (6, 5, 4)
    from volpipe.scene import SceneError
    with pytest.raises(SceneError, match=r"image.background: got \[0, 0\], expected between 3 and 4"):
        Scene.from_dict({"fields": ["f"], "image": {"background": [0, 0]},
                         "transfer": {"f": {"range": [0, 1]}}})


def test_slice_axis_aligned_known_colours():
    g = Grid((11, 4, 5), (0, 0, 0), (1.0, 2.0, 1.5))  # extents 10, 6, 6
    x = np.broadcast_to(np.arange(11.0) / 10.0, g.shape)
    vol = Volume(x, g, name="f")
    from volpipe.render.transfer import TransferFunction
    tf = TransferFunction(range=(0.0, 1.0), colormap="viridis")
    img = slice_image(vol, tf, axis="z", width=40, height=40)
    # the plane spans max(extent) = 10 across 40 px around the centre x = 5: column c ↔ x
    cols = (np.arange(40) + 0.5) / 40 * 10.0
    row = img[20]
    inside = row[:, 3] > 0
    np.testing.assert_allclose(row[inside, :3], tf.color_at(cols[inside] / 10.0), atol=1e-6)
    assert row[:, 3].tolist() == [1.0] * 40  # x spans the whole width
    # the 10-wide square plane shows y in [3 - 5, 3 + 5]: rows beyond y in [0, 6] are empty
    ys = 3.0 + 5.0 - (np.arange(40) + 0.5) / 40 * 10.0
    assert np.array_equal(img[:, 20, 3] > 0, (ys >= 0) & (ys <= 6))
    v = slice_image(vol, tf, axis="view", camera=volpipe.render.camera.orbit_camera(g.center, 6.0),
                    width=16, height=16)
    assert v.shape == (16, 16, 4) and v[8, 8, 3] == 1.0
    with pytest.raises(ValueError, match="axis"):
        slice_image(vol, tf, axis="w")


def test_bbox_overlay_draws_projected_corners():
    res = small_result()
    draw = bbox_overlay(res.grid, res.camera, (1.0, 0.0, 0.0))
    out = draw(np.zeros((7, 9, 3), np.uint8))
    corners = np.array([[x, y, z] for x in (0, 7) for y in (0, 7) for z in (0, 7)], float)
    rc = res.camera.project(corners, 9, 7)
    for r, c in rc:
        if 0 <= r < 7 and 0 <= c < 9:
            assert out[int(r), int(c)].tolist() == [255, 0, 0]


@pytest.fixture(scope="module")
def synth_vti(tmp_path_factory):
    from volpipe.io import write_vti
    from volpipe.synth import generate
    p = tmp_path_factory.mktemp("in") / "pv_insitu_24x24x24_24095.vti"
    write_vti(generate("yA31", 24095, resolution=24), p)
    return p


@pytest.mark.parametrize("scene", ["water_asteroid", "temperature_mip", "pressure", "asteroid_shaded"])
def test_cli_render_example_scenes(scene, synth_vti, tmp_path, capsys):
    from pathlib import Path
    cfg = Path(__file__).resolve().parents[1] / "configs" / "scenes" / f"{scene}.yaml"
    png, exr = tmp_path / "o.png", tmp_path / "o.exr"
    rc = main(["render", str(cfg), str(synth_vti), "--out", str(png), "--exr", str(exr),
               "--set", "image.width=20", "--set", "image.height=16", "--set", "image.bbox=true",
               "--timings"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "compile/cache" in err and "render" in err and "samples" in err
    px, meta = read_image(exr)
    assert px.shape == (16, 20, 5) and px[..., 3].max() > 0
    assert read_image(png)[0].shape == (16, 20, 3)


def test_cli_render_errors(synth_vti, tmp_path, capsys):
    from pathlib import Path
    cfg = Path(__file__).resolve().parents[1] / "configs" / "scenes" / "pressure.yaml"
    assert main(["render", str(cfg), str(synth_vti), "--out", str(tmp_path / "a.png"),
                 "--set", "render.step=-1"]) == 2
    assert "render.step" in capsys.readouterr().err
    assert main(["render", str(cfg), str(synth_vti), "--out", str(tmp_path / "a.png"),
                 "--set", "render.step"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    assert main(["render", str(cfg), str(synth_vti)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["slice", str(cfg), str(synth_vti), "--out", str(tmp_path / "s.png"),
                 "--axis", "y"]) == 0
    assert read_image(tmp_path / "s.png")[0].shape[1] == 512
