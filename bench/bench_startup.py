"""What a fresh ``volpipe render`` process pays outside its kernel and its image write.

Runs ``python -m volpipe.cli render SCENE INPUT --out TMP.png --timings`` ``--rounds`` times
in each source tree given (alternating, so that a change of the machine's load falls on
all of them), after one untimed run per tree that fills its Numba cache, and prints per tree
the median and range of ``--timings``' total, render (the kernel), write and *outside* =
total − render − write: the process's start-up, imports, scene, read and kernel set-up
(issue 14's goal: ≤ 0.5 s for ``configs/scenes/water_asteroid.yaml`` on a 128³ timestep).

Usage (from the repository root; ``OLD`` a worktree of another commit)::

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python bench/bench_startup.py \\
        --input ../shared/data/yA31/input/pv_insitu_128x128x128_07140.vti --trees . OLD

Each tree's own sources run (``python -m`` from its root), with this interpreter.
Not a test: the numbers depend on the machine.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

_LINE = re.compile(r"render (?P<render>[\d.]+) s\s+write (?P<write>[\d.]+) s\s+"
                   r"total (?P<total>[\d.]+) s")


def one(tree: Path, scene: str, vti: str, out: str) -> dict:
    """One timed process in ``tree``; its ``--timings`` seconds."""
    # with bytecode, as an installed volpipe runs (PYTHONDONTWRITEBYTECODE would make every
    # process compile volpipe's modules from source: ~0.1 s more)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    p = subprocess.run([sys.executable, "-m", "volpipe.cli", "render", scene, vti, "--out", out,
                        "--timings"], cwd=tree, capture_output=True, text=True, timeout=900,
                       env=env)
    m = _LINE.search(p.stderr)
    if p.returncode != 0 or not m:
        raise SystemExit(f"{tree}: volpipe render failed ({p.returncode}):\n{p.stderr[-2000:]}")
    t = {k: float(v) for k, v in m.groupdict().items()}
    t["outside"] = t["total"] - t["render"] - t["write"]
    return t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="configs/scenes/water_asteroid.yaml")
    ap.add_argument("--input", required=True, help="a .vti timestep (absolute or from here)")
    ap.add_argument("--trees", nargs="+", default=["."], help="source trees (default: this)")
    ap.add_argument("--rounds", type=int, default=10)
    a = ap.parse_args(argv)
    trees = [Path(t).resolve() for t in a.trees]
    vti = str(Path(a.input).resolve())
    res = {t: [] for t in trees}
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "x.png")
        for t in trees:
            one(t, a.scene, vti, out)  # fills this tree's cache entries
        for _ in range(a.rounds):
            for t in trees:
                res[t].append(one(t, a.scene, vti, out))
    load = os.getloadavg()
    print(f"{a.rounds} rounds, load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; seconds, "
          "median [min–max]")
    for t, rs in res.items():
        cols = []
        for k in ("outside", "render", "write", "total"):
            v = [r[k] for r in rs]
            cols.append(f"{k} {statistics.median(v):.3f} [{min(v):.3f}–{max(v):.3f}]")
        print(f"{t}: " + "  ".join(cols))
    return 0


if __name__ == "__main__":
    sys.exit(main())
