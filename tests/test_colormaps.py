"""Colour spaces, designer, LUT registry and verifier of volpipe.colormaps.

Truths used: published reference values (CIELab of the sRGB primaries, colour-science's
documented CAM16-UCS example, sRGB white/black), exact round trips, the gamut-mapping
invariants (lightness and hue kept, chroma maximal), closed forms (a CAM16 grey ramp has
equal ΔE' steps of 100/(n−1)), and the verifier's verdicts on known-good/bad maps.
"""
from __future__ import annotations

import numpy as np
import pytest

from volpipe.colormaps import (MAPS, THRESHOLDS, design, gamut_map, lut, lut_srgb, max_chroma,
                               names, verify)
from volpipe.colormaps import registry
from volpipe.colormaps._srgb import linear_to_srgb, srgb_to_linear
from volpipe.colormaps.designer import GAMUT_TOL
from volpipe.colormaps.spaces import (SPACES, jab_to_jch, jch_to_jab, linear_to_space,
                                      space_to_linear, space_to_srgb, srgb_to_space)

VOLPIPE = [f"volpipe:{k}" for k in MAPS]


# --- sRGB transfer functions and colour spaces ----------------------------------------------

def test_srgb_eotf_matches_colour_science():
    import colour
    v = np.linspace(0.0, 1.0, 2001)
    np.testing.assert_allclose(srgb_to_linear(v), colour.models.eotf_sRGB(v), rtol=0, atol=1e-12)
    np.testing.assert_allclose(linear_to_srgb(v), colour.models.eotf_inverse_sRGB(v), rtol=0, atol=1e-12)
    np.testing.assert_allclose(linear_to_srgb(srgb_to_linear(v)), v, atol=1e-12)
    assert srgb_to_linear(0.5) == pytest.approx(0.21404114, abs=1e-8)   # ((0.555/1.055)**2.4)


@pytest.mark.parametrize("space, white", [("CAM16UCS", (100.0, None, None)),
                                          ("CIELab", (100.0, 0.0, 0.0)), ("Oklab", (1.0, 0.0, 0.0))])
def test_white_and_black(space, white):
    w = linear_to_space(np.ones(3), space)
    k = linear_to_space(np.zeros(3), space)
    assert w[0] == pytest.approx(white[0], abs=1e-3 * white[0])
    if white[1] is not None:
        np.testing.assert_allclose(w[1:], white[1:], atol=2e-3 * white[0])
    np.testing.assert_allclose(k, 0.0, atol=1e-12)


def test_published_cielab_values_of_srgb_primaries():
    # IEC 61966-2-1 primaries, D65 (Lindbloom / easyrgb reference values)
    ref = {(1, 0, 0): (53.24, 80.09, 67.20), (0, 1, 0): (87.73, -86.18, 83.18),
           (0, 0, 1): (32.30, 79.19, -107.86)}
    for rgb, lab in ref.items():
        np.testing.assert_allclose(srgb_to_space(np.array(rgb, float), "CIELab"), lab, atol=0.05)


def test_published_cam16ucs_value():
    # colour-science's documented example for XYZ_to_CAM16UCS (reference scale)
    xyz = np.array([0.20654008, 0.12197225, 0.05136952])
    from volpipe.colormaps.spaces import xyz_to_linear
    np.testing.assert_allclose(linear_to_space(xyz_to_linear(xyz), "CAM16UCS"),
                               [46.0658603, 31.0216120, 10.9585423], atol=1e-5)


def test_cam16_scale_is_0_100_not_compressed():
    # The domain-range pitfall: viridis J' must span ~19..92, not ~0.05..0.21.
    j = linear_to_space(lut("viridis", 256), "CAM16UCS")[:, 0]
    assert j[0] == pytest.approx(19.1, abs=0.3) and j[-1] == pytest.approx(91.8, abs=0.3)


@pytest.mark.parametrize("space", SPACES)
def test_round_trip_srgb_space_srgb(space):
    rng = np.random.default_rng(5)
    srgb = np.vstack([rng.random((2000, 3)), np.eye(3), np.ones((1, 3)), np.full((1, 3), 0.01)])
    back = space_to_srgb(srgb_to_space(srgb, space), space)
    np.testing.assert_allclose(back, srgb, atol=1e-4, rtol=0)


@pytest.mark.parametrize("space", SPACES)
def test_neutral_axis_and_polar_round_trip(space):
    grey = np.linspace(0.02, 1.0, 50)[:, None].repeat(3, axis=1)
    jch = jab_to_jch(linear_to_space(grey, space), space)
    assert np.all(jch[:, 1] < 1e-6 * (100 if space != "Oklab" else 1))
    rng = np.random.default_rng(1)
    jab = linear_to_space(rng.random((200, 3)), space)
    np.testing.assert_allclose(jch_to_jab(jab_to_jch(jab, space), space), jab, atol=1e-9)


# --- designer ------------------------------------------------------------------------------

def _measured_J(lin, space):
    return linear_to_space(lin, space)[:, 0]


@pytest.mark.parametrize("space, scale", [("CAM16UCS", 100.0), ("CIELab", 100.0), ("Oklab", 1.0)])
def test_design_in_gamut_with_linear_lightness(space, scale):
    # Deliberately over-saturated points: most entries need gamut mapping.
    pts = [(0.15 * scale, 0.9 * scale, 300.0), (0.55 * scale, 0.9 * scale, 30.0),
           (0.95 * scale, 0.9 * scale, 100.0)]
    d = design(pts, space=space, n=200)
    assert d.linear.shape == (200, 3) and d.srgb.shape == (200, 3)
    assert d.linear.min() >= 0.0 and d.linear.max() <= 1.0
    assert d.gamut_reduced.sum() > 100
    raw = space_to_linear(jch_to_jab(jab_to_jch(d.jab, space), space), space)
    assert np.max(np.maximum(raw - 1, -raw)) <= 1e-6      # not clipped into the cube: inside it
    J = _measured_J(d.linear, space)
    line = np.linspace(0.15 * scale, 0.95 * scale, 200)
    assert np.abs(J - line).max() <= 1e-4 * scale          # stated tolerance: 1e-4 of full scale
    np.testing.assert_allclose(d.srgb, linear_to_srgb(d.linear))


@pytest.mark.parametrize("space", SPACES)
def test_gamut_map_keeps_lightness_and_hue_and_maximises_chroma(space):
    scale = 1.0 if space == "Oklab" else 100.0
    rng = np.random.default_rng(2)
    target = np.column_stack([rng.uniform(0.1, 0.95, 300) * scale, np.full(300, 1.6 * scale),
                              rng.uniform(0, 360, 300)])
    mapped, reduced = gamut_map(target, space)
    assert reduced.all()
    got = jab_to_jch(linear_to_space(np.clip(space_to_linear(jch_to_jab(mapped, space), space), 0, 1),
                                     space), space)
    np.testing.assert_allclose(got[:, 0], target[:, 0], atol=1e-5 * scale)
    dh = (got[:, 2] - target[:, 2] + 180) % 360 - 180
    assert np.abs(dh).max() < 1e-2   # degrees; the residue is the 1e-7 round-off clamp
    assert np.all(mapped[:, 1] <= target[:, 1])
    # maximal: 0.5 % more chroma leaves the gamut (channel clipping would change hue instead)
    more = mapped.copy()
    more[:, 1] *= 1.005
    lin = space_to_linear(jch_to_jab(more, space), space)
    assert np.all(np.any((lin < -GAMUT_TOL) | (lin > 1 + GAMUT_TOL) | ~np.isfinite(lin), axis=1))
    # in-gamut colours are left alone
    inside = target.copy()
    inside[:, 1] = 0.5 * mapped[:, 1]
    same, red2 = gamut_map(inside, space)
    assert not red2.any() and np.array_equal(same, inside)


def test_max_chroma_is_on_the_boundary():
    c = max_chroma(np.array([30.0, 60.0, 90.0]), np.array([20.0, 140.0, 100.0]))
    assert np.all(c > 5) and np.all(c < 60)


def test_hue_directions():
    base = dict(n=101, lightness="constant", chroma="linear")
    pts = [(60, 10, 350), (60, 10, 10)]
    h_short = jab_to_jch(design(pts, hue="short", **base).jab)[:, 2]
    h_cw = jab_to_jch(design(pts, hue="cw", **base).jab)[:, 2]
    # shorter arc passes through 0°; clockwise (decreasing angle) goes the long way via 180°
    assert h_short[50] == pytest.approx(0.0, abs=0.05) or h_short[50] == pytest.approx(360.0, abs=0.05)
    assert h_cw[50] == pytest.approx(180.0, abs=0.05)
    h_ccw = jab_to_jch(design([(60, 10, 10), (60, 10, 350)], hue="ccw", **base).jab)[:, 2]
    assert h_ccw[50] == pytest.approx(180.0, abs=0.05)


def test_profiles_piecewise_and_constant():
    d = design([(30, 20, 260), (90, 0, 0), (30, 20, 30)], lightness="piecewise", chroma="linear", n=201)
    J = _measured_J(d.linear, "CAM16UCS")
    np.testing.assert_allclose(J, np.interp(np.linspace(0, 1, 201), [0, 0.5, 1], [30, 90, 30]), atol=1e-3)
    # the grey midpoint does not make an arm sweep hue: each arm keeps its own hue
    h = jab_to_jch(d.jab)[:, 2]
    assert np.ptp(h[:90]) < 0.5 and np.ptp(h[111:]) < 0.5
    iso = design([(70, 15, 200), (50, 15, 40)], lightness="constant", n=64)
    assert np.ptp(_measured_J(iso.linear, "CAM16UCS")) < 1e-4
    assert _measured_J(iso.linear, "CAM16UCS")[0] == pytest.approx(60.0, abs=1e-4)


def test_hex_points_and_positions():
    d = design(["#000000", "#ff8000", "#ffffff"], positions=[0, 0.3, 1], lightness="piecewise", n=101)
    np.testing.assert_allclose(d.srgb[0], 0, atol=1e-6)
    np.testing.assert_allclose(d.srgb[-1], 1, atol=1e-6)
    np.testing.assert_allclose(d.srgb[30], [1.0, 128 / 255, 0.0], atol=2e-3)


def test_design_is_deterministic():
    pts = MAPS["heat"].points
    a = design(pts, **MAPS["heat"].design_kwargs)
    b = design(pts, **MAPS["heat"].design_kwargs)
    assert a.linear.tobytes() == b.linear.tobytes()
    before = lut("volpipe:heat", 777).tobytes()
    registry._volpipe_design.cache_clear()
    assert lut("volpipe:heat", 777).tobytes() == before


@pytest.mark.parametrize("kwargs, match", [
    (dict(points=[(50, 10, 0)]), "at least 2 points"),
    (dict(points="#ff0000"), "at least 2 points"),
    (dict(points=[(50, 10, 0), (120, 0, 0)]), "lightness 120"),
    (dict(points=[(50, -1, 0), (60, 0, 0)]), "chroma -1"),
    (dict(points=[(50, 10), (60, 0, 0)]), "control point 0"),
    (dict(points=[(50, np.nan, 0), (60, 0, 0)]), "control point 0"),
    (dict(points=["#ff00zz", "#000000"]), "not an sRGB hex"),
    (dict(points=[(50, 10, 0), (60, 0, 0)], n=1), "n: expected"),
    (dict(points=[(50, 10, 0), (60, 0, 0)], space="XYZ"), "unknown colour space 'XYZ'"),
    (dict(points=[(50, 10, 0), (60, 0, 0)], lightness="log"), "lightness 'log'"),
    (dict(points=[(50, 10, 0), (60, 0, 0)], chroma="cubic"), "chroma 'cubic'"),
    (dict(points=[(50, 10, 0), (60, 9, 90)], hue="left"), "hue direction 'left'"),
    (dict(points=[(50, 10, 0), (60, 9, 90)], hue=["cw", "cw"]), "one per segment"),
    (dict(points=[(50, 10, 0), (60, 9, 90)], positions=[0, 0.5, 1]), "positions: expected 2"),
    (dict(points=[(50, 10, 0), (55, 9, 9), (60, 9, 90)], positions=[0, 0.7, 0.5]), "increase strictly"),
    (dict(points=[(50, 10, 0), (60, 9, 90)], positions=[0.1, 1]), "increase strictly"),
])
def test_design_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        design(**kwargs)


# --- LUT registry --------------------------------------------------------------------------

def test_lut_matplotlib_is_exact_eotf_of_its_entries():
    import matplotlib
    cols = np.asarray(matplotlib.colormaps["viridis"].colors)
    np.testing.assert_array_equal(lut("viridis", 256), srgb_to_linear(cols))
    jet = lut("jet", 1024)
    assert jet.shape == (1024, 3) and jet.dtype == np.float64
    np.testing.assert_allclose(lut("magma_r", 64), lut("magma", 64)[::-1])


@pytest.mark.parametrize("name", VOLPIPE)
def test_lut_volpipe_maps(name):
    t = lut(name)
    assert t.shape == (1024, 3) and t.dtype == np.float64
    assert t.min() >= 0 and t.max() <= 1 and np.all(np.isfinite(t))
    np.testing.assert_allclose(lut(name + "_r", 300), lut(name, 300)[::-1])
    np.testing.assert_allclose(lut_srgb(name, 256), linear_to_srgb(lut(name, 256)), atol=1e-12)
    # n = 256 is the design table itself
    d = design(MAPS[name.split(":")[1]].points, **MAPS[name.split(":")[1]].design_kwargs)
    np.testing.assert_allclose(lut(name, 256), d.linear, atol=1e-12)


def test_lut_bad_input():
    with pytest.raises(ValueError, match="volpipe:water.*any matplotlib colormap name"):
        lut("volpipe:sea")
    with pytest.raises(ValueError, match="unknown colormap 'not_a_map'"):
        lut("not_a_map")
    for bad in (1, 0, 2.5, True, "10"):
        with pytest.raises(ValueError, match="n must be an integer >= 2"):
            lut("viridis", bad)
    with pytest.raises(ValueError, match="non-empty string"):
        lut("")
    for bad, pattern in (("cet_CET_L99", r"unknown colorcet colormap 'cet_CET_L99'.*cet_CET_L9"),
                         ("cet_fyre", r"unknown colorcet colormap 'cet_fyre'.*closest: cet_fire"),
                         ("cmo.thermall", r"unknown cmocean colormap 'cmo.thermall'.*cmo.thermal")):
        with pytest.raises(ValueError, match=pattern):
            lut(bad)


def _eotf(srgb):
    """The sRGB EOTF written out (IEC 61966-2-1), independent of volpipe's _srgb."""
    srgb = np.asarray(srgb, dtype=np.float64)
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def test_lut_colorcet_matches_package_srgb():
    colorcet = pytest.importorskip("colorcet")
    # CET_L20's own float sRGB table (256 × 3) under its descriptive name.
    assert "linear_kbgoy_20_95_c57" in colorcet.get_aliases("CET_L20")
    ref = np.asarray(colorcet.linear_kbgoy_20_95_c57, dtype=np.float64)
    t = lut("cet_CET_L20", 256)
    assert t.shape == (256, 3) and t.dtype == np.float64
    np.testing.assert_allclose(t, _eotf(ref), rtol=0, atol=1e-9)
    np.testing.assert_allclose(lut("cet_CET_L20_r", 256), _eotf(ref[::-1]), rtol=0, atol=1e-9)
    # Other sizes interpolate the sRGB entries: the ends stay exact, the midpoint of
    # entries i and i+1 (n = 511) is the mean of their encoded values.
    t511 = lut_srgb("cet_CET_L20", 511)
    np.testing.assert_allclose(t511[::2], ref, atol=1e-9)
    np.testing.assert_allclose(t511[1::2], 0.5 * (ref[:-1] + ref[1:]), atol=1e-9)
    # fire is CET_L3: one map under two names
    np.testing.assert_allclose(lut("cet_fire", 256), lut("cet_CET_L3", 256), atol=0)


def test_lut_cmocean_matches_package_srgb():
    cmocean = pytest.importorskip("cmocean")
    from pathlib import Path
    ref = np.loadtxt(Path(cmocean.__file__).parent / "rgb" / "thermal-rgb.txt")
    assert ref.shape == (256, 3)
    t = lut("cmo.thermal", 256)
    assert t.shape == (256, 3) and t.dtype == np.float64
    np.testing.assert_allclose(t, _eotf(ref), rtol=0, atol=1e-9)
    np.testing.assert_allclose(lut("cmo.thermal_r", 256), _eotf(ref[::-1]), rtol=0, atol=1e-9)


def test_package_names_and_kinds():
    pytest.importorskip("colorcet")
    pytest.importorskip("cmocean")
    from volpipe.colormaps.verifier import default_kind
    assert "cet_CET_L20" in names("colorcet") and "cmo.deep" in names("cmocean")
    assert all(n.startswith("cet_") for n in names("colorcet"))
    kinds = {n: default_kind(n) for n in ("cet_CET_D1A", "cet_coolwarm", "cet_CET_I1",
                                           "cet_fire", "cet_CET_L20_r", "cmo.balance",
                                           "cmo.curl_r", "cmo.thermal", "viridis")}
    assert kinds == {"cet_CET_D1A": "diverging", "cet_coolwarm": "diverging",
                     "cet_CET_I1": "isoluminant", "cet_fire": "sequential",
                     "cet_CET_L20_r": "sequential", "cmo.balance": "diverging",
                     "cmo.curl_r": "diverging", "cmo.thermal": "sequential",
                     "viridis": "sequential"}
    # verify() picks the declared kind up, so a CET diverging map is checked as one
    assert verify("cet_CET_D1A").kind == "diverging"
    assert verify("cmo.deep").passed and verify("cmo.deep").kind == "sequential"


def test_missing_package_is_named(monkeypatch):
    import builtins
    real_import = builtins.__import__

    def fake(name, *a, **k):
        if name == "colorcet":
            raise ImportError("no colorcet")
        return real_import(name, *a, **k)
    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ValueError, match="'cet_CET_L99' is a colorcet name, but colorcet is not installed"):
        lut("cet_CET_L99")


def test_names():
    assert names() == VOLPIPE
    alln = names("all")
    assert set(VOLPIPE) <= set(alln) and "viridis" in alln and "cividis" in alln
    with pytest.raises(ValueError, match="source='cet'.*'colorcet'"):
        names("cet")


# --- verifier ------------------------------------------------------------------------------

def test_verifier_closed_form_on_cam16_grey_ramp():
    ramp = design([(0, 0, 0), (100, 0, 0)], n=256)
    r = verify(ramp.linear)
    m = r.metrics["normal"]
    # Steps are ΔJ' = 100/255 plus the slight drift of CAM16's grey axis in a'b' (from
    # (0, 0) at black to (−1.89, −1.07) at white), so the length lies between the chord
    # sqrt(100² + 1.89² + 1.07²) and 100.1.
    assert m["deltaE_mean"] == pytest.approx(100 / 255, rel=1e-3)
    assert m["deltaE_cv"] < 2e-3
    assert np.hypot(100.0, np.hypot(1.889, 1.072)) - 1e-3 <= m["length"] <= 100.1
    assert r.passed
    # A grey ramp has nothing for CVD to change (Machado rows sum to 1 to 1e-6).
    for cvd in ("Protanomaly", "Deuteranomaly", "Tritanomaly"):
        assert r.metrics[cvd]["length"] == pytest.approx(m["length"], abs=1e-3)


@pytest.mark.parametrize("name", ["jet", "hsv"])
def test_verifier_fails_rainbows(name):
    r = verify(name)
    assert not r.passed
    assert "lightness_monotone" in r.failures() and "luminance_monotone" in r.failures()


@pytest.mark.parametrize("name", ["viridis", "cividis", "magma"])
def test_verifier_passes_viridis_family(name):
    r = verify(name)
    assert r.passed, r.summary()


@pytest.mark.parametrize("name", VOLPIPE)
def test_volpipe_maps_pass_their_design(name):
    r = verify(name)
    assert r.kind == MAPS[name.split(":")[1]].kind
    assert r.passed, r.summary()
    checks = {c.name for c in r.checks}
    if r.kind in ("sequential", "diverging"):     # these maps are designed to survive CVD
        for cvd in ("Protanomaly", "Deuteranomaly", "Tritanomaly"):
            assert any(c.startswith(cvd) for c in checks)
    else:                                          # isoluminant: CVD reported, not required
        assert not any(c.startswith("Prot") for c in checks)
        assert r.metrics["normal"]["lightness_max"] - r.metrics["normal"]["lightness_min"] < 1e-3


def test_sequential_maps_are_exactly_linear_in_lightness():
    for key in ("water", "asteroid", "heat", "pressure"):
        m = verify(f"volpipe:{key}").metrics["normal"]
        assert m["lightness_linear_dev"] < 1e-3, key


def test_diverging_checks_catch_a_lopsided_map():
    lop = design([(30, 30, 262), (95, 0, 0), (50, 30, 25)], lightness="piecewise", chroma="linear").linear
    r = verify(lop, kind="diverging")
    assert "end_lightness_diff" in r.failures()
    assert not verify("volpipe:diverging", kind="sequential").passed


def test_verifier_report_json_and_bad_input():
    import json
    d = json.loads(verify("jet").to_json())       # inf ratios become null, JSON stays valid
    assert d["passed"] is False and d["thresholds"] == THRESHOLDS["sequential"]
    with pytest.raises(ValueError, match="kind 'cyclic'"):
        verify("viridis", kind="cyclic")
    with pytest.raises(ValueError, match="n must be an integer >= 4"):
        verify("viridis", n=3)
    with pytest.raises(ValueError, match=r"shape \(n >= 4, 3\)"):
        verify(np.zeros((10, 4)))
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        verify(np.full((10, 3), 1.5))


def test_verifier_cvd_checks_fail_a_red_green_ramp():
    # Lightness rises monotonically and uniformly enough, but most of the contrast is the
    # red→green hue change, which deuteranomaly removes.
    d = design([(35, 38, 30), (80, 38, 140)], chroma="linear")
    r = verify(d.linear)
    assert "lightness_monotone" not in r.failures() and "lightness_range" not in r.failures()
    assert "Deuteranomaly.length_ratio" in r.failures()
