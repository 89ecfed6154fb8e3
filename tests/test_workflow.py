"""The Snakemake workflow end to end on configs/tiny.yaml (32³, 2 timesteps, 2 scenes, one of
them orbiting with two cameras), in a temporary directory, with the Snakemake of this venv.

Runs the whole pipeline once (about 10-20 s on 2 cores with warm Numba caches), then checks
the outputs, incrementality, scene edits, config errors, lint and the contest/SLURM plans.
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


def snakemake(workdir: Path, *args, check=True, timeout=900):
    env = dict(os.environ)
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
    work = tmp_path_factory.mktemp("wf")
    _copy_configs(work)
    snakemake(work, "--configfile", "configs/tiny.yaml", "--profile",
              ROOT / "workflow/profiles/local", "--cores", "2")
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
    assert counts == {"render": 2, "animate": 2, "contact_sheet": 1, "all": 1}, out[-3000:]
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
    (lambda c: c["animate"].__setitem__("fps", "fast"), r"animate\.fps.*'fast'.*expected number"),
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
