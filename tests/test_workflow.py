"""The Snakemake workflow end to end on configs/tiny.yaml (32³, 2 timesteps, 2 scenes, one of
them orbiting with two cameras), in a temporary directory, with the Snakemake of this venv.

Runs the whole pipeline once (about 30-40 s on 2 cores with warm Numba caches: frames,
animations, sheets, the VTK references, comparisons, report figures and the HTML report),
then checks the outputs, the report (files, Snakemake's own report, headless Chromium),
incrementality, scene edits, config errors, lint and the contest/SLURM plans.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow

W, H = 40, 32          # tiny.yaml's image size
IDS = ["00000", "49978"]


def snakemake(workdir: Path, *args, check=True, timeout=900, env=None):
    env = dict(os.environ if env is None else env)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    env.setdefault("MPLBACKEND", "Agg")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(workdir), *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout, cwd=workdir)
    out = proc.stdout + proc.stderr
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{out[-6000:]}")
    return proc.returncode, out


def job_counts(text: str) -> dict[str, int]:
    """The 'Job stats' table of a dry run: {rule: count}."""
    counts = {}
    if "Job stats:" not in text:
        return counts
    table = text.split("Job stats:", 1)[1]
    for line in table.splitlines()[3:]:
        m = re.match(r"^(\S+)\s+(\d+)$", line.strip())
        if not m:
            break
        if m.group(1) == "total":
            break
        counts[m.group(1)] = int(m.group(2))
    return counts


def _copy_configs(dst: Path) -> None:
    shutil.copytree(ROOT / "configs", dst / "configs")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    # As `volpipe workflow run` (so `make run`) runs it: the jobs forked from a job server.
    from volpipe.jobserver import started
    work = tmp_path_factory.mktemp("wf")
    _copy_configs(work)
    # scripts/run.sh's order: warmup compiles on 2 processes, the server then loads.
    subprocess.run([sys.executable, "-m", "volpipe.cli", "warmup", "--config",
                    str(work / "configs" / "tiny.yaml"), "--jobs", "2"], check=True, cwd=work,
                   env={**os.environ, "NUMBA_CACHE_DIR": os.environ.get(
                       "NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))},
                   capture_output=True, timeout=1800)
    with started(str(work / "configs" / "tiny.yaml"), log=work / "jobserver.log") as env:
        code, out = snakemake(work, "--configfile", "configs/tiny.yaml", "--profile",
                              ROOT / "workflow/profiles/local", "--cores", "2", env=env)
    (work / "first_run.log").write_text(out)
    return work


def _rep(work):
    return work / "reports" / "tiny"


def test_every_expected_output_exists_and_is_valid(tiny):
    import OpenImageIO as oiio
    from PIL import Image
    from volpipe.animate import probe
    rep = _rep(tiny)
    frames = {"water": [f"{t}" for t in IDS], "pressure": [f"{t}_c{c:03d}" for t in IDS for c in (0, 1)]}
    for scene, stems in frames.items():
        d = rep / scene / "yA31"
        for stem in stems:
            with Image.open(d / "frames" / f"{stem}.png") as im:
                assert im.size == (W, H) and im.mode in ("RGB", "RGBA")
                meta = dict(im.text)
            side = json.loads((d / "frames" / f"{stem}.json").read_text())
            # provenance: the config hash of this job and the versions are in the image
            assert meta["volpipe:config_hash"] == side["config_hash"]
            assert meta["volpipe:config"] == "tiny" and "numpy" in json.loads(meta["volpipe:versions"])
            inp = oiio.ImageInput.open(str(d / "frames" / f"{stem}.exr"))
            spec = inp.spec()
            assert (spec.width, spec.height) == (W, H)
            assert list(spec.channelnames)[:4] == ["R", "G", "B", "A"]
            px = inp.read_image(format="float")
            inp.close()
            assert np.all(np.isfinite(px[..., :4])) and px[..., 3].max() <= 1.0 + 1e-6
        for fmt in ("mp4", "gif"):
            info = probe(d / f"{scene}_yA31.{fmt}")
            assert (info["width"], info["height"]) == (W, H)
            assert info["frames"] == len(stems)
        assert probe(d / f"{scene}_yA31.mp4")["codec"] == "h264"
        with Image.open(d / f"{scene}_yA31_sheet.png") as im:
            gap = max(4, W // 40)
            assert im.size[0] == 2 * (W + gap) + gap     # columns: 2
    # logs: one per job, with progress
    logs = list((tiny / "logs" / "tiny" / "render").glob("*.log"))
    assert len(logs) == 6
    assert any("render water yA31 00000" in p.read_text() for p in logs)
    # the data stages wrote the store and the stats
    stats = json.loads((tiny / "data/yA31/store/full/stats.json").read_text())
    assert stats["timesteps"] == [0, 49978]
    assert set(stats["fields"]) == {"v02", "v03", "prs"}
    # gradients only for the shaded field
    grads = sorted(p.name for p in (tiny / "data/yA31/store/full").rglob("*.gradient.json"))
    assert grads == ["prs.gradient.json", "prs.gradient.json"]


def test_the_job_server_ran_every_job_and_fresh_processes_render_the_same_frames(tiny, tmp_path):
    # Every job of the first run went through the server (its count equals Snakemake's)...
    done = re.findall(r"(\d+) of \1 steps \(100%\) done", (tiny / "first_run.log").read_text())
    served = re.findall(r"served (\d+) job", (tiny / "jobserver.log").read_text())
    assert done and served and int(served[-1]) == int(done[-1]) - 1  # all but the `all` rule
    # ...and the same config without it (each job a fresh process) renders the same frames
    # (the frames and what they need: synth, store, statistics, gradients).
    _copy_configs(tmp_path)
    snakemake(tmp_path, "--configfile", "configs/tiny.yaml", "--profile",
              ROOT / "workflow/profiles/local", "--cores", "2", "--until", "render",
              "render_orbit")
    ours = sorted(p.relative_to(_rep(tiny)) for p in _rep(tiny).rglob("frames/*")
                  if p.suffix in (".png", ".exr"))
    theirs = sorted(p.relative_to(_rep(tmp_path)) for p in _rep(tmp_path).rglob("frames/*")
                    if p.suffix in (".png", ".exr"))
    assert ours == theirs and len(ours) >= 12
    differ = [str(p) for p in ours
              if (_rep(tiny) / p).read_bytes() != (_rep(tmp_path) / p).read_bytes()]
    assert differ == []


def test_gradient_cache_is_the_gradient_of_the_stored_field(tiny):
    """The gradients stage writes <field>.grad.npy: exactly volpipe.render.gradient of the field."""
    from volpipe.render.gradient import gradient
    from volpipe.io import read_store
    for tid in IDS:
        entry = tiny / "data/yA31/store/full" / tid
        g = np.load(entry / "prs.grad.npy")
        vol = read_store(entry, fields=["prs"])["prs"]
        assert g.shape == (3,) + vol.data.shape and g.dtype == np.float32
        np.testing.assert_array_equal(g, gradient(vol))
        side = json.loads((entry / "prs.gradient.json").read_text())
        gm = np.sqrt((g.astype(np.float64) ** 2).sum(axis=0))
        assert side["max"] == pytest.approx(gm.max(), rel=1e-6)
    assert not (tiny / "data/yA31/store/full/00000/v02.grad.npy").exists()  # water is not shaded


def test_reference_and_compare_outputs(tiny):
    """One compared timestep (the middle one) per scene and run, both mappers: VTK's PNG and
    EXR of the frame's size, its timing sidecar, the metrics JSON and the ΔE00 heatmap."""
    import OpenImageIO as oiio
    from PIL import Image
    from volpipe.metrics import METRIC_KEYS, compare, load_image
    for scene, stem in (("water", "49978"), ("pressure", "49978_c000")):
        d = _rep(tiny) / scene / "yA31"
        files = sorted(p.name for p in (d / "compare").iterdir())
        assert files == sorted(f"49978_{m}{s}" for m in ("gpu", "fixed_point")
                               for s in (".png", ".exr", ".json", "_metrics.json", "_de2000.png"))
        for m in ("gpu", "fixed_point"):
            with Image.open(d / "compare" / f"49978_{m}.png") as im:
                assert im.size == (W, H)
                assert im.text["volpipe:reference_mapper"] == m
            inp = oiio.ImageInput.open(str(d / "compare" / f"49978_{m}.exr"))
            assert (inp.spec().width, inp.spec().height) == (W, H)
            ref = inp.read_image(format="float")
            inp.close()
            assert np.all(np.isfinite(ref)) and ref[..., 3].max() > 0  # VTK drew something
            side = json.loads((d / "compare" / f"49978_{m}.json").read_text())
            assert side["render_ms_median"] > 0 and side["timestep"] == 49978
            # VTK was given the same concrete scene as the frame (same job spec hash)
            frame_side = json.loads((d / "frames" / f"{stem}.json").read_text())
            assert side["config_hash"] == frame_side["config_hash"]
            metrics = json.loads((d / "compare" / f"49978_{m}_metrics.json").read_text())
            assert set(METRIC_KEYS) <= set(metrics)
            assert metrics["width"] == W and metrics["height"] == H
            # the saved numbers are those of the two images the rule compared
            a, _ = load_image(d / "frames" / f"{stem}.exr")
            b, _ = load_image(d / "compare" / f"49978_{m}.exr")
            again = compare(a, b, space="linear")
            assert again["rmse"] == pytest.approx(metrics["rmse"], rel=1e-6, abs=1e-12)
            assert 0 < metrics["rmse"] < 0.1 and metrics["ssim"] > 0.5
            with Image.open(d / "compare" / f"49978_{m}_de2000.png") as im:
                assert im.size[0] > W and im.mode in ("RGB", "RGBA")


def _page_refs(html_text: str) -> list[str]:
    return re.findall(r'(?:src|href)="([^"#][^"]*)"', html_text)


def test_report_page_references_only_existing_files(tiny):
    page = _rep(tiny) / "index.html"
    text = page.read_text()
    refs = _page_refs(text)
    assert refs, "no images on the page"
    for r in refs:
        assert not r.startswith(("http:", "https:", "//")), r  # self-contained
        assert (page.parent / r).is_file(), r
    for needed in ("water/yA31/frames/00000.png", "water/yA31/water_yA31.mp4",
                   "water/yA31/water_yA31_sheet.png", "water/yA31/compare/49978_gpu.png",
                   "water/yA31/compare/49978_fixed_point_de2000.png",
                   "pressure/yA31/figures/tf2d_prs.png", "water/yA31/figures/tf_v03.png",
                   "colormaps/volpipe_pressure.png", "colormaps/volpipe_water.png",
                   "water/yA31/water_yA31_figure.png", "water/yA31/water_yA31_figure.pdf",
                   "pressure/yA31/pressure_yA31_figure.png"):
        assert needed in refs, needed
    assert re.search(r'<video[^>]* poster="water/yA31/frames/00000.png"', text)
    for sid in ('id="scene-water-yA31"', 'id="cmp-pressure-yA31-49978"', 'id="timings"',
                'id="provenance"', "ΔE00 mean", "pyvista fixed_point", "config sha256",
                "lightness_monotone"):
        assert sid in text, sid
    assert "<script" not in text
    manifest = json.loads((_rep(tiny) / "manifest.json").read_text())
    assert [s["name"] for s in manifest["scenes"]] == ["water", "pressure"]  # config order


def test_report_includes_finished_sweeps(tiny, monkeypatch):
    """Sweeps under reports/sweeps/*/ (with a summary.json) appear with their plots."""
    from PIL import Image
    from volpipe.report import write_report
    from volpipe.workflow.config import load_config, read_yaml
    from volpipe.workflow.report import build_manifest
    sw = tiny / "reports" / "sweeps" / "demo"
    sw.mkdir(parents=True)
    Image.new("RGB", (30, 20), (200, 10, 10)).save(sw / "pareto.png")
    (sw / "summary.json").write_text("{}")
    (sw / "table.md").write_text("| id | time_ms |\n|---|---|\n| s0.5 | 12 |\n")
    (tiny / "reports" / "sweeps" / "unfinished").mkdir()  # no summary.json: left out
    multi = tiny / "reports" / "sweeps" / "multi"  # a multi-scene sweep: one entry per scene
    (multi / "water").mkdir(parents=True)
    Image.new("RGB", (30, 20), (10, 10, 200)).save(multi / "water" / "pareto.png")
    (multi / "water" / "summary.json").write_text("{}")
    (multi / "summary.json").write_text('{"scenes": {"water": {}, "lost": {}}}')
    (multi / "table.md").write_text("| scene | renderer |\n|---|---|\n| water | yt |\n")
    try:
        monkeypatch.chdir(tiny)
        cfg = load_config(read_yaml("configs/tiny.yaml", what="config"),
                          configfiles=["configs/tiny.yaml"])
        m = build_manifest(cfg, base=_rep(tiny))
        assert [s["name"] for s in m["sweeps"]] == ["demo", "multi", "multi / water"]
        page = write_report(m, tiny / "sweep_page.html", base=_rep(tiny))
        text = page.read_text()
        assert 'id="sweeps"' in text and "reports/sweeps/demo/pareto.png" in text
        assert "s0.5 | 12" in text
        assert "reports/sweeps/multi/water/pareto.png" in text and "water | yt" in text
    finally:
        shutil.rmtree(tiny / "reports" / "sweeps")


def test_snakemakes_own_report(tiny):
    """`snakemake --report` works: the figures registered with report() are in it."""
    _, out = snakemake(tiny, "--configfile", "configs/tiny.yaml", "--report", "smk_report.html")
    page = tiny / "smk_report.html"
    assert page.is_file() and page.stat().st_size > 50_000, out[-2000:]
    text = page.read_text(errors="replace")
    for needed in ("Comparison with VTK", "Transfer functions", "Colormaps", "49978_gpu_de2000.png",
                   "tf2d_prs.png"):
        assert needed in text, needed


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def test_report_in_headless_chromium(tiny):
    """The page loads with every image decoded, no console errors, and a non-blank
    screenshot (saved to tests/artifacts/workflow_report.png)."""
    if not Path(CHROMIUM).is_file():
        pytest.skip(f"no headless browser at {CHROMIUM} (Debian package 'chromium')")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    page_path = (_rep(tiny) / "index.html").resolve()
    errors = []
    shot = ROOT / "tests" / "artifacts" / "workflow_report.png"
    shot.parent.mkdir(exist_ok=True)
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("requestfailed", lambda r: errors.append(f"failed: {r.url}"))
            page.goto(page_path.as_uri(), wait_until="load")
            # lazy images: scroll everything into view, then wait for them to decode
            page.evaluate("document.querySelectorAll('img').forEach(i => i.loading = 'eager')")
            page.wait_for_function("Array.from(document.images).every(i => i.complete)",
                                   timeout=30_000)
            broken = page.evaluate("Array.from(document.images).filter(i => !i.naturalWidth)"
                                   ".map(i => i.getAttribute('src'))")
            n_images = page.evaluate("document.images.length")
            sections = page.evaluate("Array.from(document.querySelectorAll('section'))"
                                     ".map(s => s.id)")
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    assert broken == [], broken
    assert n_images >= 20
    assert errors == [], errors
    assert sections == ["scene-water-yA31", "scene-pressure-yA31", "timings", "provenance"]
    from volpipe.metrics import load_image
    pixels, _ = load_image(shot)
    assert pixels.shape[0] > 1000 and pixels.shape[1] == 1400
    assert pixels[..., :3].std() > 0.05  # text and images, not a blank page


def test_global_range_is_the_same_in_every_frame(tiny):
    rep = _rep(tiny) / "pressure" / "yA31" / "frames"
    ranges = {json.dumps(json.loads(p.read_text())["ranges"]) for p in rep.glob("*.json")}
    assert len(ranges) == 1
    stats = json.loads((tiny / "data/yA31/store/full/stats.json").read_text())
    used = json.loads(ranges.pop())["prs"]
    assert used == pytest.approx([stats["fields"]["prs"]["percentiles_positive"]["1"],
                                  stats["fields"]["prs"]["percentiles_positive"]["99.9"]])


def test_keyframed_camera_differs_between_frames(tiny):
    from PIL import Image
    d = _rep(tiny) / "water" / "yA31" / "frames"
    a = Image.open(d / "00000.png").text["volpipe:config_hash"]
    b = Image.open(d / "49978.png").text["volpipe:config_hash"]
    assert a != b


def test_rerun_does_nothing(tiny):
    _, out = snakemake(tiny, "--configfile", "configs/tiny.yaml", "-n")
    assert "Nothing to be done" in out, out[-3000:]


def test_editing_one_scene_rerenders_only_it(tiny):
    scene = tiny / "configs" / "scenes" / "water_asteroid.yaml"
    d = yaml.safe_load(scene.read_text())
    d["transfer"]["v02"]["color"] = [0.9, 0.1, 0.1]
    scene.write_text(yaml.safe_dump(d))
    _, out = snakemake(tiny, "--configfile", "configs/tiny.yaml", "-n")
    counts = job_counts(out)
    # the scene's frames and products, its VTK comparison and figures (the composed one
    # included), and the report page
    assert counts == {"render": 2, "animate": 2, "contact_sheet": 1, "reference": 2, "compare": 2,
                      "tf_figure": 2, "scene_figure": 1, "report": 1, "all": 1}, out[-3000:]
    assert "reports/tiny/water/yA31/frames/00000.png" in out
    assert "output: reports/tiny/pressure" not in out
    before = {p: p.stat().st_mtime_ns for p in (_rep(tiny) / "pressure").rglob("*.png")}
    snakemake(tiny, "--configfile", "configs/tiny.yaml", "--cores", "2")
    after = {p: p.stat().st_mtime_ns for p in (_rep(tiny) / "pressure").rglob("*.png")}
    assert before == after
    _, out = snakemake(tiny, "--configfile", "configs/tiny.yaml", "-n")
    assert "Nothing to be done" in out


def test_failed_job_leaves_nothing_taken_as_done(tiny):
    """A job that dies midway leaves no output under its final name, and a rerun retries it."""
    npy = tiny / "data/yA31/store/full/00000/v02.npy"
    saved = npy.read_bytes()
    st = npy.stat()
    frame = "reports/tiny/water/yA31/frames/00000.png"
    try:
        npy.write_bytes(saved[:200])  # a truncated store file: the render job fails reading it
        os.utime(npy, ns=(st.st_atime_ns, st.st_mtime_ns))
        rc, out = snakemake(tiny, "--configfile", "configs/tiny.yaml", "--cores", "1",
                            "--forcerun", frame, "--", frame, check=False)
        assert rc != 0
        assert not (tiny / frame).exists()
        assert not [p for p in (tiny / frame).parent.iterdir() if p.name.startswith(".")]
        assert "v02.npy" in (tiny / "logs/tiny/render/water_yA31_00000.log").read_text()
        _, out = snakemake(tiny, "--configfile", "configs/tiny.yaml", "-n")
        assert job_counts(out).get("render") == 1 and f"output: {frame}" in out
    finally:
        npy.write_bytes(saved)
        os.utime(npy, ns=(st.st_atime_ns, st.st_mtime_ns))
    snakemake(tiny, "--configfile", "configs/tiny.yaml", "--cores", "2")
    assert (tiny / frame).exists()


@pytest.mark.parametrize("edit, expect", [
    (lambda c: c["scenes"]["water"].__setitem__("rnages", {}), r"scenes\.water.*'rnages'.*allowed keys"),
    (lambda c: c["animate"].__setitem__("fps", "fast"), r"animate\.fps.*'fast'.*expected type number"),
    (lambda c: c["scenes"]["pressure"]["ranges"]["prs"].__setitem__("mode", "globl"),
     r"scenes\.pressure\.ranges\.prs\.mode.*'globl'.*\['fixed', 'global', 'timestep'\]"),
])
def test_bad_config_stops_before_any_job(tmp_path, edit, expect):
    _copy_configs(tmp_path)
    cfg = yaml.safe_load((tmp_path / "configs/tiny.yaml").read_text())
    edit(cfg)
    (tmp_path / "configs/bad.yaml").write_text(yaml.safe_dump(cfg))
    rc, out = snakemake(tmp_path, "--configfile", "configs/bad.yaml", "--cores", "1", check=False)
    assert rc != 0
    assert re.search(expect, out), out[-3000:]
    assert not (tmp_path / "data").exists() and not (tmp_path / "logs").exists()


def test_lint_is_clean_except_the_conda_advice(tmp_path):
    """The one lint left asks for a conda env per rule: volpipe runs in the project's venv
    (README install), and every image records the versions it was made with."""
    _copy_configs(tmp_path)
    rc, out = snakemake(tmp_path, "--configfile", "configs/tiny.yaml", "--lint", check=False)
    items = re.findall(r"^\s+\* (.+?):?$", out, flags=re.M)
    assert items, out[-2000:]
    assert all(i.startswith("Specify a conda environment or container") for i in items), items


def _contest_dirs(tmp_path):
    """Small synthetic files named like the contest's, for two runs."""
    from volpipe.synth import write_run
    ids = [0, 4566, 8948, 16118, 24095, 32088, 44009]
    dirs = {}
    for run in ("yA31", "yB31"):
        d = tmp_path / "contest" / run
        d.mkdir(parents=True)
        for i in ids:
            (path,) = write_run(d, run=run, resolution=16, timesteps=[i], fields="v02,v03,tev,prs",
                                progress=False)
            path.rename(d / f"pv_insitu_300x300x300_{i:05d}.vti")
        dirs[run] = d
    return dirs, ids


def test_contest_config_plans_against_contest_named_files(tmp_path):
    dirs, ids = _contest_dirs(tmp_path)
    _copy_configs(tmp_path)
    cfg = yaml.safe_load((tmp_path / "configs/contest.yaml").read_text())
    for run, d in dirs.items():
        cfg["runs"][run]["dir"] = str(d)
    cfg["runs"]["yA31"]["select"] = {"first": 4566, "stride": 2}   # 4566, 16118, 32088
    cfg["runs"]["yB31"]["select"] = {"ids": [8948, 44009]}
    (tmp_path / "configs/contest.yaml").write_text(yaml.safe_dump(cfg))
    _, out = snakemake(tmp_path, "--configfile", "configs/contest.yaml", "-n")
    counts = job_counts(out)
    assert counts["convert"] == 5 and counts["stats"] == 2 and counts["gradients"] == 5
    assert counts["render"] == 3 * 5 and counts["animate"] == 3 * 2 * 2
    assert "synth" not in counts
    assert "pv_insitu_300x300x300_16118.vti" in out
    # and on a cluster: the SLURM profile plans the same jobs with per-rule resources
    _, out = snakemake(tmp_path, "--configfile", "configs/contest.yaml", "--profile",
                       ROOT / "workflow/profiles/slurm", "-n")
    assert job_counts(out)["render"] == 15
    assert re.search(r"resources: .*mem_mb=\d+", out)


def test_slurm_profile_plans_the_tiny_config(tmp_path):
    _copy_configs(tmp_path)
    _, out = snakemake(tmp_path, "--configfile", "configs/tiny.yaml", "--profile",
                       ROOT / "workflow/profiles/slurm", "-n")
    counts = job_counts(out)
    assert counts["synth"] == 2 and counts["render"] == 2 and counts["render_orbit"] == 4
    assert counts["gradients"] == 2  # prs is shaded: its gradient statistics per timestep
    m = re.findall(r"rule render(?:_orbit)?:.*?resources: ([^\n]+)", out, flags=re.S)
    assert m and all("mem_mb=" in r and "runtime=" in r for r in m)


def test_composed_figures_name_fields_units_and_timesteps(tiny):
    """The figure rule's PDF keeps the legends' field names and units and the frame labels as
    text; water has keyframes (legends per timestep), pressure global ranges (one legend)."""
    if shutil.which("pdftotext") is None:
        pytest.skip("pdftotext missing (Debian package poppler-utils; .ci/run installs it)")
    rep = _rep(tiny)
    text = {s: subprocess.run(["pdftotext", str(rep / s / "yA31" / f"{s}_yA31_figure.pdf"), "-"],
                              capture_output=True, text=True, check=True).stdout
            for s in ("water", "pressure")}
    assert "yA31 timestep 0" in text["water"] and "yA31 timestep 49978" in text["water"]
    assert "v02, water [volume fraction]" in text["water"]
    assert text["pressure"].count("prs, pressure [µbar]") == 1
    assert "km" in text["pressure"] and "t = " in text["pressure"]  # scale bar, sim time
