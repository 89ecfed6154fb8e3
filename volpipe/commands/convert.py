"""``volpipe convert INPUT OUT`` (or ``--out OUT``): a timestep file → a volume store entry
(only the fields asked for, optionally cropped and downsampled)."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``volpipe convert`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``convert`` sets ``func``.
    """
    p = subparsers.add_parser(
        "convert", help="convert a timestep file into a volume store entry",
        description="Read the given fields of one timestep file (any format volpipe reads) and "
                    "write them as a memory-mappable store entry (<field>.npy + JSON sidecar with "
                    "statistics), atomically. Optional world-space crop and downsampling.")
    p.add_argument("input", metavar="INPUT", help="timestep file (.vti, .fld, ...)")
    p.add_argument("out_pos", nargs="?", metavar="OUT", default=None,
                   help="store entry directory (or give --out)")
    p.add_argument("--out", metavar="DIR", default=None, help="store entry directory")
    p.add_argument("--fields", required=True, metavar="A,B",
                   help="comma-separated fields to convert (only these are read)")
    p.add_argument("--crop", nargs=6, type=float, default=None,
                   metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                   help="world-space box to keep (snapped outwards to grid points)")
    p.add_argument("--downsample", type=_positive, default=1, metavar="N",
                   help="keep every N-th point per axis (default 1: full resolution)")
    p.add_argument("--method", choices=("stride", "box"), default="stride",
                   help="downsampling: 'stride' (every N-th point) or 'box' (mean of N^3 blocks)")
    p.add_argument("--run", default=None, help="run name recorded in the entry")
    p.add_argument("--timestep", type=int, default=None, help="timestep id recorded in the entry")
    p.set_defaults(func=run)


def _positive(text: str) -> int:
    """An integer >= 1 (argparse type): ``--downsample 0`` or ``-2`` is an error, not 1."""
    import argparse
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 or str(n) != text.strip().lstrip("+"):
        raise argparse.ArgumentTypeError(f"got {text!r}, expected an integer >= 1 (1: full "
                                         "resolution)")
    return n


def run(args) -> int:
    """Run ``volpipe convert``: convert a timestep file into a volume store entry.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe convert`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe convert``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..workflow.stages import convert_timestep
    if args.out and args.out_pos and args.out != args.out_pos:
        raise ValueError(f"OUT {args.out_pos!r} and --out {args.out!r}: expected one output")
    out = args.out or args.out_pos
    if not out:
        raise ValueError("no output: expected OUT (volpipe convert INPUT OUT) or --out DIR")
    fields = [f for f in args.fields.split(",") if f]
    if not fields:
        raise ValueError(f"--fields {args.fields!r}: expected at least one field name")
    convert_timestep(args.input, out, fields=fields, crop=args.crop,
                     downsample=args.downsample, method=args.method, run=args.run,
                     timestep=args.timestep)
    return 0
