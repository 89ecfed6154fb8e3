"""``volpipe stats ENTRY... --out stats.json``: per-field statistics pooled over the
timesteps (store entries) of a run."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``volpipe stats`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``stats`` sets ``func``.
    """
    p = subparsers.add_parser(
        "stats", help="pooled per-field statistics over store entries (a run's timesteps)",
        description="Global min/max/mean and NaN/Inf counts (exact, from the sidecars), percentiles "
                    "and histograms (linear over all finite values, log10 over the positive ones) "
                    "pooled over all given store entries. Feeds the 'global' range mode.")
    p.add_argument("entries", nargs="+", metavar="ENTRY", help="store entry directories")
    p.add_argument("--out", required=True, metavar="FILE.json")
    p.add_argument("--fields", required=True, metavar="A,B", help="comma-separated fields")
    p.add_argument("--percentiles", default="0,0.1,1,5,50,95,99,99.9,100", metavar="P,Q",
                   help="percentiles (0-100) to record")
    p.add_argument("--bins", type=int, default=16384,
                   help="pooled histogram bins (percentile error <= one bin)")
    p.add_argument("--run", default=None, help="run name recorded in the output")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe stats``: pooled per-field statistics over store entries (a run's timesteps).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe stats`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe stats``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..workflow.stages import run_stats
    try:
        qs = [float(q) for q in args.percentiles.split(",") if q]
    except ValueError:
        raise ValueError(f"--percentiles {args.percentiles!r}: expected comma-separated numbers") from None
    bad = [q for q in qs if not 0 <= q <= 100]
    if bad:
        raise ValueError(f"--percentiles: {bad} outside [0, 100]")
    if args.bins < 16:
        raise ValueError(f"--bins {args.bins}: expected at least 16")
    run_stats(args.entries, args.out, fields=[f for f in args.fields.split(",") if f],
              percentiles=qs, bins=args.bins, run=args.run)
    return 0
