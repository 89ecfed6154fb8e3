"""``volpipe warmup``: compile the renderer's kernels into the Numba cache ahead of use.

Examples::

    volpipe warmup                                  # the standard modes, float32 and float64
    volpipe warmup --mode composite --mode mip --precision float32
    volpipe warmup --config configs/default.yaml    # exactly a workflow config's scenes
    volpipe warmup --scene configs/scenes/pressure.yaml --jobs 2

The cache is ``NUMBA_CACHE_DIR`` (see docs/workflow.md for sharing it between nodes).
"""
from __future__ import annotations

import os
import subprocess
import sys


def register(subparsers) -> None:
    """Add ``volpipe warmup`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``warmup`` sets ``func``.
    """
    from ..commands import COMMANDS
    p = subparsers.add_parser(
        "warmup", help=COMMANDS["warmup"][1],
        description="Render 16x16 images of small synthetic volumes through the public API "
                    "in the standard modes (composite over one and over several fields, "
                    "shaded, mip, minip, average, isosurface; float32 and float64), or in the "
                    "scenes given, so that later renders load the compiled kernels from "
                    "NUMBA_CACHE_DIR instead of compiling them.")
    p.add_argument("--mode", action="append", default=None, metavar="MODE",
                   help="only these standard modes (repeatable): composite, composite-fields, "
                        "shaded, mip, minip, average, isosurface")
    p.add_argument("--precision", action="append", default=None, choices=("float32", "float64"),
                   help="only this precision for the standard modes (repeatable)")
    p.add_argument("--scene", action="append", default=[], metavar="SCENE.yaml",
                   help="also (with --mode/--precision: instead of the standard set, unless "
                        "--standard) warm up this scene file's specialisation (repeatable)")
    p.add_argument("--config", action="append", default=[], metavar="CONFIG.yaml",
                   help="warm up every scene of a workflow config, with its 'set' overrides")
    p.add_argument("--standard", action="store_true",
                   help="with --scene/--config: warm the standard modes too")
    p.add_argument("--jobs", type=int, default=1,
                   help="compile in this many processes at once (Numba compiles on one core)")
    p.add_argument("--list", action="store_true", help="list what would be warmed, and exit")
    p.set_defaults(func=run)


def _scenes(args) -> dict:
    from ..warmup import PRECISIONS, standard_scenes
    out = {}
    if args.standard or not (args.scene or args.config) or args.mode or args.precision:
        out.update(standard_scenes(args.mode, args.precision or PRECISIONS))
    if args.scene:
        from ..scene import Scene
        for path in args.scene:
            out[path] = Scene.from_yaml(path).to_dict()
    for path in args.config:
        from ..workflow import plan
        from ..workflow.config import load_config
        cfg = load_config(path)
        for s in cfg["scenes"]:
            out[f"{path}:{s}"] = plan.scene_base(cfg, s)
    return out


def run(args) -> int:
    """Run ``volpipe warmup``: compile the renderer's standard modes into the Numba cache.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe warmup`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe warmup``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..warmup import warmup
    if args.jobs < 1:
        raise ValueError(f"--jobs {args.jobs}: expected an integer >= 1")
    scenes = _scenes(args)
    cache = os.environ.get("NUMBA_CACHE_DIR") or "(unset: __pycache__ next to volpipe's sources)"
    if args.list:
        print("\n".join(scenes))
        return 0
    print(f"volpipe warmup: {len(scenes)} scene(s) into NUMBA_CACHE_DIR={cache}", file=sys.stderr)
    if args.jobs > 1 and len(scenes) > 1:
        return _parallel(args, scenes)

    def report(name, res):
        print(f"  {name:40s} {res['seconds']:7.2f} s (compile/cache {res['compile_s']:.2f} s)",
              file=sys.stderr)

    import time
    t0 = time.perf_counter()
    warmup(scenes, progress=report)
    print(f"volpipe warmup: done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _parallel(args, scenes: dict) -> int:
    """Split the scenes round-robin over ``--jobs`` child processes of this command."""
    import json
    import tempfile
    names = list(scenes)
    procs = []
    with tempfile.TemporaryDirectory(prefix="volpipe-warmup-") as tmp:
        for j in range(min(args.jobs, len(names))):
            part = {n: scenes[n] for n in names[j::args.jobs]}
            spec = os.path.join(tmp, f"part{j}.json")
            with open(spec, "w") as fh:
                json.dump(part, fh)
            procs.append(subprocess.Popen([sys.executable, "-c", _CHILD, spec]))
        codes = [p.wait() for p in procs]
    bad = [c for c in codes if c]
    if bad:
        raise ValueError(f"warmup: {len(bad)} of {len(codes)} warm-up processes failed "
                         f"(exit status {bad}); see the messages above")
    return 0


# One child: warm the scenes of a JSON file, printing as the parent does.
_CHILD = """
import json, sys
from volpipe.warmup import warmup
scenes = json.load(open(sys.argv[1]))
warmup(scenes, progress=lambda n, r: print(f"  {n:40s} {r['seconds']:7.2f} s "
       f"(compile/cache {r['compile_s']:.2f} s)", file=sys.stderr, flush=True))
"""
