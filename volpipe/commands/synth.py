"""``volpipe synth --out DIR``: write synthetic asteroid-impact timesteps (.vti, contest layout).

Examples::

    volpipe synth --resolution 64 --timesteps 3 --out data/synth
    volpipe synth --run both --ids 0,4566,8948,16118 --fields all --out data/synth
"""
from __future__ import annotations

import sys

from ..errors import UserError


def register(subparsers) -> None:
    """Add ``volpipe synth`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``synth`` sets ``func``.
    """
    from ..synth import LAST_ID, MAX_RESOLUTION
    p = subparsers.add_parser(
        "synth", help="write synthetic asteroid-impact timesteps (.vti, contest layout)",
        description="Write a time series of pv_insitu_{N}x{N}x{N}_{id:05d}.vti files laid out like "
                    "the SciVis 2018 deep-water asteroid-impact data (float32 point arrays, bounds "
                    "in cm, y up, sea level at y = 0). A stand-in with plausible magnitudes, "
                    "not a simulation.")
    p.add_argument("--run", default="yA31", metavar="RUN",
                   help="yA31 (direct impact), yB31 (airburst) or both (default yA31); with "
                        "'both' the files go to OUT/yA31 and OUT/yB31")
    p.add_argument("--resolution", default="128", metavar="N",
                   help=f"points per axis, 2..{MAX_RESOLUTION} (default 128; the contest uses 300)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--timesteps", default=None, metavar="K",
                   help=f"number of ids spread evenly over 0..{LAST_ID} (default 8)")
    g.add_argument("--ids", default=None, metavar="ID,ID,...",
                   help=f"explicit timestep ids in 0..{LAST_ID}, e.g. 0,4566,8948")
    p.add_argument("--seed", default="0", metavar="S", help="noise seed, integer >= 0 (default 0)")
    p.add_argument("--fields", default="v02,v03,tev,prs", metavar="LIST",
                   help="comma-separated among rho,prs,tev,xdt,ydt,zdt,snd,grd,mat,v02,v03, or "
                        "'all' (default v02,v03,tev,prs)")
    p.add_argument("--no-compress", action="store_true", help="write uncompressed arrays")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)


def _int_option(name: str, text: str, lo: int, hi: int | None = None) -> int:
    try:
        v = int(str(text).strip())
    except ValueError:
        raise UserError(f"{name} {text!r}: expected an integer") from None
    if v < lo or (hi is not None and v > hi):
        rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise UserError(f"{name} {text}: expected an integer in {rng}")
    return v


def parse_options(args) -> dict:
    """Validate the CLI options of ``volpipe synth``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (``run``, ``resolution``, ``ids``, ``timesteps``, ``seed``,
        ``fields``).

    Returns
    -------
    dict
        Keyword arguments for :func:`volpipe.synth.write_run` (``resolution``,
        ``timesteps``, ``seed``, ``fields``) plus ``runs`` (list of run names).

    Raises
    ------
    UserError
        Naming the option and value.
    """
    from ..synth import LAST_ID, MAX_RESOLUTION, RUNS, parse_fields
    if args.run == "both":
        runs = list(RUNS)
    elif args.run in RUNS:
        runs = [args.run]
    else:
        raise UserError(f"--run {args.run!r}: expected one of {', '.join(RUNS)} or both")
    n = _int_option("--resolution", args.resolution, 2, MAX_RESOLUTION)
    if args.ids is not None:
        parts = [s for s in args.ids.split(",") if s.strip()]
        if not parts:
            raise UserError(f"--ids {args.ids!r}: expected comma-separated ids in 0..{LAST_ID}")
        ids = sorted({_int_option("--ids", s, 0, LAST_ID) for s in parts})
        timesteps = ids
    else:
        timesteps = _int_option("--timesteps", args.timesteps if args.timesteps is not None else "8",
                                1, LAST_ID + 1)
    seed = _int_option("--seed", args.seed, 0)
    try:
        fields = parse_fields(args.fields)
    except ValueError as exc:
        raise UserError(f"--fields {args.fields!r}: {exc}") from None
    return dict(runs=runs, resolution=n, timesteps=timesteps, seed=seed, fields=fields)


def run(args) -> int:
    """Run ``volpipe synth``: write synthetic asteroid-impact timesteps (.vti, contest layout).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe synth`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe synth``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from pathlib import Path
    from ..synth import write_run
    opts = parse_options(args)
    runs = opts.pop("runs")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {args.out}: exists and is not a directory")
    total = 0
    for run_name in runs:
        target = out / run_name if len(runs) > 1 else out
        paths = write_run(target, run=run_name, progress=not args.quiet,
                          compress=not args.no_compress, **opts)
        total += len(paths)
        print(f"{run_name}: wrote {len(paths)} file(s) to {target}", file=sys.stderr)
    return 0
