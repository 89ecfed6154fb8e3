"""``volpipe workflow ...``: the workflow's own job steps and helpers.

- ``volpipe workflow render --spec JSON --store DIR --out x.png [--exr x.exr] [--stats s.json]``
  renders one frame from a job spec (what the Snakemake render rule runs);
- ``volpipe workflow synth --model yA31 --resolution N --timestep ID --out DIR`` writes one
  synthetic timestep (what the synth rule runs);
- ``volpipe workflow gradients --store DIR --field F --out F.gradient.json`` records |grad f|
  statistics and the (value, |grad f|) histogram (what the gradients rule runs);
- ``volpipe workflow check CONFIG`` validates a config and prints the planned jobs;
- ``volpipe workflow run CONFIG [-- SNAKEMAKE ARGS]`` runs Snakemake on a config.
"""
from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("workflow", help="the Snakemake workflow: run, check, job steps",
                              description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="workflow_command", metavar="STEP")

    r = sub.add_parser("render", help="render one frame from a job spec (used by the render rule)")
    r.add_argument("--spec", required=True, help="job spec as JSON (or @file.json)")
    r.add_argument("--store", required=True, metavar="DIR", help="the timestep's store entry")
    r.add_argument("--out", required=True, metavar="FILE.png")
    r.add_argument("--exr", default=None, metavar="FILE.exr")
    r.add_argument("--stats", default=None, metavar="FILE.json", help="the run's stats.json")
    r.add_argument("--json", default=None, metavar="FILE.json", help="sidecar with resolved ranges")
    r.set_defaults(func=_render)

    y = sub.add_parser("synth", help="generate one synthetic timestep file (used by the synth rule)")
    y.add_argument("--model", default="yA31", help="yA31 (direct impact) or yB31 (airburst)")
    y.add_argument("--resolution", type=int, default=128)
    y.add_argument("--timestep", type=int, required=True, help="timestep id (0..49978)")
    y.add_argument("--seed", type=int, default=0)
    y.add_argument("--fields", default=None, help="comma-separated fields (default: the generator's)")
    y.add_argument("--out", required=True, metavar="DIR",
                   help="directory; the file is named like the contest's")
    y.set_defaults(func=_synth)

    g = sub.add_parser("gradients", help="gradient-magnitude statistics of one field of a store entry")
    g.add_argument("--store", required=True, metavar="DIR", help="store entry")
    g.add_argument("--field", required=True)
    g.add_argument("--out", required=True, metavar="FILE.json")
    g.add_argument("--bins", type=int, default=128, help="bins per axis of the (value, |grad|) histogram")
    g.set_defaults(func=_gradients)

    c = sub.add_parser("check", help="validate a config and summarise its jobs")
    c.add_argument("config", metavar="CONFIG.yaml")
    c.set_defaults(func=_check)

    x = sub.add_parser("run", help="run the Snakemake workflow on a config (local profile)")
    x.add_argument("config", metavar="CONFIG.yaml")
    x.add_argument("--cores", type=int, default=2)
    x.add_argument("snakemake_args", nargs="*", help="further Snakemake arguments (after --)")
    x.set_defaults(func=_run)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _render(args) -> int:
    import json
    from pathlib import Path
    from ..workflow.stages import render_job
    text = Path(args.spec[1:]).read_text() if args.spec.startswith("@") else args.spec
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--spec: not valid JSON ({exc})") from None
    render_job(spec, args.store, args.out, out_exr=args.exr, stats=args.stats, out_json=args.json)
    return 0


def _synth(args) -> int:
    from ..synth import DEFAULT_FIELDS, write_run
    fields = args.fields.split(",") if args.fields else DEFAULT_FIELDS
    paths = write_run(args.out, run=args.model, resolution=args.resolution,
                      timesteps=[args.timestep], seed=args.seed, fields=fields, progress=True)
    print(f"wrote {paths[0]}", file=sys.stderr)
    return 0


def _gradients(args) -> int:
    from ..workflow.stages import gradient_stats
    if args.bins < 2:
        raise ValueError(f"--bins {args.bins}: expected at least 2")
    gradient_stats(args.store, args.field, args.out, bins=args.bins)
    return 0


def _check(args) -> int:
    from ..workflow import plan
    from ..workflow.config import load_config
    cfg = load_config(args.config)
    print(f"config {args.config!r} is valid: name {cfg['name']!r}")
    for run in cfg["runs"]:
        ids = plan.run_ids(cfg, run)
        print(f"  run {run}: {len(ids)} timesteps ({ids[0]}..{ids[-1]}), "
              f"fields {plan.fields_for_run(cfg, run)}")
    for s in cfg["scenes"]:
        n = sum(len(plan.frame_paths(cfg, s, r)) for r in plan.scene_runs(cfg, s))
        print(f"  scene {s}: {n} frames over runs {plan.scene_runs(cfg, s)}")
    return 0


def _run(args) -> int:
    import os
    import subprocess
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(root / "Snakefile"),
           "--configfile", args.config, "--cores", str(args.cores),
           "--profile", str(root / "workflow" / "profiles" / "local"), *args.snakemake_args]
    print(" ".join(cmd), file=sys.stderr)
    return subprocess.call(cmd, env=os.environ.copy())
