"""Subcommands of the ``volpipe`` CLI, one module each (see :mod:`volpipe.cli`).

:data:`COMMANDS` lists them, so that ``volpipe --help`` and the parsing of one command
import no other command's module (their imports cost up to seconds; the test suite
checks that each module registers the name and help listed here). The arguments that
several commands share (``SCENE.yaml INPUT``, ``--set``) and their parsing live here too, so
a command imports no other command's module for them.
"""

#: Command name → (module in this package, one-line help).
COMMANDS = {
    "animate": ("animate", "encode frames as MP4 (H.264, yuv420p) or GIF"),
    "colormap": ("colormap", "verify, design and export perceptual colormaps"),
    "compare": ("compare", "image-difference metrics (RMSE, PSNR, SSIM, CIEDE2000, FLIP) of two "
                           "images"),
    "contact-sheet": ("contact_sheet", "a labelled grid image of frames (e.g. one scene over "
                                       "time)"),
    "converge": ("converge", "converged reference render (float64, step <= 1/16 voxel, "
                             "supersampled)"),
    "convert": ("convert", "convert a timestep file into a volume store entry"),
    "figure": ("figure", "compose renders, legends and labels into a PDF/SVG/PNG figure"),
    "explore": ("explore", "interactive explorer in the browser (transfer functions, trackball, "
                           "save scene)"),
    "info": ("info", "describe a volume file or store entry (grid, fields, ranges, histograms)"),
    "reference": ("reference", "VTK render: the scene through pyvista/VTK (off-screen), for comparison"),
    "render": ("render", "render one timestep with a scene (PNG and/or EXR)"),
    "report": ("report", "write the HTML report page from a manifest of produced files"),
    "slice": ("slice", "axis- or view-aligned slice through a point, coloured by the scene's TF"),
    "stats": ("stats", "pooled per-field statistics over store entries (a run's timesteps)"),
    "sweep": ("sweep", "speed/accuracy sweeps (points, peers, reference, collect, recommend)"),
    "synth": ("synth", "write synthetic asteroid-impact timesteps (.vti, contest layout)"),
    "tf2d-histogram": ("tf2d", "2-D histogram of value vs |grad f| with the scene's 2-D TF "
                               "widgets"),
    "warmup": ("warmup", "compile the renderer's standard modes into the Numba cache"),
    "workflow": ("workflow", "the Snakemake workflow: run, check, job steps"),
}

#: The help of ``--set``, the scene override every scene-reading command takes.
SET_HELP = ("override a scene key, value parsed as YAML (repeatable), "
            "e.g. --set render.step=0.25 --set camera.azimuth=45")


def add_scene_input(parser, *, scene_help: str = "scene file (see docs/renderer.md)") -> None:
    """Add the ``SCENE.yaml INPUT`` positionals of the commands that render one timestep.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gets ``scene`` and ``input``.
    scene_help : str
        Help of the ``SCENE.yaml`` argument.
    """
    parser.add_argument("scene", metavar="SCENE.yaml", help=scene_help)
    parser.add_argument("input", metavar="INPUT", help="volume file or volume-store entry")


def add_set_option(parser) -> None:
    """Add ``--set KEY=VALUE`` (repeatable; stored as ``args.overrides``, a list of str).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        dest="overrides", help=SET_HELP)


def parse_overrides(items) -> dict:
    """``--set`` items as a scene override mapping.

    Parameters
    ----------
    items : iterable of str
        ``'KEY=VALUE'`` strings; the key is a dotted scene key path, the value YAML text.

    Returns
    -------
    dict of str to str
        Key path → the value's YAML text (:meth:`volpipe.Scene.with_overrides` parses it);
        a later item for the same key wins.

    Raises
    ------
    ValueError
        For an item without ``=`` or with an empty key.

    Examples
    --------
    >>> parse_overrides(["render.step=0.25", "image.width=64"])
    {'render.step': '0.25', 'image.width': '64'}
    """
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set {item!r}: expected KEY=VALUE, e.g. render.step=0.25")
        out[key.strip()] = value
    return out


def load_scene(args):
    """The scene of ``args.scene`` with the ``--set`` overrides of ``args.overrides``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``scene`` (path) and ``overrides`` (list of ``KEY=VALUE``).

    Returns
    -------
    volpipe.Scene
        The validated scene, overrides applied in order.

    Raises
    ------
    volpipe.errors.SceneError
        For a scene file or an override value the scene schema refuses.
    """
    from ..scene import Scene
    scene = Scene.from_yaml(args.scene)
    if args.overrides:
        scene = scene.with_overrides(parse_overrides(args.overrides))
    return scene
