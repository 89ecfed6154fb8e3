"""``volpipe convert INPUT --out ENTRY``: a timestep file → a volume store entry
(only the fields asked for, optionally cropped and downsampled)."""
from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "convert", help="convert a timestep file into a volume store entry",
        description="Read the given fields of one timestep file (any format volpipe reads) and "
                    "write them as a memory-mappable store entry (<field>.npy + JSON sidecar with "
                    "statistics), atomically. Optional world-space crop and downsampling.")
    p.add_argument("input", metavar="INPUT", help="timestep file (.vti, .fld, ...)")
    p.add_argument("--out", required=True, metavar="DIR", help="store entry directory")
    p.add_argument("--fields", required=True, metavar="A,B",
                   help="comma-separated fields to convert (only these are read)")
    p.add_argument("--crop", nargs=6, type=float, default=None,
                   metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                   help="world-space box to keep (snapped outwards to grid points)")
    p.add_argument("--downsample", type=int, default=1, metavar="N",
                   help="keep every N-th point per axis (default 1: full resolution)")
    p.add_argument("--method", choices=("stride", "box"), default="stride",
                   help="downsampling: 'stride' (every N-th point) or 'box' (mean of N^3 blocks)")
    p.add_argument("--run", default=None, help="run name recorded in the entry")
    p.add_argument("--timestep", type=int, default=None, help="timestep id recorded in the entry")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..workflow.stages import convert_timestep
    fields = [f for f in args.fields.split(",") if f]
    if not fields:
        raise ValueError(f"--fields {args.fields!r}: expected at least one field name")
    convert_timestep(args.input, args.out, fields=fields, crop=args.crop,
                     downsample=args.downsample, method=args.method, run=args.run,
                     timestep=args.timestep)
    return 0
