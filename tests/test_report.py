"""The HTML report: every listed file shows up (relative or embedded), sections and metrics
are there, bad manifests are named."""
from __future__ import annotations

import html.parser
import json
from pathlib import Path

import numpy as np
import pytest

from volpipe.report import ManifestError, check_manifest, write_report


class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.ids, self.cells, self.scripts = [], set(), [], 0
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag in ("img", "source") and "src" in a:
            self.srcs.append(a["src"])
        if tag == "script" or (tag == "link" and a.get("rel") == "stylesheet"):
            self.scripts += 1
        if tag == "td":
            self._cell = ""

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.cells.append(self._cell)
            self._cell = None


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


@pytest.fixture(scope="module")
def produced(tmp_path_factory):
    """Tiny stand-ins of what the workflow produces, and the metrics of a real comparison
    (made once per module; tests that edit the manifest copy it first)."""
    from volpipe.io.images import write_png
    from volpipe.metrics import compare

    out = tmp_path_factory.mktemp("report") / "reports" / "tiny"
    frames = out / "water" / "yA31" / "frames"
    rng = np.random.default_rng(1)
    paths = {}
    for name in ("00000", "24095", "ref_gpu", "ref_fixed_point", "diff_gpu", "sheet", "tf_v02"):
        rgba = np.concatenate([rng.random((16, 16, 3)), np.ones((16, 16, 1))], axis=2)
        paths[name] = write_png(rgba.astype(np.float32), frames / f"{name}.png")
    (out / "water" / "yA31" / "water_yA31.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42")
    metrics = compare(paths["24095"], paths["ref_gpu"], heatmap=frames / "diff_gpu.png")
    (frames / "metrics_gpu.json").write_text(json.dumps({**metrics, "psnr_db": "inf"}))
    (frames / "ref_gpu.json").write_text(json.dumps({
        "render_ms_median": 12.5,
        "notes": ["2 fields rendered as 2 separate VTK volumes: they do not mix"]}))
    manifest = {
        "title": "tiny report",
        "config": {"name": "tiny", "text": "name: tiny\nruns: {}\n"},
        "scenes": [{
            "name": "water", "run": "yA31",
            "thumbnails": [{"timestep": 0, "image": "water/yA31/frames/00000.png"},
                           {"timestep": 24095, "image": "water/yA31/frames/24095.png"}],
            "animation": "water/yA31/water_yA31.mp4",
            "contact_sheet": "water/yA31/frames/sheet.png",
            "transfer_functions": [{"field": "v02", "figure": "water/yA31/frames/tf_v02.png"}],
            "colormaps": [{"name": "volpipe:water", "verifier": {"min ΔE step": 0.21}}],
            "comparisons": [{
                "timestep": 24095,
                "volpipe": {"image": "water/yA31/frames/24095.png", "render_ms": 50.0},
                "references": [
                    {"mapper": "gpu", "image": "water/yA31/frames/ref_gpu.png",
                     "heatmap": "water/yA31/frames/diff_gpu.png",
                     "metrics": "water/yA31/frames/metrics_gpu.json",
                     "render_ms": "water/yA31/frames/ref_gpu.json"},
                    {"mapper": "fixed_point", "image": "water/yA31/frames/ref_fixed_point.png",
                     "metrics": metrics, "render_ms": 20.0}]}]}]}
    return out, manifest, metrics


def test_report_links_every_file_relative_to_the_page(produced):
    out, manifest, metrics = produced
    page = write_report(manifest, out / "index.html", base=out)
    parsed = _parse(page)
    assert len(parsed.srcs) == 9  # 2 thumbs, video, sheet, volpipe, 2 refs, heatmap, tf
    for src in parsed.srcs:
        assert not src.startswith(("/", "http")) and (out / src).is_file(), src
    assert {"contents", "scene-water-yA31", "cmp-water-yA31-24095", "timings", "provenance"} <= parsed.ids
    assert parsed.scripts == 0
    cells = parsed.cells
    assert "volpipe vs pyvista gpu" in cells and "volpipe vs pyvista fixed_point" in cells
    assert "∞" in cells  # PSNR "inf" from the JSON file
    assert f"{metrics['delta_e2000_mean']:.4g}" in cells
    assert "0.25" in cells and "0.4" in cells  # VTK/volpipe time ratios 12.5/50, 20/50
    assert {"date (UTC)", "numpy", "vtk", "pyvista", "machine"} <= set(cells)  # provenance
    assert not list(out.glob(".index.html*"))


def test_report_states_how_vtk_differs(produced):
    """The reference's notes (what VTK could not match) are on the page, per mapper."""
    out, manifest, _ = produced
    page = write_report(manifest, out / "notes.html", base=out)
    text = page.read_text(encoding="utf-8")
    assert "pyvista gpu: 2 fields rendered as 2 separate VTK volumes: they do not mix" in text


def test_embedded_report_needs_no_other_file(produced, tmp_path):
    out, manifest, _ = produced
    page = write_report(manifest, tmp_path / "mail" / "report.html", base=out, embed=True)
    parsed = _parse(page)
    assert len(parsed.srcs) == 9
    assert all(s.startswith("data:image/png;base64,") or s.startswith("data:video/mp4;base64,")
               for s in parsed.srcs)


def test_manifest_file_and_cli(produced, capsys):
    from volpipe.cli import main

    out, manifest, _ = produced
    mf = out / "manifest.json"
    mf.write_text(json.dumps(manifest))
    assert main(["report", str(mf), "--out", str(out / "index.html")]) == 0
    assert (out / "index.html").is_file()
    bad = dict(manifest, scenes=[dict(manifest["scenes"][0], contact_sheet="nope.png")])
    mf.write_text(json.dumps(bad))
    assert main(["report", str(mf), "--out", str(out / "index.html")]) == 2
    err = capsys.readouterr().err
    assert "scenes[0].contact_sheet" in err and "nope.png" in err


@pytest.mark.parametrize("edit, match", [
    (lambda m: m.update(scenes="water"), r"manifest\.scenes: got 'water', expected a list"),
    (lambda m: m["scenes"][0].pop("name"), r"scenes\[0\]\.name: missing"),
    (lambda m: m["scenes"][0]["thumbnails"][1].update(timestep="24095"),
     r"scenes\[0\]\.thumbnails\[1\]\.timestep: got '24095', expected an integer"),
    (lambda m: m["scenes"][0].update(animation="water/yA31/frames/sheet.png"),
     r"scenes\[0\]\.animation: .* expected one of \['\.mp4'"),
    (lambda m: m["scenes"][0]["comparisons"][0]["references"][0].update(metrics=[1, 2]),
     r"comparisons\[0\]\.references\[0\]\.metrics: got \[1, 2\]"),
    (lambda m: m["scenes"][0]["comparisons"][0]["references"][1].update(render_ms=-1),
     r"references\[1\]\.render_ms: got -1, expected a time in ms"),
    (lambda m: m["scenes"][0]["comparisons"][0].pop("volpipe"),
     r"comparisons\[0\]\.volpipe: missing"),
])
def test_bad_manifests_name_the_key(produced, edit, match):
    import copy

    out, manifest, _ = produced
    m = copy.deepcopy(manifest)
    edit(m)
    with pytest.raises(ManifestError, match=match):
        check_manifest(m, base=out)


def test_transfer_function_figure_shows_the_lut_colour(tmp_path):
    from volpipe.colormaps import linear_to_srgb
    from volpipe.metrics import load_image
    from volpipe.report.figures import plot_transfer_function
    from volpipe.render.transfer import TransferFunction

    tf = TransferFunction(range=(0.0, 1.0), color=(0.45, 0.22, 0.08),
                          opacity=((0.0, 0.0), (1.0, 0.8)))
    counts, edges = np.histogram(np.random.default_rng(0).random(500) ** 2, bins=32)
    out = plot_transfer_function(tf, tmp_path / "tf.png", counts=counts, edges=edges, title="v03")
    pixels, _ = load_image(out)
    want = np.round(linear_to_srgb(np.array([0.45, 0.22, 0.08])) * 255)
    hits = np.all(np.abs(np.round(pixels[..., :3] * 255) - want) <= 1, axis=-1)
    assert hits.sum() > 2000  # the colour strip
    log_tf = TransferFunction(range=(1e3, 1e9), scale="log10", colormap="viridis")
    plot_transfer_function(log_tf, tmp_path / "log.svg", counts=[1, 5, 2],
                           edges=[0.0, 3.0, 6.0, 9.0], binning="log10")
    with pytest.raises(ValueError, match="do not fit"):
        plot_transfer_function(tf, tmp_path / "x.png", counts=[1, 2], edges=[0, 1])
    with pytest.raises(ValueError, match="binning"):
        plot_transfer_function(tf, tmp_path / "x.png", binning="ln")
    with pytest.raises(ValueError, match="suffix"):
        plot_transfer_function(tf, tmp_path / "x.gif")


def test_report_opens_in_headless_chromium(produced, tmp_path):
    import shutil
    import subprocess

    browser = next((b for b in ("chromium", "chromium-browser", "google-chrome")
                    if shutil.which(b)), None)
    if browser is None:
        pytest.skip("no headless browser (Debian package 'chromium') on this machine")
    out, manifest, _ = produced
    page = write_report(manifest, out / "index.html", base=out)
    shot = tmp_path / "shot.png"
    proc = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                           "--hide-scrollbars", f"--user-data-dir={tmp_path / 'profile'}",
                           "--window-size=1200,1600", f"--screenshot={shot}",
                           page.resolve().as_uri()],
                          capture_output=True, text=True, timeout=90)
    assert shot.is_file(), proc.stderr[-2000:]
    from volpipe.metrics import load_image
    pixels, _ = load_image(shot)
    assert pixels.shape[:2] == (1600, 1200)
    assert pixels[..., :3].std() > 0.05  # text and images, not a blank page


def test_report_shows_the_composed_figure_and_gives_videos_a_poster(produced, tmp_path):
    import copy
    import re
    out, manifest, _ = produced
    m = copy.deepcopy(manifest)
    sc = m["scenes"][0]
    (out / "water" / "yA31" / "water_yA31_figure.pdf").write_bytes(b"%PDF-1.4\n")
    sc["figure"] = "water/yA31/frames/sheet.png"
    sc["figure_files"] = ["water/yA31/water_yA31_figure.pdf"]
    page = write_report(m, out / "fig.html", base=out)
    text = page.read_text(encoding="utf-8")
    # the video's poster is the first thumbnail (a file next to the page)
    poster = re.search(r'<video[^>]* poster="([^"]+)"', text).group(1)
    assert poster == "water/yA31/frames/00000.png" and (out / poster).is_file()
    assert "<h3>Figure</h3>" in text and 'href="water/yA31/water_yA31_figure.pdf"' in text
    assert text.index("<h3>Figure</h3>") < text.index("<h3>Timesteps</h3>")
    sc["figure_files"] = ["water/yA31/frames/metrics_gpu.json"]
    with pytest.raises(ManifestError, match=r"figure_files.*expected one of \['.pdf'"):
        write_report(m, out / "fig.html", base=out)
