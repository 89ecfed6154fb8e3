"""``volpipe animate FRAME... --out movie.mp4``: frames → MP4 (H.264, yuv420p) or GIF."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``volpipe animate`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``animate`` sets ``func``.
    """
    p = subparsers.add_parser(
        "animate", help="encode frames as MP4 (H.264, yuv420p) or GIF",
        description="Encode image files (all one size) in the given order with the ffmpeg that "
                    "imageio-ffmpeg bundles. Odd sizes are padded by one edge row/column for yuv420p.")
    p.add_argument("frames", nargs="+", metavar="FRAME", help="image files in display order")
    p.add_argument("--out", required=True, metavar="FILE", help="output .mp4 or .gif")
    p.add_argument("--fps", type=float, default=4.0, help="frames per second (default 4)")
    p.add_argument("--crf", type=int, default=18, help="H.264 quality 0-51 (default 18)")
    p.add_argument("--label", default=None, metavar="FMT",
                   help="text burnt into each frame: a format string with {timestep} (from the "
                        "file name), {index} and {name} (the file stem)")
    p.add_argument("--labels-json", default=None, metavar="JSON",
                   help="a JSON list with one label per frame (overrides --label)")
    p.add_argument("--meta-json", default=None, metavar="JSON",
                   help="a JSON object written into the MP4 comment tag")
    p.add_argument("--legend", default=None, metavar="IMAGE.png",
                   help="an image (the scene's legends, from `volpipe workflow legend`) appended "
                        "below every frame, resized to its width")
    p.set_defaults(func=run)


def frame_labels(frames, fmt):
    """Labels of frames from a format string.

    Parameters
    ----------
    frames : sequence of path
        Frame files, in animation order.
    fmt : str
        Format with ``{timestep}`` (from the file name; -1 when it has none), ``{index}``
        (0-based position) and ``{name}`` (file stem).

    Returns
    -------
    list of str
        One label per frame.

    Raises
    ------
    ValueError
        Naming ``--label``, for a format that cannot be filled.
    """
    from pathlib import Path
    from ..io._common import timestep_from_name
    out = []
    for i, f in enumerate(frames):
        stem = Path(f).stem
        tid = timestep_from_name(f)
        if tid is None and stem.split("_")[0].isdigit():
            tid = int(stem.split("_")[0])
        try:
            out.append(fmt.format(timestep=tid if tid is not None else -1, index=i, name=stem))
        except (KeyError, ValueError, IndexError) as exc:
            raise ValueError(f"--label {fmt!r}: cannot format ({exc}); use {{timestep}}, "
                             "{index} or {name}") from None
    return out


def run(args) -> int:
    """Run ``volpipe animate``: encode frames as MP4 (H.264, yuv420p) or GIF.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe animate`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe animate``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    import json
    from ..animate import write_animation
    labels = None
    if args.labels_json:
        labels = json.loads(args.labels_json)
    elif args.label:
        labels = frame_labels(args.frames, args.label)
    meta = json.loads(args.meta_json) if args.meta_json else None
    write_animation(args.frames, args.out, fps=args.fps, crf=args.crf, labels=labels, metadata=meta,
                    legend=args.legend)
    return 0
