"""``volpipe slice SCENE.yaml INPUT --out slice.png``: a slice coloured by the transfer function."""
from __future__ import annotations

from . import add_scene_input, add_set_option, load_scene


def register(subparsers) -> None:
    """Add ``volpipe slice`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``slice`` sets ``func``.
    """
    p = subparsers.add_parser(
        "slice", help="axis- or view-aligned slice through a point, coloured by the scene's TF",
        description="Sample the first field of the scene's transfer on a plane through --point "
                    "(default the volume centre) and colour it by that transfer function.")
    add_scene_input(p)
    p.add_argument("--out", metavar="SLICE.png", required=True)
    p.add_argument("--axis", choices=["x", "y", "z", "view"], default="z",
                   help="slice normal; 'view' uses the scene camera's view direction (default z)")
    p.add_argument("--point", metavar="X,Y,Z", default=None, help="point on the plane (world units)")
    p.add_argument("--field", default=None, help="field to show (default: first transfer entry)")
    p.add_argument("--width", type=int, default=None, help="image width (default the scene's)")
    p.add_argument("--opacity", action="store_true", help="alpha from the TF opacity")
    add_set_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe slice``: axis- or view-aligned slice through a point, coloured by the scene's TF.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe slice`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe slice``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..io import read
    from ..io.images import write_png
    from ..render.slices import slice_image
    scene = load_scene(args)
    name = args.field or next(iter(scene.transfer))
    if name not in scene.transfer:
        raise ValueError(f"--field {name!r}: not in the scene's transfer {list(scene.transfer)}")
    point = None
    if args.point:
        try:
            point = [float(v) for v in args.point.split(",")]
        except ValueError:
            point = None
        if point is None or len(point) != 3:
            raise ValueError(f"--point {args.point!r}: expected X,Y,Z (three numbers)")
    ts = read(args.input, fields=[name])
    tf = scene.transfer_functions(ts.grid)[name]
    cam = scene.camera_for(ts.grid) if args.axis == "view" else None
    img = slice_image(ts[name], tf, axis=args.axis, point=point, camera=cam,
                      width=args.width or scene.image["width"],
                      interpolation=scene.render["interpolation"], opacity=args.opacity)
    write_png(img, args.out, background=scene.image["background"],
              metadata={"volpipe:scene_hash": scene.hash(), "volpipe:slice_axis": args.axis})
    return 0
