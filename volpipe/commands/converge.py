"""``volpipe converge SCENE INPUT --exr ref.exr``: a converged reference render."""
from __future__ import annotations

from . import add_scene_input, add_set_option, load_scene


def register(subparsers) -> None:
    """Add ``volpipe converge`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``converge`` sets ``func``.
    """
    p = subparsers.add_parser(
        "converge", help="converged reference render (float64, step <= 1/16 voxel, supersampled)",
        description="Render INPUT with SCENE in float64 without early termination or jitter, "
                    "halving the step and doubling the supersampling until the image changes "
                    "by less than EPSILON (CIEDE2000 p95); see docs/sweep.md.")
    add_scene_input(p)
    p.add_argument("--exr", metavar="REF.exr", required=True, help="linear float32 EXR out")
    p.add_argument("--json", metavar="REF.json", default=None, help="convergence record out")
    p.add_argument("--step", type=float, default=1 / 16, help="first step, voxels (<= 1/16)")
    p.add_argument("--supersample", type=int, default=2, help="first n of n x n (1..8)")
    p.add_argument("--epsilon", type=float, default=0.1, help="CIEDE2000 p95 threshold")
    p.add_argument("--max-refinements", type=int, default=2)
    add_set_option(p)
    p.add_argument("--require-converged", action="store_true",
                   help="exit 1 when the reference did not converge")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe converge``: converged reference render (float64, step <= 1/16 voxel, supersampled).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe converge`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe converge``: 0; 1 with ``--require-converged`` when the reference did not converge.
    """
    import json

    from ..converge import converged_reference
    from ..io import read
    from ..io.images import write_exr
    from ..sweep import write_record
    scene = load_scene(args)
    ts = read(args.input, fields=scene.fields)
    ref = converged_reference(scene, ts, step=args.step, supersample=args.supersample,
                              epsilon=args.epsilon, max_refinements=args.max_refinements,
                              progress=print)
    write_exr(ref, args.exr,
              metadata={"volpipe:reference": "converged", "volpipe:converged": str(ref.converged)})
    summary = ref.summary()
    if args.json:
        write_record(args.json, summary)
    print(json.dumps({k: summary[k] for k in ("converged", "change_delta_e2000_p95", "step",
                                              "supersample")}))
    if not ref.converged:
        print(f"converge: NOT converged: last refinement changed ΔE00 p95 by {ref.change:.4g} "
              f">= epsilon {ref.epsilon:g}")
        return 1 if args.require_converged else 0
    return 0
