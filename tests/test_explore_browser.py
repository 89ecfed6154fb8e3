"""The explorer in headless Chromium (Debian's ``chromium``), driven by Playwright.

Load a synthetic timestep, rotate with the trackball, move an opacity point, switch
to MIP, save the scene, and render the saved YAML in batch (``volpipe render``, a
separate process): its PNG must equal the explorer's final frame. Both are the
same scene rendered by the same deterministic kernel and encoded with the same
``to_srgb8``, so the stated tolerance is at most 1 code value (of 255) per channel
— in practice they are identical. Screenshots go to ``tests/artifacts/``; with
``VOLPIPE_DOCS_IMG=1`` the README screenshot ``docs/img/explore.png`` is rewritten.
"""
from __future__ import annotations

import base64
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
DOCS_IMG = Path(__file__).resolve().parents[1] / "docs" / "img" / "explore.png"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

if not CHROMIUM.is_file():
    pytest.skip(f"{CHROMIUM} not found: install Debian's chromium (apt-get install -y chromium) "
                "to run the explorer's browser test", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright (pip) is not installed")
pytest.importorskip("uvicorn")

SCENE = """\
name: explore_test
fields: [v02, v03]
camera: {azimuth: 30, elevation: 25, distance: 2.8}
image: {width: 192, height: 160, background: [0.02, 0.02, 0.03]}
render: {mode: composite, step: 0.5, jitter: true, seed: 1}
transfer:
  v02:
    range: [0.0, 1.0]
    colormap: volpipe:water
    opacity: [[0.0, 0.0], [0.3, 0.0], [0.6, 0.02], [1.0, 0.05]]
  v03:
    range: [0.0, 1.0]
    color: [0.8, 0.35, 0.1]
    opacity: [[0.0, 0.0], [0.05, 0.0], [0.3, 0.4], [1.0, 0.8]]
"""


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    from volpipe import synth
    from volpipe.io import write
    root = tmp_path_factory.mktemp("explore_data")
    for tid in (16118, 24095):
        ts = synth.generate("yA31", tid, resolution=40, fields=["v02", "v03"])
        write(ts, root / synth.file_name(40, tid))
    (root / "start.yaml").write_text(SCENE)
    return root


def _final_png(page, name=None) -> np.ndarray:
    """The explorer's last full-quality frame (the PNG bytes it displayed), decoded."""
    from PIL import Image
    b64 = page.evaluate("""async () => {
        const buf = new Uint8Array(await vp.lastFinal.blob.arrayBuffer());
        let s = ""; for (let i = 0; i < buf.length; i++) s += String.fromCharCode(buf[i]);
        return btoa(s); }""")
    raw = base64.b64decode(b64)
    if name:
        (ARTIFACTS / f"explore_frame_{name}.png").write_bytes(raw)
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB")).astype(int)


def _wait_idle(page, timeout=90000):
    """Until the final frame of the newest request is shown (fails with the page's messages)."""
    try:
        page.wait_for_function("() => window.vp && vp.idle()", timeout=timeout)
    except sync_api.TimeoutError:
        info = page.evaluate("() => ({errors: window.vp && vp.errors, meta: window.vp && vp.lastMeta,"
                             " message: document.getElementById('message').textContent})")
        pytest.fail(f"explorer not idle after {timeout / 1000:.0f} s: {info}")


def _changed(a, b) -> float:
    return float(np.abs(a - b).mean())


def test_explorer_in_chromium(data, tmp_path):
    from volpipe.explore.app import Explorer, ExplorerServer
    from volpipe.scene import Scene
    ARTIFACTS.mkdir(exist_ok=True)
    ex = Explorer(data, scene_path=data / "start.yaml")
    errors: list[str] = []
    with ExplorerServer(ex) as srv, sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 860})
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(srv.page_url)
            _wait_idle(page, timeout=240000)  # the first frame may include a kernel compile
            img0 = _final_png(page, "0_start")
            assert img0.shape == (160, 192, 3)
            assert (img0 != img0[0, 0]).any(axis=2).mean() > 0.1  # the volume covers the view
            cam0 = page.evaluate("JSON.parse(JSON.stringify(vp.state.camera))")
            page.screenshot(path=str(ARTIFACTS / "explore_start.png"))

            # 1. trackball drag on the view: the image and the camera change
            box = page.locator("#view").bounding_box()
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.move(cx, cy)
            page.mouse.down()
            for k in range(1, 9):
                page.mouse.move(cx + 8 * k, cy + 3 * k)
                page.wait_for_timeout(30)
            page.mouse.up()
            _wait_idle(page)
            img1 = _final_png(page, "1_rotated")
            cam1 = page.evaluate("JSON.parse(JSON.stringify(vp.state.camera))")
            assert _changed(img0, img1) > 1.0
            assert not np.allclose(cam1["position"], cam0["position"])
            # a trackball turns the camera about the focal point: its distance is kept
            d0 = np.linalg.norm(np.subtract(cam0["position"], cam0["focal_point"]))
            d1 = np.linalg.norm(np.subtract(cam1["position"], cam1["focal_point"]))
            assert d1 == pytest.approx(d0, rel=1e-9)
            # dragging right turns the object to the right, i.e. the camera moves to its left
            f0 = np.subtract(cam0["focal_point"], cam0["position"])
            right0 = np.cross(f0, cam0["view_up"])
            assert np.dot(np.subtract(cam1["position"], cam0["focal_point"]), right0) < 0
            assert page.evaluate("vp.frames") >= 3  # previews were shown while dragging

            # 2. drag an opacity control point of v02 upwards: the image changes
            x, y = page.evaluate("vp.pointXY(2)")
            before = page.evaluate("vp.state.layers[0].points[2][1]")
            page.mouse.move(x, y)
            page.mouse.down()
            page.mouse.move(x, y - 30, steps=4)
            page.mouse.up()
            _wait_idle(page)
            assert page.evaluate("vp.state.layers[0].points[2][1]") > before
            img2 = _final_png(page, "2_opacity")
            assert _changed(img1, img2) > 0.5

            # the timestep slider: the next file is rendered, then back to the first
            page.evaluate("""() => { const t = document.getElementById('timestep');
                t.value = 1; t.dispatchEvent(new Event('change')); }""")
            _wait_idle(page)
            assert page.evaluate("vp.lastFinal.meta.timestep") == 1
            assert _changed(img2, _final_png(page)) > 0.2
            page.evaluate("""() => { const t = document.getElementById('timestep');
                t.value = 0; t.dispatchEvent(new Event('change')); }""")
            _wait_idle(page)
            assert np.array_equal(_final_png(page), img2)

            # 3. bad input: a range with lo >= hi gives a message, not a crash
            page.fill("#range-lo", "2")
            page.dispatch_event("#range-lo", "change")
            page.wait_for_function("() => document.getElementById('message').textContent.includes('lo 2 >= hi 1')")
            page.fill("#range-lo", "0")
            page.dispatch_event("#range-lo", "change")
            _wait_idle(page)

            # the 2-D editor: a Kniss triangle adds opacity; dragging its apex moves it
            page.evaluate("document.getElementById('tf2d-section').open = true")
            page.wait_for_function("() => vp.tf2dAxes !== undefined", timeout=60000)
            page.click("#add-triangle")
            _wait_idle(page)
            img_tri = _final_png(page, "2b_triangle")
            assert _changed(img2, img_tri) > 0.2
            x, y = page.evaluate("vp.apexXY(0)")
            v_before = page.evaluate("vp.state.layers[0].triangles[0].value")
            page.mouse.move(x, y)
            page.mouse.down()
            page.mouse.move(x + 60, y, steps=4)
            page.mouse.up()
            _wait_idle(page)
            assert page.evaluate("vp.state.layers[0].triangles[0].value") > v_before
            assert _changed(img_tri, _final_png(page)) > 0.2
            page.screenshot(path=str(ARTIFACTS / "explore_tf2d.png"), full_page=True)
            img2 = _final_png(page)

            # 4. switch to MIP
            page.select_option("#mode", "mip")
            _wait_idle(page)
            img3 = _final_png(page, "3_mip")
            assert _changed(img2, img3) > 1.0
            page.screenshot(path=str(ARTIFACTS / "explore_mip.png"))

            # 5. save the scene into the data directory
            page.fill("#save-path", "scenes/explored.yaml")
            page.click("#save")
            page.wait_for_function("() => vp.saved !== undefined")
            assert not errors, errors
        finally:
            browser.close()

    saved = data / "scenes" / "explored.yaml"
    scene = Scene.from_yaml(saved)
    assert scene.render["mode"] == "mip"
    assert np.allclose(scene.camera["position"], cam1["position"], rtol=1e-12)
    assert scene.transfer["v02"]["opacity"][2][1] > 0.02
    tri = scene.transfer["v02"]["triangles"]
    assert len(tri) == 1 and tri[0]["value"] > v_before  # where the apex was dragged to

    # 6. batch render of the saved YAML in a separate process == the explorer's final frame
    out = tmp_path / "batch.png"
    ts_file = data / ex.data.files[0].name
    subprocess.run([sys.executable, "-m", "volpipe.cli", "render", str(saved), str(ts_file),
                    "--out", str(out)], check=True, timeout=300)
    from PIL import Image
    batch = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert batch.shape == img3.shape
    diff = np.abs(batch - img3)
    print(f"batch render vs explorer final frame: max |diff| {diff.max()} code values, "
          f"mean {diff.mean():.4f}")
    assert diff.max() <= 1, f"max difference {diff.max()} code values"
    assert diff.mean() <= 0.01


DOC_SCENE = """\
name: water_asteroid
fields: [v02, v03]
camera: {azimuth: 25, elevation: 28, distance: 2.2}
image: {width: 448, height: 336, background: [0.01, 0.012, 0.02]}
render: {mode: composite, step: 0.5, jitter: true}
shading: {model: phong, ambient: 0.25, diffuse: 0.7, specular: 0.15}
transfer:
  v02:
    range: [0.0, 1.0]
    colormap: volpipe:water
    opacity: [[0.0, 0.0], [0.2, 0.0], [0.5, 0.05], [1.0, 0.12]]
  v03:
    range: [0.0, 1.0]
    color: [0.9, 0.4, 0.1]
    opacity: [[0.0, 0.0], [0.02, 0.0], [0.2, 0.5], [1.0, 0.9]]
"""


@pytest.mark.skipif(os.environ.get("VOLPIPE_DOCS_IMG") != "1",
                    reason="set VOLPIPE_DOCS_IMG=1 to rewrite docs/img/explore.png")
def test_readme_screenshot(tmp_path):
    """The README's screenshot: a 96³ synthetic yA31 step, water and asteroid material."""
    from volpipe import synth
    from volpipe.explore.app import Explorer, ExplorerServer
    from volpipe.io import write
    for tid in (24095, 32088):
        write(synth.generate("yA31", tid, resolution=96, fields=["v02", "v03"]),
              tmp_path / synth.file_name(96, tid))
    (tmp_path / "scene.yaml").write_text(DOC_SCENE)
    ex = Explorer(tmp_path, scene_path=tmp_path / "scene.yaml")
    with ExplorerServer(ex) as srv, sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": 1130, "height": 800})
        page.goto(srv.page_url)
        _wait_idle(page, timeout=240000)
        page.evaluate("document.querySelectorAll('details').forEach(d => d.open = true)")
        page.select_option("#layer-select", index=1)
        page.wait_for_timeout(3000)
        DOCS_IMG.parent.mkdir(parents=True, exist_ok=True)
        png = page.screenshot(full_page=True)
        browser.close()
    from PIL import Image
    shot = Image.open(io.BytesIO(png)).convert("RGB")
    # what the README shows: the full-width page with a render in it, not a blank or
    # half-loaded UI (flat UI colours alone give few distinct colours; a shaded volume many)
    assert shot.width == 1130 and shot.height >= 800
    assert len(shot.getcolors(maxcolors=1 << 20) or []) > 256
    # 256-colour palette: a small file for the README (the UI is flat colours anyway)
    shot.quantize(256, dither=Image.Dither.NONE).save(DOCS_IMG, optimize=True)
