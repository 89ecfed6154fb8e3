"""``volpipe contact-sheet FRAME... --out sheet.png``: a labelled grid of frames."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``volpipe contact-sheet`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``contact-sheet`` sets ``func``.
    """
    p = subparsers.add_parser(
        "contact-sheet", help="a labelled grid image of frames (e.g. one scene over time)",
        description="Tile image files (all one size) left to right, top to bottom, with a caption "
                    "under each tile and an optional title.")
    p.add_argument("frames", nargs="+", metavar="FRAME")
    p.add_argument("--out", required=True, metavar="FILE.png")
    p.add_argument("--columns", type=int, default=0, help="tiles per row (0: about square)")
    p.add_argument("--tile-width", type=int, default=0, help="tile width in pixels (0: frame width)")
    p.add_argument("--title", default=None)
    p.add_argument("--label", default="t = {timestep:05d}", metavar="FMT",
                   help="caption format with {timestep}, {index}, {name}; '' for none")
    p.add_argument("--labels-json", default=None, metavar="JSON", help="one caption per frame")
    p.add_argument("--background", nargs=3, type=int, default=(255, 255, 255), metavar=("R", "G", "B"))
    p.add_argument("--meta-json", default=None, metavar="JSON", help="PNG text chunks")
    p.add_argument("--legend", default=None, metavar="IMAGE.png",
                   help="an image (the scene's legends, from `volpipe workflow legend`) appended "
                        "below the sheet, resized to its width")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe contact-sheet``: a labelled grid image of frames (e.g. one scene over time).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe contact-sheet`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe contact-sheet``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    import json
    from ..contact_sheet import contact_sheet
    from .animate import frame_labels
    if any(not 0 <= c <= 255 for c in args.background):
        raise ValueError(f"--background {list(args.background)}: expected three integers 0..255")
    if args.labels_json:
        labels = json.loads(args.labels_json)
    elif args.label:
        labels = frame_labels(args.frames, args.label)
    else:
        labels = None
    contact_sheet(args.frames, args.out, labels=labels, columns=args.columns,
                  tile_width=args.tile_width, title=args.title, background=args.background,
                  metadata=json.loads(args.meta_json) if args.meta_json else None,
                  legend=args.legend)
    return 0
