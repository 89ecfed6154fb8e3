"""``volpipe tf2d-histogram INPUT --field F [--scene SCENE.yaml] --out hist.png``:
the 2-D histogram of value against |∇f| (log counts) with the scene's Levoy
surfaces and triangle widgets drawn over it — where to place a 2-D transfer
function."""
from __future__ import annotations

from ..report.tf2d_plot import value_gradient_histogram

__all__ = ["register", "run", "value_gradient_histogram", "scene_file_tf2d"]


def register(subparsers) -> None:
    """Add ``volpipe tf2d-histogram`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``tf2d-histogram`` sets ``func``.
    """
    p = subparsers.add_parser(
        "tf2d-histogram", help="2-D histogram of value vs |grad f| with the scene's 2-D TF widgets",
        description="Histogram of (value, gradient magnitude in world units) of one field, log10 "
                    "counts, as a PNG; the Levoy isovalue surfaces (wedges) and triangle widgets of "
                    "transfer.FIELD in --scene are drawn over it in their colours.")
    p.add_argument("input", metavar="INPUT", help="volume file or volume-store entry")
    p.add_argument("--field", required=True, metavar="F", help="field to histogram")
    p.add_argument("--scene", metavar="SCENE.yaml", default=None,
                   help="scene whose transfer.F levoy/triangles are drawn")
    p.add_argument("--out", required=True, metavar="HIST.png")
    p.add_argument("--bins", type=int, nargs=2, default=(256, 256), metavar=("NV", "NG"),
                   help="bins along value and |grad f| (default 256 256)")
    p.add_argument("--value-range", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="value axis (default: the field's finite min and max)")
    p.add_argument("--gradient-max", type=float, default=None, metavar="G",
                   help="top of the |grad f| axis (default: the 99.9th percentile)")
    p.set_defaults(func=run)


def scene_file_tf2d(scene_path, field, grid):
    """The 2-D transfer function of ``transfer.<field>`` in a scene file.

    The scene is validated as ``volpipe render`` would.

    Parameters
    ----------
    scene_path : path-like
        The scene YAML.
    field : str
        A key of the scene's ``transfer``.
    grid : Grid
        The volume's grid (its smallest spacing is the default opacity unit, world units).

    Returns
    -------
    TransferFunction2D
        May be empty (no ``levoy`` or ``triangles`` in the entry).

    Raises
    ------
    SceneError
        For a scene the schema refuses.
    ValueError
        When the scene has no transfer entry for ``field``.
    """
    from ..scene import Scene
    from ..render.transfer2d import scene_tf2d
    scene = Scene.from_yaml(scene_path)
    if field not in scene.transfer:
        raise ValueError(f"{scene_path}: transfer.{field}: not in the scene (transfer has "
                         f"{sorted(scene.transfer)})")
    return scene_tf2d(scene, grid)[field]


def run(args) -> int:
    """Run ``volpipe tf2d-histogram``: 2-D histogram of value vs |grad f| with the scene's 2-D TF widgets.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe tf2d-histogram`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe tf2d-histogram``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..io import read
    ts = read(args.input, fields=[args.field])
    vol = ts[args.field]
    tf2d = scene_file_tf2d(args.scene, args.field, vol.grid) if args.scene else None
    counts, ve, ge = value_gradient_histogram(vol, bins=args.bins, value_range=args.value_range,
                                              gradient_max=args.gradient_max)
    from ..report.labels import field_label
    from ..report.tf2d_plot import plot_value_gradient
    entry = None
    if args.scene:
        from ..scene import Scene
        entry = Scene.from_yaml(args.scene).transfer.get(args.field)
    plot_value_gradient(counts, ve, ge, args.out, tf2d=tf2d,
                        label=field_label(args.field, file_unit=vol.units, entry=entry))
    return 0
