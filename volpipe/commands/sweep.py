"""``volpipe sweep ...``: the speed/accuracy sweep's jobs (see docs/sweep.md)."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``volpipe sweep`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``sweep`` sets ``func``.
    """
    p = subparsers.add_parser("sweep", help="speed/accuracy sweeps (points, peers, reference, "
                              "collect, recommend)",
                              description="The jobs of a sweep config (configs/sweeps/*.yaml); "
                              "the workflow (workflow/rules/sweep.smk) runs them.")
    sub = p.add_subparsers(dest="sweep_command", metavar="ACTION", required=True)
    scene_help = "the scene of a multi-scene sweep (its `scenes` key)"
    q = sub.add_parser("plan", help="validate CONFIG and list its scenes and point and peer ids")
    q.add_argument("config")
    q.set_defaults(func=_plan)
    q = sub.add_parser("reference", help="the converged reference of one timestep")
    q.add_argument("config")
    q.add_argument("--scene", help=scene_help)
    q.add_argument("--timestep", type=int, required=True)
    q.add_argument("--exr", required=True)
    q.add_argument("--json", required=True)
    q.set_defaults(func=_reference)
    for name, helptext in (("point", "time and score one volpipe point"),
                           ("peer", "time and score one VTK or yt peer")):
        q = sub.add_parser(name, help=helptext)
        q.add_argument("config")
        q.add_argument("--scene", help=scene_help)
        q.add_argument("--id", required=True)
        q.add_argument("--timestep", type=int, required=True)
        q.add_argument("--reference", required=True, metavar="REF.exr")
        q.add_argument("--out", required=True, metavar="RECORD.json")
        q.set_defaults(func=_point if name == "point" else _peer)
    q = sub.add_parser("collect", help="CSV, table, plots and summary from the records")
    q.add_argument("config")
    q.add_argument("--scene", help=scene_help)
    q.add_argument("--out-dir", required=True)
    q.add_argument("--references", nargs="*", default=[], metavar="REF.json",
                   help="the reference records (convergence and wall time in summary.json)")
    q.add_argument("records", nargs="+", metavar="RECORD.json")
    q.set_defaults(func=_collect)
    q = sub.add_parser("collect-scenes", help="a multi-scene sweep's summary.json and "
                       "cheapest-time table from its scenes' summaries")
    q.add_argument("config")
    q.add_argument("--out-dir", required=True)
    q.add_argument("--started", type=float, default=None, metavar="UNIX_TIME",
                   help="when the run began (default: the first job's start)")
    q.add_argument("summaries", nargs="+", metavar="SCENE=summary.json")
    q.set_defaults(func=_collect_scenes)
    q = sub.add_parser("recommend", help="the cheapest volpipe point under an error threshold")
    q.add_argument("csv", metavar="results.csv")
    q.add_argument("--metric", default="delta_e2000_p95",
                   choices=["delta_e2000_p95", "delta_e2000_mean", "rmse", "flip_mean"])
    q.add_argument("--threshold", type=float, required=True)
    q.set_defaults(func=_recommend)


def _plan(args) -> int:
    from ..sweep import load_sweep, peers, points, scene_names, select_scene
    cfg = load_sweep(args.config)
    for name in scene_names(cfg) or [None]:
        sc = select_scene(cfg, name) if name else cfg
        prefix = f"{name} " if name else ""
        for p in points(sc):
            print(f"{prefix}point", p["id"])
        for p in peers(sc):
            print(f"{prefix}peer", p["id"])
    return 0


def _reference(args) -> int:
    from ..sweep import load_sweep, run_reference
    rec = run_reference(load_sweep(args.config, scene=args.scene), args.timestep, args.exr,
                        args.json)
    if not rec["converged"]:
        print(f"sweep reference: NOT converged (last change ΔE00 p95 {rec['change_delta_e2000_p95']:.4g}"
              f" >= {rec['epsilon']:g}); errors below that are not resolved")
    return 0


def _point(args) -> int:
    from ..sweep import load_sweep, run_point
    r = run_point(load_sweep(args.config, scene=args.scene), args.id, args.timestep,
                  args.reference, args.out)
    print(f"{r['id']}: {r['time_ms']:.2f} ms, ΔE00 p95 {r['delta_e2000_p95']:.3f}")
    return 0


def _peer(args) -> int:
    from ..sweep import load_sweep, run_peer
    r = run_peer(load_sweep(args.config, scene=args.scene), args.id, args.timestep,
                 args.reference, args.out)
    print(f"{r['id']}: {r['time_ms']:.2f} ms, ΔE00 p95 {r['delta_e2000_p95']:.3f}")
    return 0


def _collect(args) -> int:
    import json

    from ..sweep import collect, load_sweep
    s = collect(load_sweep(args.config, scene=args.scene), args.records, args.out_dir,
                references=args.references)
    print(json.dumps(s["recommended"]))
    return 0


def _collect_scenes(args) -> int:
    from ..sweep import SweepError, collect_scenes, load_sweep
    pairs = {}
    for item in args.summaries:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise SweepError(f"sweep collect-scenes: {item!r}; expected SCENE=path/summary.json")
        pairs[name] = path
    s = collect_scenes(load_sweep(args.config), pairs, args.out_dir, started_unix=args.started)
    print(s["table"], end="")
    print(f"wall {s['wall_s']:.0f} s")
    return 0


def _recommend(args) -> int:
    import csv
    import math

    from ..sweep import recommend
    with open(args.csv, newline="") as fh:
        rows = []
        for r in csv.DictReader(fh):
            for k in (args.metric, "time_ms"):
                r[k] = float(r[k]) if r[k] not in ("", None) else math.nan
            rows.append(r)
    best = recommend(rows, metric=args.metric, threshold=args.threshold)
    if best is None:
        print(f"no volpipe point has {args.metric} <= {args.threshold:g}")
        return 1
    from ..sweep import SETTINGS
    sets = []
    for name, key in SETTINGS.items():
        v = best.get(name)
        if v in ("", None):
            continue
        if name == "image_size":
            sets += [f"--set image.width={v}", f"--set image.height={v}"]
        else:
            v = {"True": "true", "False": "false"}.get(v, v)
            sets.append(f"--set {key}={v}")
    from ..sweep import MODE_KEYS
    for name, (key, default) in MODE_KEYS.items():  # the integrator, when not the default
        if best.get(name) not in ("", None, default):
            sets.append(f"--set {key}={best[name]}")
    print(f"{best['id']}: {best['time_ms']:.2f} ms, {args.metric} {best[args.metric]:.4g}"
          + ("  " + " ".join(sets) if sets else "  (the scene's own settings)"))
    return 0
