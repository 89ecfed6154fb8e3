"""``volpipe report MANIFEST --out index.html``: the HTML report page of one config."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``volpipe report`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``report`` sets ``func``.
    """
    p = subparsers.add_parser(
        "report", help="write the HTML report page from a manifest of produced files",
        description="Lay out the images, animations, comparisons, metrics, timings and "
                    "provenance listed in MANIFEST (JSON or YAML, see volpipe.report.manifest) "
                    "as one HTML page. Every listed file must exist.")
    p.add_argument("manifest", metavar="MANIFEST", help="manifest file (.json or .yaml)")
    p.add_argument("--out", metavar="index.html", required=True, help="the HTML page")
    p.add_argument("--base", metavar="DIR", default=None,
                   help="directory relative manifest paths start from (default: its own)")
    p.add_argument("--embed", action="store_true",
                   help="embed images and videos as data URIs (one self-contained file)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe report``: write the HTML report page from a manifest of produced files.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe report`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe report``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from volpipe.report import write_report

    write_report(args.manifest, args.out, base=args.base, embed=args.embed)
    return 0
