"""Animations (MP4 H.264 yuv420p, GIF) and contact sheets."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from volpipe.animate import pad_even, probe, write_animation
from volpipe.contact_sheet import contact_sheet, grid_shape


def _frames(tmp_path, n=3, w=45, h=33, alpha=False):
    paths = []
    for i in range(n):
        a = np.zeros((h, w, 4), np.uint8)
        a[..., 0] = 40 * i
        a[h // 2:, w // 2:, 1] = 200
        a[..., 3] = 128 if alpha else 255
        p = tmp_path / f"{i * 1000:05d}.png"
        Image.fromarray(a if alpha else a[..., :3]).save(p)
        paths.append(p)
    return paths


def test_mp4_is_h264_yuv420p_padded_to_even_size(tmp_path):
    frames = _frames(tmp_path, n=4, w=45, h=33)
    out = write_animation(frames, tmp_path / "a.mp4", fps=5, labels=["a", "b", "c", "d"])
    info = probe(out)
    assert (info["width"], info["height"]) == (46, 34)
    assert info["frames"] == 4 and info["fps"] == pytest.approx(5.0)
    assert info["codec"] == "h264" and info["pix_fmt"].startswith("yuv420p")
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary left behind


def test_mp4_colours_survive_encoding(tmp_path):
    """A flat frame decodes to (nearly) its colour: the pipeline is RGB in, RGB out."""
    import imageio_ffmpeg
    p = tmp_path / "flat.png"
    Image.fromarray(np.full((32, 48, 3), (200, 60, 30), np.uint8)).save(p)
    write_animation([p, p], tmp_path / "f.mp4", fps=2, crf=0)
    gen = imageio_ffmpeg.read_frames(str(tmp_path / "f.mp4"))
    meta = next(gen)
    frame = np.frombuffer(next(gen), np.uint8).reshape(meta["size"][1], meta["size"][0], 3)
    gen.close()
    assert np.abs(frame.astype(int) - (200, 60, 30)).max() <= 6


def test_gif_has_every_frame(tmp_path):
    frames = _frames(tmp_path, n=3, w=40, h=30)
    out = write_animation(frames, tmp_path / "a.gif", fps=2)
    with Image.open(out) as im:
        assert im.n_frames == 3 and im.size == (40, 30)
        assert im.info.get("duration") == 500


def test_label_changes_only_the_top_left(tmp_path):
    from volpipe._frames import draw_label, read_frame
    rgb = read_frame(_frames(tmp_path, n=1, w=200, h=100)[0])
    out = draw_label(rgb, "t = 04566")
    diff = np.any(out != rgb, axis=2)
    ys, xs = np.nonzero(diff)
    assert diff.any() and ys.max() < 50 and xs.max() < 150


def test_alpha_is_composited_over_the_background(tmp_path):
    from volpipe._frames import read_frame
    p = _frames(tmp_path, n=1, alpha=True)[0]
    rgb = read_frame(p, background=(255, 255, 255))
    # channel R = 0 at alpha 128/255 over white -> about 127
    assert abs(int(rgb[0, 0, 0]) - 127) <= 1


def test_animation_errors(tmp_path):
    frames = _frames(tmp_path, n=2)
    with pytest.raises(ValueError, match="no frames"):
        write_animation([], tmp_path / "x.mp4")
    with pytest.raises(ValueError, match="'avi'"):
        write_animation(frames, tmp_path / "x.avi")
    with pytest.raises(ValueError, match="fps"):
        write_animation(frames, tmp_path / "x.mp4", fps=0)
    with pytest.raises(ValueError, match="1 labels for 2 frames"):
        write_animation(frames, tmp_path / "x.mp4", labels=["a"])
    with pytest.raises(FileNotFoundError, match="nope.png"):
        write_animation([tmp_path / "nope.png"], tmp_path / "x.mp4")


def test_size_mismatch_midway_leaves_no_output(tmp_path):
    frames = _frames(tmp_path, n=2, w=40, h=30)
    odd = tmp_path / "odd.png"
    Image.fromarray(np.zeros((20, 20, 3), np.uint8)).save(odd)
    for ext in ("mp4", "gif"):
        with pytest.raises(ValueError, match=r"odd\.png.*20x20.*expected 40x30"):
            write_animation(frames + [odd], tmp_path / f"x.{ext}")
        assert not (tmp_path / f"x.{ext}").exists()
    assert not list(tmp_path.glob(".x.*"))


def test_pad_even():
    a = np.arange(3 * 5 * 3, dtype=np.uint8).reshape(3, 5, 3)
    p = pad_even(a)
    assert p.shape == (4, 6, 3)
    assert np.array_equal(p[:3, :5], a) and np.array_equal(p[3, :5], a[2]) and np.array_equal(p[:3, 5], a[:, 4])
    assert pad_even(p) is p


def test_grid_shape():
    assert grid_shape(8) == (3, 3)
    assert grid_shape(8, 4) == (2, 4)
    assert grid_shape(2, 5) == (1, 2)
    with pytest.raises(ValueError):
        grid_shape(0)


def test_contact_sheet_layout_and_metadata(tmp_path):
    frames = _frames(tmp_path, n=5, w=40, h=30)
    out = contact_sheet(frames, tmp_path / "s.png", labels=[f"t{i}" for i in range(5)], columns=3,
                        metadata={"config_hash": "abc"})
    with Image.open(out) as im:
        w, h = im.size
        assert im.text["config_hash"] == "abc"
        sheet = np.asarray(im.convert("RGB"))
    gap = 4
    assert w == 3 * (40 + gap) + gap
    # The first tile is pasted unchanged at (gap, gap).
    assert np.array_equal(sheet[gap:gap + 30, gap:gap + 40], np.asarray(Image.open(frames[0]).convert("RGB")))
    assert h > 2 * 30  # two rows plus label strips


def test_contact_sheet_resizes_tiles_and_checks_sizes(tmp_path):
    frames = _frames(tmp_path, n=2, w=40, h=30)
    out = contact_sheet(frames, tmp_path / "s.png", tile_width=80)
    with Image.open(out) as im:
        assert im.size[0] == 2 * (80 + 4) + 4
    odd = tmp_path / "odd.png"
    Image.fromarray(np.zeros((10, 10, 3), np.uint8)).save(odd)
    with pytest.raises(ValueError, match="odd.png"):
        contact_sheet(frames + [odd], tmp_path / "t.png")
    assert not (tmp_path / "t.png").exists()
    with pytest.raises(ValueError, match="labels"):
        contact_sheet(frames, tmp_path / "t.png", labels=["x"])


def test_cli_labels_from_file_names(tmp_path):
    from volpipe.commands.animate import frame_labels
    assert frame_labels(["a/04566.png", "a/49978_c002.png"], "t={timestep:05d} #{index}") == \
        ["t=04566 #0", "t=49978 #1"]
    with pytest.raises(ValueError, match="--label"):
        frame_labels(["a/1.png"], "{nope}")
