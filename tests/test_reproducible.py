"""Reproducible bytes and no leftovers (docs/hostile.md): the same scene, input and seed give
byte-identical PNG and EXR files (timings live in the JSON sidecar, EXR has no DateTime);
an image and its sidecar appear together or not at all; temporaries a killed writer left
are removed at the next run of the same target."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from hostile import leftovers, run_cli

from volpipe.io import write
from volpipe.io.images import read_image
from volpipe.volume import Grid, Timestep, Volume

SCENE = ("fields: [v]\ntransfer: {v: {range: [0, 1], colormap: viridis,\n"
         "  opacity: [[0, 0], [1, 0.6]]}}\nimage: {width: 20, height: 14}\n"
         "render: {step: 0.7, jitter: true, seed: 11}\n")


@pytest.fixture
def job(tmp_path):
    g = Grid((9, 8, 7), spacing=(1.0, 1.2, 0.8))
    rng = np.random.default_rng(0)
    write(Timestep({"v": Volume(rng.random(g.shape, dtype=np.float32), g, name="v")}),
          tmp_path / "v.vti")
    (tmp_path / "s.yaml").write_text(SCENE)
    return tmp_path


def _digest(p) -> str:
    return hashlib.sha256(open(p, "rb").read()).hexdigest()


def _render(capsys, d, name="x"):
    rc, err = run_cli(capsys, "render", d / "s.yaml", d / "v.vti", "--out", d / f"{name}.png",
                      "--exr", d / f"{name}.exr")
    assert rc == 0, err
    return d / f"{name}.png", d / f"{name}.exr", d / f"{name}.json"


def test_same_scene_input_and_seed_give_identical_bytes(job, capsys):
    png1, exr1, side1 = _render(capsys, job, "a")
    time.sleep(1.1)  # a clock in the metadata would now differ (EXR DateTime has 1 s steps)
    png2, exr2, side2 = _render(capsys, job, "b")
    assert _digest(png1) == _digest(png2) and _digest(exr1) == _digest(exr2)
    for p in (png1, exr1):
        meta = read_image(p)[1]
        assert "DateTime" not in meta
        assert not [k for k in meta if k.endswith("_s")]  # no timings in the image
        assert meta["volpipe:scene_hash"] and meta["volpipe:samples"]
    side = json.loads(side1.read_text())  # the timings are here instead
    assert side["timings"]["render_s"] > 0 and "volpipe:render_s" in side["image_metadata"]
    assert side["stats"]["samples"] == int(read_image(png1)[1]["volpipe:samples"])
    # a different seed changes the pixels, hence the bytes: the comparison can fail
    (job / "s.yaml").write_text(SCENE.replace("seed: 11", "seed: 12"))
    png3, _, _ = _render(capsys, job, "c")
    assert _digest(png3) != _digest(png1)


def test_images_and_sidecar_appear_together_or_not_at_all(job, capsys, monkeypatch):
    png, exr, side = _render(capsys, job)
    old = {p: p.read_bytes() for p in (png, exr, side)}
    import volpipe.io.images as images

    def broken(*a, **k):
        raise OSError("disk full (simulated)")
    monkeypatch.setattr(images, "write_png", broken)
    rc, err = run_cli(capsys, "render", job / "s.yaml", job / "v.vti", "--out", png,
                      "--exr", exr)
    assert rc == 2 and "disk full" in err
    assert {p: p.read_bytes() for p in old} == old  # the old set untouched
    assert not leftovers(job)


def test_a_kill_between_renames_leaves_no_mix_of_old_and_new(job, capsys, monkeypatch):
    png, exr, side = _render(capsys, job)
    import volpipe.io._common as common
    real, calls = os.replace, []

    def dies_on_second(src, dst):
        if os.fspath(dst) in map(os.fspath, (png, exr, side)):  # the set's final renames
            calls.append(dst)
        if len(calls) == 2:
            raise KeyboardInterrupt  # stands for the kill
        return real(src, dst)
    monkeypatch.setattr(common.os, "replace", dies_on_second)
    with pytest.raises(KeyboardInterrupt):
        run_cli(capsys, "render", job / "s.yaml", job / "v.vti", "--out", png, "--exr", exr)
    monkeypatch.setattr(common.os, "replace", real)
    assert exr.exists() and not png.exists() and not side.exists()  # new EXR, no old PNG
    assert not leftovers(job)


def test_temporaries_of_a_killed_writer_are_cleaned_at_the_next_run(job, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = [job / f".x.png.{dead.pid}.abcd1234.tmp.png", job / f".x.json.{dead.pid}.q9.tmp.json",
             job / f".x.exr.{dead.pid}.zz.tmp.exr"]
    live = job / f".x.png.{os.getpid()}.live0000.tmp.png"  # a writer still running: kept
    other = job / f".y.png.{dead.pid}.abcd1234.tmp.png"     # another target: not ours to clean
    for p in stale + [live, other]:
        p.write_bytes(b"half")
    _render(capsys, job)
    assert not any(p.exists() for p in stale)
    assert live.exists() and other.exists()
