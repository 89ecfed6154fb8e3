"""Image metrics: known values (closed forms, Sharma et al. 2005), file conventions, errors."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from volpipe import metrics
from volpipe.metrics import compare, delta_e2000_map, linear_rgb_to_lab, to_linear_rgb

# CIEDE2000 test data, Sharma, Wu & Dalal (2005), Table 1: (Lab 1, Lab 2, ΔE00).
SHARMA = [
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.49, -0.001), (50.0, -2.49, 0.0009), 7.1792),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((50.0, 2.5, 0.0), (61.0, -5.0, 29.0), 22.8977),
    ((50.0, 2.5, 0.0), (56.0, -27.0, -3.0), 31.9030),
    ((50.0, 2.5, 0.0), (58.0, 24.0, 15.0), 19.4535),
    ((50.0, 2.5, 0.0), (50.0, 3.1736, 0.5854), 1.0000),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((63.0109, -31.0961, -5.8663), (62.8187, -29.7946, -4.0864), 1.2630),
    ((61.2901, 3.7196, -5.3901), (61.4292, 2.2480, -4.9620), 1.8731),
    ((35.0831, -44.1164, 3.7933), (35.0232, -40.0716, 1.5901), 1.8645),
    ((22.7233, 20.0904, -46.6940), (23.0331, 14.9730, -42.5619), 2.0373),
    ((36.4612, 47.8580, 18.3852), (36.2715, 50.5065, 21.2231), 1.4146),
    ((90.8027, -2.0831, 1.4410), (91.1528, -1.6435, 0.0447), 1.4441),
    ((90.9257, -0.5406, -0.9208), (88.6381, -0.8985, -0.7239), 1.5381),
    ((6.7747, -0.2908, -2.4247), (5.8714, -0.0985, -2.2286), 0.6377),
    ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
]


def _lab_to_linear(lab) -> np.ndarray:
    import colour

    xyz = colour.Lab_to_XYZ(np.asarray(lab, dtype=np.float64), illuminant=metrics._WHITE_XY)
    return xyz @ np.linalg.inv(metrics._SRGB_TO_XYZ).T


def _grey_for_lightness(L: float) -> float:
    """Linear grey level whose CIE L* is ``L`` (inverse of the CIE formula)."""
    f = (L + 16) / 116
    return f ** 3 if f ** 3 > 216 / 24389 else (L / (24389 / 27))


def _write(path, pixels, *, alpha_straight: bool = False):
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels)
    fmt = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16,
           np.dtype(np.float32): oiio.FLOAT}[pixels.dtype]
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    if alpha_straight:
        spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), oiio.geterror()
    assert out.write_image(pixels)
    out.close()
    return path


@pytest.fixture(scope="module")
def rgb():
    rng = np.random.default_rng(7)
    # Smooth structure plus noise, inside [0.1, 0.8] so offsets stay unclipped.
    y, x = np.mgrid[0:24, 0:32] / 24.0
    base = 0.45 + 0.3 * np.sin(3 * x)[..., None] * np.cos(2 * y)[..., None] * np.array([1, 0.7, 0.4])
    return np.clip(base + 0.05 * rng.standard_normal((24, 32, 3)), 0.1, 0.8)


# ------------------------------------------------------------------- known values

def test_identical_images_give_perfect_scores(rgb):
    m = compare(rgb, rgb.copy())
    assert m["rmse"] == 0.0
    assert m["psnr_db"] == math.inf
    assert m["ssim"] == pytest.approx(1.0, abs=1e-12)
    assert m["delta_e2000_mean"] == m["delta_e2000_p95"] == m["delta_e2000_max"] == 0.0
    assert m["flip_mean"] == 0.0
    assert (m["width"], m["height"]) == (32, 24)


@pytest.mark.parametrize("offset", [0.01, 0.05, 0.125])
def test_uniform_offset_gives_closed_form_rmse_and_psnr(rgb, offset):
    m = compare(rgb, rgb + offset)
    assert m["rmse"] == pytest.approx(offset, rel=1e-12)
    assert m["psnr_db"] == pytest.approx(-20 * math.log10(offset), rel=1e-12)
    assert m["ssim"] < 1.0 and m["delta_e2000_mean"] > 0 and m["flip_mean"] > 0


def test_psnr_of_a_single_channel_offset():
    a = np.full((16, 16, 3), 0.25)
    b = a.copy()
    b[..., 1] += 0.3  # MSE = 0.3² / 3 over the three channels
    m = compare(a, b)
    assert m["rmse"] == pytest.approx(0.3 / math.sqrt(3), rel=1e-12)
    assert m["psnr_db"] == pytest.approx(10 * math.log10(3 / 0.09), rel=1e-12)


def test_ssim_of_uniform_greys_is_the_luminance_term():
    # Uniform images: variances and covariance vanish, so SSIM = (2 μa μb + C1)/(μa² + μb² + C1)
    # with μ the L* values and C1 = (0.01 · 100)².
    La, Lb = 50.0, 60.0
    a = np.full((16, 16, 3), _grey_for_lightness(La))
    b = np.full((16, 16, 3), _grey_for_lightness(Lb))
    assert linear_rgb_to_lab(a[0, 0]) == pytest.approx([La, 0, 0], abs=1e-9)
    expected = (2 * La * Lb + 1.0) / (La ** 2 + Lb ** 2 + 1.0)
    assert compare(a, b)["ssim"] == pytest.approx(expected, rel=1e-9)


def test_delta_e_of_pure_lightness_difference_is_closed_form():
    # For a* = b* = 0 CIEDE2000 reduces to ΔL / S_L, S_L = 1 + 0.015 (L̄-50)² / sqrt(20 + (L̄-50)²).
    La, Lb = 40.0, 70.0
    a = np.full((12, 12, 3), _grey_for_lightness(La))
    b = np.full((12, 12, 3), _grey_for_lightness(Lb))
    lbar = (La + Lb) / 2
    sl = 1 + 0.015 * (lbar - 50) ** 2 / math.sqrt(20 + (lbar - 50) ** 2)
    de = delta_e2000_map(a, b)
    assert de == pytest.approx(np.full((12, 12), (Lb - La) / sl), rel=1e-9)


def test_sharma_pair_through_the_delta_e_used():
    lab1, lab2, expected = SHARMA[0]
    assert float(metrics._delta_e2000(np.array(lab1), np.array(lab2))) == pytest.approx(expected,
                                                                                        abs=5e-5)


def test_sharma_pairs_through_the_whole_image_pipeline():
    # Every in-gamut pair as two pixels of an image: linear RGB -> Lab -> ΔE00 per pixel.
    pairs = [(p, q, e) for p, q, e in SHARMA
             if all(0 <= v <= 1 for v in np.r_[_lab_to_linear(p), _lab_to_linear(q)])]
    assert len(pairs) >= 14
    a = np.array([_lab_to_linear(p) for p, _, _ in pairs])[None]
    b = np.array([_lab_to_linear(q) for _, q, _ in pairs])[None]
    de = delta_e2000_map(a, b)
    assert de[0] == pytest.approx([e for _, _, e in pairs], abs=5e-4)


def test_lab_of_known_display_colours():
    # sRGB red and white (Lindbloom's values for the exact matrix; 4-digit matrix within 0.03).
    lab = linear_rgb_to_lab(np.array([[1.0, 0, 0], [1, 1, 1], [0, 0, 0]]))
    assert lab[0] == pytest.approx([53.2408, 80.0925, 67.2032], abs=0.03)
    assert lab[1] == pytest.approx([100, 0, 0], abs=1e-9)
    assert lab[2] == pytest.approx([0, 0, 0], abs=1e-9)


def test_lab_and_ciede2000_equal_colour_science():
    """volpipe's NumPy Lab and scikit-image's CIEDE2000 against colour-science's
    ``XYZ_to_Lab`` / ``delta_E('CIE 2000')`` on random colours, both Lab branches (dark
    values below (24/116)^3 included) and out-of-gamut values (clipped)."""
    import colour

    rng = np.random.default_rng(7)
    rgb = np.concatenate([rng.uniform(0, 1, (2000, 3)), rng.uniform(0, 0.004, (500, 3)),
                          rng.uniform(-0.5, 1.5, (500, 3))])
    ours = linear_rgb_to_lab(rgb)
    xyz = np.clip(rgb, 0, 1) @ metrics._SRGB_TO_XYZ.T
    ref = colour.XYZ_to_Lab(xyz, illuminant=metrics._WHITE_XY)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
    other = linear_rgb_to_lab(np.clip(rgb + rng.normal(0, 0.05, rgb.shape), 0, 1))
    np.testing.assert_allclose(metrics._delta_e2000(ours, other),
                               colour.delta_E(ref, other, method="CIE 2000"), rtol=0, atol=1e-9)


def test_p95_and_max_over_pixels():
    # 400 pixels, 20 (5 %) differing by L* 50 -> 60: sorted, index 0.95 * 399 = 379.05 lies
    # 5 % of the way from the last zero (379) to the first difference (380).
    a = np.full((10, 10, 3), _grey_for_lightness(50.0))
    b = a.copy()
    b[0, :5] = _grey_for_lightness(60.0)
    one = delta_e2000_map(a, b)[0, 0]
    m = compare(np.tile(a, (2, 2, 1)), np.tile(b, (2, 2, 1)))
    assert m["delta_e2000_max"] == pytest.approx(one)
    assert m["delta_e2000_mean"] == pytest.approx(one / 20)
    assert m["delta_e2000_p95"] == pytest.approx(0.05 * one)


def test_flip_grows_with_the_error(rgb):
    values = [compare(rgb, rgb + d)["flip_mean"] for d in (0.01, 0.05, 0.15)]
    assert 0 < values[0] < values[1] < values[2] <= 1


# ---------------------------------------------------------------- spaces and files

def test_premultiplied_linear_is_composited_over_the_background():
    colour_, alpha = np.array([0.6, 0.3, 0.1]), 0.25
    rgba = np.empty((4, 4, 4))
    rgba[..., :3] = colour_ * alpha
    rgba[..., 3] = alpha
    bg = (0.2, 0.4, 0.8)
    out = to_linear_rgb(rgba, background=bg)
    assert out[0, 0] == pytest.approx(colour_ * alpha + np.array(bg) * (1 - alpha))


def test_srgb_straight_alpha_is_decoded_then_composited():
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 0] = 255
    rgba[..., 2] = 128
    rgba[..., 3] = 51  # alpha 0.2
    out = to_linear_rgb(rgba, background=(0, 1, 0))
    blue = ((128 / 255 + 0.055) / 1.055) ** 2.4
    assert out[0, 0] == pytest.approx([0.2, 0.8, 0.2 * blue], rel=1e-9)


def test_png_and_exr_of_the_same_image_agree(tmp_path, rgb):
    # The same picture as a linear premultiplied EXR and a 16-bit sRGB straight-alpha PNG.
    alpha = np.linspace(0.2, 1.0, rgb.shape[1])[None, :, None] * np.ones((rgb.shape[0], 1, 1))
    exr = np.concatenate([rgb * alpha, alpha], axis=2).astype(np.float32)
    from colour.models import eotf_inverse_sRGB
    png = np.concatenate([eotf_inverse_sRGB(rgb), alpha], axis=2)
    png16 = np.round(png * 65535).astype(np.uint16)
    pa = _write(tmp_path / "a.exr", exr)
    pb = _write(tmp_path / "b.png", png16, alpha_straight=True)
    m = compare(pa, pb, background=(0.1, 0.1, 0.3))
    assert m["rmse"] < 2e-5  # 16-bit quantisation
    assert m["delta_e2000_max"] < 0.01
    # A different background changes both the same way: still equal.
    assert compare(pa, pb, background=(1, 1, 1))["delta_e2000_max"] < 0.01


def test_png_alpha_is_read_straight_not_premultiplied(tmp_path):
    rgba = np.zeros((12, 12, 4), np.uint8)
    rgba[..., 0] = 200
    rgba[..., 3] = 128
    path = _write(tmp_path / "half.png", rgba, alpha_straight=True)
    pixels, space = metrics.load_image(path)
    assert space == "srgb"
    assert pixels[0, 0] == pytest.approx([200 / 255, 0, 0, 128 / 255])


def test_render_result_like_objects_are_linear(rgb):
    class Result:
        def __init__(self, rgba):
            self.rgba = rgba

    rgba = np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,))], axis=2).astype(np.float32)
    assert compare(Result(rgba), rgba)["rmse"] == 0.0


# ----------------------------------------------------------------------- heatmap

def test_heatmap_is_written_with_a_colour_bar(tmp_path, rgb):
    out = tmp_path / "sub" / "diff.png"
    compare(rgb, rgb + 0.05, heatmap=out)
    pixels, space = metrics.load_image(out)
    h, w = pixels.shape[:2]
    assert space == "srgb" and w > h * 32 / 24  # the colour bar widens the square data panel
    assert pixels[..., :3].std() > 0.05
    assert not list(out.parent.glob(".*tmp"))  # no temporary left behind


def test_heatmap_uses_volpipes_sequential_map(tmp_path):
    from volpipe.colormaps import lut_srgb

    de = np.zeros((40, 40))
    de[:4, :4] = 5.0
    out = metrics.write_heatmap(de, tmp_path / "z.png")
    pixels, _ = metrics.load_image(out)
    rgb = np.round(pixels[..., :3] * 255)
    zero = np.round(np.asarray(lut_srgb(metrics.HEATMAP_COLORMAP, 256))[0] * 255)
    # the most common colour is the map's bottom (ΔE 0) filling the panel
    colours, counts = np.unique(rgb.reshape(-1, 3), axis=0, return_counts=True)
    assert np.abs(colours[counts.argmax()] - zero).max() <= 1
    with pytest.raises(ValueError, match="unknown colormap"):
        metrics.write_heatmap(de, tmp_path / "y.png", colormap="volpipe:nope")


def test_signed_lightness_map(tmp_path):
    from volpipe.colormaps import lut_srgb

    a = np.full((16, 16, 3), _grey_for_lightness(50.0))
    b = a.copy()
    b[:8] = _grey_for_lightness(60.0)   # top half lighter by 10
    b[8:12] = _grey_for_lightness(45.0)  # then darker by 5
    dl = metrics.lightness_difference_map(a, b)
    assert dl[:8] == pytest.approx(10.0, abs=1e-9)
    assert dl[8:12] == pytest.approx(-5.0, abs=1e-9)
    assert dl[12:] == pytest.approx(0.0, abs=1e-12)
    out = tmp_path / "dl.png"
    compare(a, b, lightness_map=out)
    pixels, _ = metrics.load_image(out)
    rgb = np.round(pixels[..., :3] * 255)
    # ΔL* = 0 sits at the middle of the symmetric scale: the diverging map's centre
    mid = np.round(np.asarray(lut_srgb(metrics.DIVERGING_COLORMAP, 257))[128] * 255)
    assert np.all(np.abs(rgb - mid) <= 2, axis=-1).sum() > 1000
    with pytest.raises(ValueError, match="use kind='signed'"):
        metrics.write_heatmap(dl, tmp_path / "x.png")
    with pytest.raises(ValueError, match="kind"):
        metrics.write_heatmap(dl, tmp_path / "x.png", kind="both")


def test_heatmap_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="non-negative"):
        metrics.write_heatmap(-np.ones((4, 4)), tmp_path / "x.png")
    with pytest.raises(ValueError, match="suffix"):
        metrics.write_heatmap(np.ones((4, 4)), tmp_path / "x.tiff")


# ------------------------------------------------------------------------ errors

def test_mismatched_sizes_name_both_sizes(tmp_path, rgb):
    with pytest.raises(ValueError, match=r"A 'A' is 32x24 .* B 'B' is 16x16"):
        compare(rgb, np.zeros((16, 16, 3)))
    pa = _write(tmp_path / "a.exr", rgb.astype(np.float32))
    pb = _write(tmp_path / "b.exr", np.zeros((20, 20, 3), np.float32))
    with pytest.raises(ValueError, match=r"a\.exr' is 32x24.*b\.exr' is 20x20"):
        compare(pa, pb)


@pytest.mark.parametrize("bad, match", [
    (np.zeros((16, 16, 5)), r"shape \(height, width\)"),
    (np.zeros((16, 16, 3, 1)), r"shape \(height, width\)"),
    (np.full((16, 16, 3), "x"), "numeric"),
    (np.zeros((16, 16, 3), np.int32), "uint8 or uint16"),
    (np.full((16, 16, 3), np.nan), "NaN or infinite"),
    (np.dstack([np.zeros((16, 16, 3)), np.full((16, 16), 1.5)]), r"alpha must lie in \[0, 1\]"),
])
def test_bad_arrays_are_rejected(bad, match):
    with pytest.raises(ValueError, match=match):
        compare(np.zeros((16, 16, 3)), bad)


def test_bad_options_are_rejected(rgb, tmp_path):
    with pytest.raises(ValueError, match="space must be one of"):
        compare(rgb, rgb, space="rec2020")
    with pytest.raises(ValueError, match="linear data must be float"):
        compare(rgb, (rgb * 255).astype(np.uint8), space="linear")
    with pytest.raises(ValueError, match="background must be three numbers"):
        compare(rgb, rgb, background=(1, 2))
    with pytest.raises(ValueError, match="background must be three numbers"):
        compare(rgb, rgb, background=(0, 0, 2))
    with pytest.raises(ValueError, match="ppd"):
        compare(rgb, rgb, ppd=0)
    with pytest.raises(ValueError, match="at least 11x11"):
        compare(np.zeros((8, 40, 3)), np.zeros((8, 40, 3)))
    exr = _write(tmp_path / "lin.exr", rgb.astype(np.float32))
    with pytest.raises(ValueError, match="space 'srgb' given, but the file format holds 'linear'"):
        compare(exr, exr, space="srgb")


def test_missing_and_unreadable_files(tmp_path, rgb):
    with pytest.raises(FileNotFoundError, match="nope.png"):
        compare(tmp_path / "nope.png", rgb)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(ValueError, match="junk.png"):
        compare(junk, rgb)


# --------------------------------------------------------------------------- CLI

def test_cli_json_and_table(tmp_path, rgb, capsys):
    from volpipe.cli import main

    pa = _write(tmp_path / "a.exr", rgb.astype(np.float32))
    pb = _write(tmp_path / "b.exr", (rgb + 0.05).astype(np.float32))
    assert main(["compare", str(pa), str(pa), "--json"]) == 0
    same = json.loads(capsys.readouterr().out)
    assert same["psnr_db"] == "inf" and same["rmse"] == 0.0
    heat = tmp_path / "d.png"
    light = tmp_path / "l.svg"
    assert main(["compare", str(pa), str(pb), "--json", "--heatmap", str(heat),
                 "--lightness-map", str(light), "--background", "0.5,0.5,0.5"]) == 0
    assert light.read_text().lstrip().startswith("<?xml")
    diff = json.loads(capsys.readouterr().out)
    assert diff["rmse"] == pytest.approx(0.05, rel=1e-5) and heat.is_file()
    assert diff["background"] == [0.5, 0.5, 0.5]
    saved = tmp_path / "m" / "metrics.json"
    assert main(["compare", str(pa), str(pb), "--save", str(saved)]) == 0
    record = json.loads(saved.read_text())
    assert record["rmse"] == pytest.approx(diff["rmse"]) and record["b"] == str(pb)
    table = capsys.readouterr().out
    assert "CIEDE2000 p95" in table and "FLIP" in table


def test_cli_errors_exit_2(tmp_path, rgb, capsys):
    from volpipe.cli import main

    pa = _write(tmp_path / "a.exr", rgb.astype(np.float32))
    pb = _write(tmp_path / "b.exr", np.zeros((16, 16, 3), np.float32))
    assert main(["compare", str(pa), str(pb)]) == 2
    err = capsys.readouterr().err
    assert "image sizes differ" in err and "32x24" in err and "16x16" in err
    with pytest.raises(SystemExit) as exc:
        main(["compare", str(pa), str(pa), "--background", "1,2"])
    assert exc.value.code == 2
    assert "--background must be three numbers" in capsys.readouterr().err


def test_exr_with_depth_channel_reads_rgba_by_name(tmp_path, rgb):
    # volpipe's EXR holds R, G, B, A and Z (depth): colour and alpha are picked by name.
    from volpipe.io.images import write_exr

    class Result:
        pass

    res = Result()
    alpha = np.full(rgb.shape[:2] + (1,), 0.5)
    res.rgba = np.concatenate([rgb * alpha, alpha], axis=2).astype(np.float32)
    res.depth = np.full(rgb.shape[:2], 7.0, np.float32)
    path = write_exr(res, tmp_path / "d.exr")
    pixels, space = metrics.load_image(path)
    assert space == "linear" and pixels.shape == rgb.shape[:2] + (4,)
    assert pixels[..., 3] == pytest.approx(0.5)
    assert compare(path, res.rgba, background=(0, 0, 1))["rmse"] < 1e-7
