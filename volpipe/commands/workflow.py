"""``volpipe workflow ...``: the workflow's own job steps and helpers.

- ``volpipe workflow render --spec JSON --store DIR --out x.png [--exr x.exr] [--stats s.json]``
  renders one frame from a job spec (what the Snakemake render rule runs);
- ``volpipe workflow synth --model yA31 --resolution N --timestep ID --out DIR`` writes one
  synthetic timestep (what the synth rule runs);
- ``volpipe workflow gradients --store DIR --field F --out F.gradient.json`` records |grad f|
  statistics and the (value, |grad f|) histogram (what the gradients rule runs);
- ``volpipe workflow figure --spec J --store D --frame F ... --out fig.pdf`` composes one
  scene's figure over timesteps; ``volpipe workflow legend`` draws its legends as a PNG;
- ``volpipe workflow check CONFIG`` validates a config and prints the planned jobs;
- ``volpipe workflow run CONFIG [-- SNAKEMAKE ARGS]`` runs Snakemake on a config, its
  local jobs forked from a job server (``volpipe workflow serve``, volpipe/jobserver.py).
"""
from __future__ import annotations

import sys


def register(subparsers) -> None:
    """Add ``volpipe workflow`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; each step sets ``func``.
    """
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
    r.add_argument("--gradient", action="append", default=[], metavar="FIELD=PATH",
                   help="a cached gradient (<field>.grad.npy) for the renderer (repeatable)")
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
    g.add_argument("--cache", default=None, metavar="FIELD.grad.npy",
                   help="also write the gradient (3, nz, ny, nx) float32 here, for render jobs")
    g.set_defaults(func=_gradients)

    f = sub.add_parser("reference", help="render a job spec through pyvista/VTK (the reference rule)")
    f.add_argument("--spec", required=True, help="job spec as JSON (or @file.json)")
    f.add_argument("--store", required=True, metavar="DIR", help="the timestep's store entry")
    f.add_argument("--mapper", choices=("gpu", "fixed_point", "smart"), default="gpu")
    f.add_argument("--repeats", type=int, default=3, help="timed renders after the first")
    f.add_argument("--out", required=True, metavar="FILE.png")
    f.add_argument("--exr", default=None, metavar="FILE.exr")
    f.add_argument("--stats", default=None, metavar="FILE.json", help="the run's stats.json")
    f.add_argument("--json", default=None, metavar="FILE.json", help="sidecar with VTK timings")
    f.set_defaults(func=_reference)

    t = sub.add_parser("figures", help="transfer-function figures of a job spec (the figures rule)")
    t.add_argument("--spec", required=True, help="job spec as JSON (or @file.json)")
    t.add_argument("--store", required=True, metavar="DIR", help="the timestep's store entry")
    t.add_argument("--stats", required=True, metavar="FILE.json", help="the run's stats.json")
    t.add_argument("--figure", action="append", default=[], metavar="KIND:FIELD=PATH",
                   help="tf:<field>=out.png or tf2d:<field>=out.png (repeatable)")
    t.add_argument("--gradient-json", action="append", default=[], metavar="FIELD=PATH",
                   help="the gradients stage's JSON of a field (for tf2d figures)")
    t.set_defaults(func=_figures)

    fg = sub.add_parser("figure", help="one scene's composed figure over timesteps (the figure rule)")
    fg.add_argument("--spec", action="append", required=True, metavar="JSON",
                    help="job spec of one timestep, as JSON or @file.json (repeatable, in order)")
    fg.add_argument("--store", action="append", required=True, metavar="DIR",
                    help="that timestep's store entry (repeatable, same order)")
    fg.add_argument("--frame", action="append", required=True, metavar="FRAME.exr",
                    help="that timestep's rendered frame, EXR or PNG (repeatable, same order)")
    fg.add_argument("--stats", default=None, metavar="FILE.json", help="the run's stats.json")
    fg.add_argument("--settings", default="{}", metavar="JSON",
                    help="the config's figure section as JSON")
    fg.add_argument("--title", default=None)
    fg.add_argument("--out", action="append", required=True, metavar="FIG.pdf",
                    help="figure file .pdf, .svg or .png (repeatable)")
    fg.set_defaults(func=_figure)

    lg = sub.add_parser("legend", help="a scene's legends as one PNG (the legend rule)")
    lg.add_argument("--spec", required=True, help="job spec as JSON (or @file.json)")
    lg.add_argument("--store", required=True, metavar="DIR", help="the timestep's store entry")
    lg.add_argument("--stats", default=None, metavar="FILE.json", help="the run's stats.json")
    lg.add_argument("--width-px", type=int, default=None, help="image width (default 2 x frame width)")
    lg.add_argument("--out", required=True, metavar="LEGEND.png")
    lg.set_defaults(func=_legend)

    m = sub.add_parser("colormap", help="verify a colormap and draw its figure (the colormap rule)")
    m.add_argument("name")
    m.add_argument("--out", required=True, metavar="FILE.png")
    m.add_argument("--json", required=True, metavar="FILE.json", help="verifier numbers")
    m.set_defaults(func=_colormap)

    h = sub.add_parser("report", help="write a config's report manifest and HTML page")
    h.add_argument("config", metavar="CONFIG",
                   help="a config file (YAML), or the validated config as JSON text / @file.json")
    h.add_argument("--out", default=None, metavar="index.html",
                   help="default <reports_dir>/<name>/index.html")
    h.add_argument("--manifest", default=None, metavar="manifest.json",
                   help="default next to the page")
    h.add_argument("--config-path", default=None, help="the config file to show and hash")
    h.add_argument("--embed", action="store_true", help="embed images as data URIs")
    h.set_defaults(func=_report)

    c = sub.add_parser("check", help="validate a config and summarise its jobs")
    c.add_argument("config", metavar="CONFIG.yaml")
    c.set_defaults(func=_check)

    x = sub.add_parser("run", help="run the Snakemake workflow on a config (local profile)")
    x.add_argument("config", metavar="CONFIG.yaml")
    x.add_argument("--cores", type=int, default=2)
    x.add_argument("--no-job-server", action="store_true",
                   help="run every job in its own fresh Python process instead of forking it "
                        "from a job server that loaded volpipe once (volpipe/jobserver.py)")
    x.add_argument("snakemake_args", nargs="*", help="further Snakemake arguments (after --)")
    x.set_defaults(func=_run)

    sv = sub.add_parser("serve", help="the job server `workflow run` starts: volpipe loaded "
                                      "once, each local job a fork of it")
    sv.add_argument("--config", metavar="CONFIG.yaml",
                    help="a workflow config whose scenes' kernels are loaded first")
    sv.set_defaults(func=_serve)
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
    render_job(spec, args.store, args.out, out_exr=args.exr, stats=args.stats, out_json=args.json,
               gradients=_pairs(args.gradient, "--gradient"))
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
    gradient_stats(args.store, args.field, args.out, bins=args.bins, cache_out=args.cache)
    return 0


def _spec(text: str) -> dict:
    import json
    from pathlib import Path
    text = Path(text[1:]).read_text() if text.startswith("@") else text
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--spec: not valid JSON ({exc})") from None


def _pairs(items, opt: str) -> dict:
    out = {}
    for it in items:
        k, sep, v = it.partition("=")
        if not sep or not k or not v:
            raise ValueError(f"{opt} {it!r}: expected KEY=PATH")
        out[k] = v
    return out


def _reference(args) -> int:
    from ..workflow.stages import reference_job
    if args.repeats < 1:
        raise ValueError(f"--repeats: got {args.repeats}, expected an integer >= 1")
    reference_job(_spec(args.spec), args.store, args.out, mapper=args.mapper,
                  repeats=args.repeats, out_exr=args.exr, stats=args.stats, out_json=args.json)
    return 0


def _figures(args) -> int:
    from ..workflow.stages import transfer_figures
    figs = _pairs(args.figure, "--figure")
    if not figs:
        raise ValueError("--figure: give at least one tf:<field>=PATH or tf2d:<field>=PATH")
    transfer_figures(_spec(args.spec), args.store, figs, stats=args.stats,
                     gradient_json=_pairs(args.gradient_json, "--gradient-json"))
    return 0


def _figure(args) -> int:
    import json
    from ..workflow.figures import scene_figure
    try:
        settings = json.loads(args.settings)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--settings: not valid JSON ({exc})") from None
    scene_figure([_spec(s) for s in args.spec], args.store, args.frame, args.out,
                 settings=settings, stats=args.stats, title=args.title)
    return 0


def _legend(args) -> int:
    from ..workflow.figures import legend_image
    legend_image(_spec(args.spec), args.store, args.out, stats=args.stats, width_px=args.width_px)
    return 0


def _colormap(args) -> int:
    from ..workflow.stages import colormap_figure
    colormap_figure(args.name, args.out, args.json)
    return 0


def _report(args) -> int:
    import json
    from pathlib import Path
    from ..workflow import plan
    from ..workflow.config import load_config, read_yaml
    from ..workflow.report import report_job
    if args.config.startswith(("@", "{")):
        text = Path(args.config[1:]).read_text() if args.config.startswith("@") else args.config
        try:
            cfg = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"report: the validated config is not valid JSON ({exc})") from None
        cfg_path = args.config_path
    else:
        cfg = load_config(read_yaml(args.config, what="config file"), configfiles=[args.config])
        cfg_path = args.config_path or args.config
    out = args.out or plan.report_path(cfg)
    man = args.manifest or str(Path(out).with_name("manifest.json"))
    report_job(cfg, out, manifest_out=man, config_path=cfg_path, embed=args.embed or None)
    print(f"wrote {out}", file=sys.stderr)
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
        cmp = {r: plan.compare_ids(cfg, s, r) for r in plan.scene_runs(cfg, s)}
        if any(cmp.values()):
            print(f"    compared with VTK ({', '.join(plan.compare_settings(cfg, s)['mappers'])}) "
                  f"at {cmp}")
    if cfg["report"]["enabled"]:
        print(f"  report: {plan.report_path(cfg)}")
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
    if args.no_job_server:
        return subprocess.call(cmd, env=os.environ.copy())
    from ..jobserver import started
    with started(args.config) as env:
        return subprocess.call(cmd, env=env)


def _serve(args) -> int:
    import os
    from ..jobserver import ENV_SOCKET, ENV_TOKEN, serve
    path, token = os.environ.get(ENV_SOCKET), os.environ.get(ENV_TOKEN)
    if not path or not token:
        raise ValueError(f"{ENV_SOCKET} and {ENV_TOKEN}: both must be set (`volpipe workflow "
                         "run` sets them); the job server needs a socket path and a token")
    from ..cli import main
    serve(path, token, run=main, config=args.config)
    return 0
