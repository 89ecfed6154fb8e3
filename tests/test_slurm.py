"""The workflow on a real Slurm: configs/tiny.yaml through workflow/profiles/slurm and the
SLURM executor plugin, on a single-node Slurm started here by scripts/slurm_local.sh
(Debian's slurm-wlm + munge, installed with apt-get when missing; needs root).

It takes minutes (every job is an sbatch submission that starts Snakemake and an srun step),
so it runs only with ``VOLPIPE_SLURM_TEST=1`` (docs/workflow.md, "Testing on a real Slurm"):

    VOLPIPE_SLURM_TEST=1 python -m pytest -q tests/test_slurm.py

Checks that every job went through sbatch and completed in Slurm, and that the frames,
gradients and statistics equal those of a local run of the same config.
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

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "slurm_local.sh"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(os.environ.get("VOLPIPE_SLURM_TEST") != "1",
                       reason="a real Slurm takes minutes: set VOLPIPE_SLURM_TEST=1 to run it"),
    pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                       reason="starting slurmctld/slurmd/munged needs root"),
]


def _env(**extra) -> dict:
    env = dict(os.environ)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    env.setdefault("MPLBACKEND", "Agg")
    env.update(extra)
    return env


def _snakemake(work: Path, *args, env=None, timeout=1800) -> str:
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(work), "--configfile", "configs/tiny.yaml", *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env or _env(), cwd=work,
                          timeout=timeout)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"snakemake failed ({proc.returncode}):\n{out[-6000:]}"
    return out


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    state = tmp_path_factory.mktemp("slurm")
    proc = subprocess.run(["bash", str(SCRIPT), "start", str(state)], capture_output=True,
                          text=True, timeout=900)
    try:
        assert proc.returncode == 0, f"slurm_local.sh start failed:\n{proc.stderr[-4000:]}"
        pids = dict(line.split() for line in (state / "pids").read_text().splitlines())
        assert set(pids) == {"munged", "slurmctld", "slurmd"}
        yield {"dir": state, "env": _env(SLURM_CONF=str(state / "slurm.conf")),
               "pids": {k: int(v) for k, v in pids.items()}}
    finally:
        subprocess.run(["bash", str(SCRIPT), "stop", str(state)], timeout=120)


@pytest.fixture(scope="module")
def runs(slurm, tmp_path_factory):
    local, cluster = tmp_path_factory.mktemp("local"), tmp_path_factory.mktemp("cluster")
    for w in (local, cluster):
        shutil.copytree(ROOT / "configs", w / "configs")
    _snakemake(local, "--profile", ROOT / "workflow/profiles/local", "--cores", "2")
    log = _snakemake(cluster, "--profile", ROOT / "workflow/profiles/slurm",
                     "--slurm-status-command", "squeue",
                     "--slurm-init-seconds-before-status-checks", "2", "--jobs", "8",
                     "--slurm-keep-successful-logs",
                     env=slurm["env"])
    return local, cluster, log


def _job_states(env, ids) -> dict[str, str]:
    out = {}
    for jid in ids:
        p = subprocess.run(["scontrol", "show", "job", jid], capture_output=True, text=True,
                           env=env)
        m = re.search(r"JobState=(\S+)", p.stdout)
        out[jid] = m.group(1) if m else f"unknown ({p.stderr.strip()})"
    return out


def test_every_job_went_through_sbatch_and_completed(slurm, runs):
    _, cluster, log = runs
    ids = re.findall(r"has been submitted with SLURM jobid (\d+)", log)
    planned = int(re.search(r"^total\s+(\d+)$", log, re.M).group(1))
    # Every job but the target rule 'all' (a local rule) was a Slurm job.
    assert len(ids) == len(set(ids)) == planned - 1
    assert set(_job_states(slurm["env"], ids).values()) == {"COMPLETED"}
    # Each Slurm job log shows Snakemake running the job on the Slurm node (jobstep executor).
    logs = list((cluster / ".snakemake" / "slurm_logs").rglob("*.log"))
    assert len(logs) == len(ids)
    assert all("--executor slurm-jobstep" in p.read_text() for p in logs)


def _outputs(work: Path) -> list[str]:
    skip = (".snakemake", "logs", "configs")
    return sorted(str(p.relative_to(work)) for p in work.rglob("*")
                  if p.is_file() and p.relative_to(work).parts[0] not in skip)


def test_outputs_equal_a_local_run(runs):
    import OpenImageIO as oiio
    from PIL import Image
    local, cluster, _ = runs
    files = _outputs(local)
    assert files == _outputs(cluster)
    frames = [f for f in files if "/frames/" in f]
    assert len(frames) >= 12
    for f in frames:
        a, b = local / f, cluster / f
        if f.endswith(".png"):
            np.testing.assert_array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b)), f)
        elif f.endswith(".exr"):
            np.testing.assert_array_equal(oiio.ImageBuf(str(a)).get_pixels(),
                                          oiio.ImageBuf(str(b)).get_pixels(), f)
        elif f.endswith(".json"):
            ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
            for k in ("config_hash", "scene_hash", "ranges", "timestep", "camera"):
                assert ja[k] == jb[k], (f, k)
    for f in files:
        if f.endswith((".npy", "stats.json")) and "store" in f:
            if f.endswith(".npy"):
                np.testing.assert_array_equal(np.load(local / f), np.load(cluster / f), f)
            else:
                sa, sb = (json.loads((w / f).read_text())["fields"] for w in (local, cluster))
                assert {k: v["percentiles"] for k, v in sa.items()} == \
                       {k: v["percentiles"] for k, v in sb.items()}


def test_stop_ends_every_daemon_it_started(slurm, runs):
    subprocess.run(["bash", str(SCRIPT), "stop", str(slurm["dir"])], check=True, timeout=120)
    for name, pid in slurm["pids"].items():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    assert not (slurm["dir"] / "pids").exists()
    assert not os.path.lexists("/etc/slurm/slurm.conf")
