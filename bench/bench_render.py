"""Renderer benchmark: volpipe's ray caster against VTK's on the same scene, in one process.

Renders one synthetic asteroid timestep (``volpipe.synth.generate``, yA31 id 24095, fields
v02 / v03 / tev) at each ``--sizes`` resolution and ``--images`` size, with each scene of a
suite (``bench/scenes.py``), through ``volpipe.render.api.render`` and through pyvista/VTK
(``volpipe.peers.vtkrender.build_vtk_scene``: the same camera, transfer functions, opacity unit,
sample distance and image size; ``fixed_point`` is VTK's CPU caster, ``gpu`` its OpenGL one,
EGL off-screen: Mesa llvmpipe, i.e. the CPU, where there is no GPU).

Timing: after one untimed render of each (volpipe: kernel compile or cache load,
gradients, macrocells; VTK: its first frame), ``--repeat`` rounds alternate volpipe and the
VTK mappers (the order flips every round), so load changes on a shared machine hit both;
the figures are medians. volpipe's time is the wall time of one ``render()`` call (what a
caller waits for); its kernel time (``stats['render_s']``) is shown too. VTK's is the wall
time of ``render_window.Render()``. Ratios: ``volpipe ms / VTK ms`` (issue 13's goals:
≤ 0.5 for the one-field classes and MIP, ≤ 0.7 for shaded and three fields) and the inverse
``VTK ms / volpipe ms`` (> 1: volpipe is faster). "mean abs Δ" is the mean absolute difference
of the two premultiplied RGBA images (VTK's are 8-bit): a check that both drew the scene.

Suites (``--suite``; ``--scenes`` picks keys of it):

* ``classes`` (default): ``dense``, ``noskip``, ``sparse``, ``mip``, ``shaded``, ``multi``
  — issue 13's scene classes, camera 3.2 radii away, no jitter. ``noskip`` is ``dense`` with
  empty-space skipping off, volpipe only: its figure is trilinear samples/s (goal 2.5e8);
* ``legacy``: ``composite``, ``noskip``, ``mip``, ``shaded``, ``unshaded`` — the scenes
  of the README's first speed tables (camera 2.8 radii away).

``--explorer`` also runs ``volpipe.explore.measure`` (a scripted trackball drag over the
explorer's WebSocket, 128³ by default) and reports previews/s (goal ≥ 10 at 128³).

Usage (``--sizes 64 --images 128 --repeat 1`` checks everything in a few minutes; the
full matrix takes tens of minutes on 2 loaded cores)::

    NUMBA_CACHE_DIR=.numba_cache VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow \\
        .venv/bin/python bench/bench_render.py --sizes 128,300 --images 512,1024 \\
        --repeat 3 --markdown [--json out.json] [--explorer] [--threads 2]
        [--suite classes|legacy] [--scenes dense,mip] [--mappers fixed_point,gpu]
        [--precision float32|float64] [--no-vtk]

``--threads`` sets Numba's thread count (and VTK's) for a fair "N cores" comparison;
pin the process too (``taskset -c 0,1``). The load average is printed before, per row
and after: on a shared machine absolute times follow the load, same-run ratios less so.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from scenes import GOALS, NOSKIP_GOAL, SUITES, VOLPIPE_ONLY, suite_scenes  # noqa: E402

MAPPERS = ("fixed_point", "gpu")
DEFAULT_MAPPERS = {"classes": ("fixed_point",), "legacy": ("fixed_point", "gpu")}
EXPLORER_GOAL = 10.0
MULTI_NOTE = ("multi (and legacy shaded/unshaded): volpipe mixes the fields as media in every "
              "sample; VTK draws three separate vtkVolumes, composited one over the other — "
              "the same rays and samples, not the same image.")


def _median_ms(seconds) -> float:
    return statistics.median(seconds) * 1e3


def _volpipe_once(scene, ts):
    """One ``render()``: the result and the call's wall time in seconds."""
    from volpipe.render.api import render
    t = time.perf_counter()
    res = render(scene, ts)
    return res, time.perf_counter() - t


def _volpipe_summary(first, last, walls, kernels) -> dict:
    """Figures from the stats of the last timed render; keys the kernel lacks become None."""
    st = last.stats
    ms = _median_ms(walls)
    kernel_ms = _median_ms(kernels)
    samples = st.get("samples")
    skipped = st.get("samples_skipped", 0) or 0
    closed = st.get("samples_closed_form", 0) or 0
    per_s = (lambda n: None if n is None or kernel_ms <= 0 else n / (kernel_ms / 1e3))
    return {"ms": ms, "kernel_ms": kernel_ms, "times_ms": [w * 1e3 for w in walls],
            "kernel_times_ms": [k * 1e3 for k in kernels],
            "samples": samples, "skipped": skipped, "closed_form": closed,
            "samples_per_s": per_s(samples),
            "effective_samples_per_s": per_s(None if samples is None
                                             else samples + skipped + closed),
            "first_ms": first[1] * 1e3, "compile_s": first[0].stats.get("compile_s")}


def _open_vtk(scene, ts, mapper):
    """``(VtkScene, first frame s)`` or ``(None, error text)``: VTK may lack a GL
    context here, which is reported, not hidden."""
    from volpipe.peers.vtkrender import build_vtk_scene
    try:
        ref = build_vtk_scene(scene, ts, mapper=mapper)
    except Exception as exc:
        return None, f"{type(exc).__name__}: {exc}"
    try:
        return ref, ref.render()
    except Exception as exc:
        ref.close()
        return None, f"{type(exc).__name__}: {exc}"


def bench_scene(scene, ts, mappers, repeat) -> dict:
    """volpipe and each VTK mapper on one scene, timed in alternating rounds.

    Returns
    -------
    dict
        ``volpipe`` (see :func:`_volpipe_summary`, plus ``mean_alpha`` of its image) and per
        mapper ``ms``, ``first_ms``, ``times_ms``, ``volumes``, ``window``, ``mean_alpha``,
        ``mean_abs_diff`` (or ``error``).
    """
    import numpy as np
    first = _volpipe_once(scene, ts)  # warm-up: compile/cache load, gradients, macrocells
    refs, out = {}, {}
    for m in mappers:
        ref, first_s = _open_vtk(scene, ts, m)
        if ref is None:
            out[m] = {"error": first_s}
        else:
            refs[m] = ref
            out[m] = {"first_ms": first_s * 1e3, "times": []}
    walls, kernels, res = [], [], first[0]
    try:
        for i in range(repeat):
            order = ["volpipe", *refs] if i % 2 == 0 else [*refs, "volpipe"]
            for who in order:
                if who == "volpipe":
                    res, wall = _volpipe_once(scene, ts)
                    walls.append(wall)
                    kernels.append(res.stats.get("render_s", wall))
                else:
                    out[who]["times"].append(refs[who].render())
        for m, ref in refs.items():
            rgba = ref.read_rgba()
            times = out[m].pop("times")
            out[m].update(ms=_median_ms(times), times_ms=[t * 1e3 for t in times],
                          volumes=len(ref.volumes), window=type(ref.render_window).__name__,
                          mean_alpha=float(rgba[..., 3].mean()),
                          mean_abs_diff=float(np.mean(np.abs(rgba - res.rgba))))
    finally:
        for ref in refs.values():
            ref.close()
    vp = _volpipe_summary(first, res, walls, kernels)
    vp["mean_alpha"] = float(np.asarray(res.rgba)[..., 3].mean())
    return {"volpipe": vp, **out}


def run_explorer(resolution: int, frames: int) -> dict:
    """``volpipe.explore.measure.measure`` (previews per second of a scripted drag)."""
    from volpipe.explore.measure import measure
    try:
        return measure(resolution, frames=frames)
    except Exception as exc:  # report, do not lose the table already measured
        return {"error": f"{type(exc).__name__}: {exc}", "resolution": resolution}


def _goal(row) -> tuple[str, bool | None]:
    """The row's goal as text and whether it was met (None: no goal or no figure)."""
    key, vp = row["scene"], row["volpipe"]
    if row["suite"] != "classes":
        return "", None
    if key == "noskip":
        sps = vp.get("samples_per_s")
        return f"≥ {NOSKIP_GOAL:.1e} samples/s", None if sps is None else sps >= NOSKIP_GOAL
    fp = row.get("fixed_point")
    if key not in GOALS or fp is None or "error" in fp:
        return "", None
    return f"≤ {GOALS[key]}", vp["ms"] / fp["ms"] <= GOALS[key]


def _m(x, scale=1e6, fmt="{:.1f} M") -> str:
    return "" if x is None else fmt.format(x / scale)


def markdown(rows, mappers, explorer=None) -> str:
    """The rows as one Markdown table, with its notes."""
    cols = ["scene", "volume, image", "volpipe ms", "kernel ms", "samples taken", "skipped",
            "closed form", "samples/s"]
    for m in mappers:
        cols += [f"{m} ms", f"volpipe / {m}", f"{m} / volpipe", f"mean abs Δ ({m})"]
    cols += ["goal", "met"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        vp = r["volpipe"]
        cells = [r["scene"], f"{r['size']}³, {r['image']}²", f"{vp['ms']:.0f}",
                 f"{vp['kernel_ms']:.0f}", _m(vp["samples"]), _m(vp["skipped"]),
                 _m(vp.get("closed_form")), _m(vp["samples_per_s"], fmt="{:.0f} M")]
        for m in mappers:
            v = r.get(m)
            if v is None:
                cells += ["", "", "", ""]
            elif "error" in v:
                cells += ["error", "", "", ""]
            else:
                cells += [f"{v['ms']:.0f}", f"{vp['ms'] / v['ms']:.2f}", f"{v['ms'] / vp['ms']:.2f}",
                          f"{v['mean_abs_diff']:.2g}"]
        goal, met = _goal(r)
        cells += [goal, "" if met is None else ("yes" if met else "**no**")]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("volpipe ms: median wall time of `render()`; kernel ms: its `stats['render_s']`; "
                 "closed form: samples of uniform cells added as a geometric series, not sampled; "
                 "samples/s: taken / kernel time. " + MULTI_NOTE)
    if explorer is not None:
        lines.append("")
        lines.append(_explorer_line(explorer))
    return "\n".join(lines)


def _explorer_line(e) -> str:
    if "error" in e:
        return f"explorer {e['resolution']}³: {e['error']}"
    if e["resolution"] != 128:
        met = "applies at 128³ only"
    else:
        met = "met" if e["previews_per_s"] >= EXPLORER_GOAL else "not met"
    return (f"explorer {e['resolution']}³: {e['previews_per_s']:.1f} previews/s over "
            f"{e['previews']} previews (steady {e['steady_previews_per_s']:.1f}/s, preview "
            f"{e['preview_size']} at step {e['preview_step']}, median preview render "
            f"{e['preview_render_ms']:.0f} ms, final frame {e['final_s']:.2f} s); goal "
            f"≥ {EXPLORER_GOAL:.0f}/s at 128³: {met}")


def _row_line(row, mappers) -> str:
    vp = row["volpipe"]
    line = (f"{row['size']}^3 {row['image']}^2 {row['scene']:9s} volpipe {vp['ms']:8.1f} ms "
            f"(kernel {vp['kernel_ms']:.1f}, {_m(vp['samples_per_s'], fmt='{:.1f} M')} samples/s, "
            f"{_m(vp['samples'])} taken, {_m(vp['skipped'])} skipped, "
            f"{_m(vp.get('closed_form'))} closed form)")
    for m in mappers:
        r = row.get(m)
        if r is None:
            continue
        if "error" in r:
            line += f"  | {m}: {r['error'][:60]}"
        else:
            line += f"  | {m} {r['ms']:8.1f} ms (volpipe/{m} {vp['ms'] / r['ms']:.2f})"
    goal, met = _goal(row)
    if met is not None:
        line += f"  goal {goal}: {'met' if met else 'NOT met'}"
    return line + f"  [load {row['load']:.1f}]"


def _jsonable(x):
    """NumPy scalars (a kernel's stats may hold them) as Python numbers."""
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def _list(text, conv=str):
    return [conv(x.strip()) for x in text.split(",") if x.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="classes", choices=sorted(SUITES),
                    help="scene suite (default classes: issue 13's scene classes)")
    ap.add_argument("--scenes", default=None, help="scene keys of the suite, comma-separated")
    ap.add_argument("--sizes", default="128", help="volume sizes, comma-separated (128,300)")
    ap.add_argument("--images", default="512", help="image sizes, comma-separated (512,1024)")
    ap.add_argument("--mappers", default=None,
                    help="VTK mappers, comma-separated (fixed_point,gpu); default: fixed_point "
                         "for classes, both for legacy")
    ap.add_argument("--big", action="store_true", help="same as --sizes 128,300")
    ap.add_argument("--only-big", action="store_true", help="same as --sizes 300")
    ap.add_argument("--precision", default="float32", choices=("float32", "float64"))
    ap.add_argument("--threads", type=int, default=None, help="Numba/VTK threads")
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds per row (median)")
    ap.add_argument("--no-vtk", action="store_true", help="volpipe only")
    ap.add_argument("--explorer", nargs="?", type=int, const=128, default=None, metavar="N",
                    help="also measure the explorer's previews/s at N³ (default 128)")
    ap.add_argument("--explorer-frames", type=int, default=20, help="previews in the drag")
    ap.add_argument("--json", default=None, help="also write the results as JSON here")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table at the end")
    args = ap.parse_args(argv)
    sizes = [128, 300] if args.big else [300] if args.only_big else _list(args.sizes, int)
    images = _list(args.images, int)
    if args.repeat < 1:
        ap.error(f"--repeat: got {args.repeat}, expected an integer >= 1")
    if not sizes or min(sizes) < 2 or not images or min(images) < 1:
        ap.error(f"--sizes/--images: got {args.sizes!r}/{args.images!r}, expected positive "
                 "integers (sizes >= 2)")
    mappers = [] if args.no_vtk else (_list(args.mappers) if args.mappers
                                      else list(DEFAULT_MAPPERS[args.suite]))
    for m in mappers:
        if m not in MAPPERS:
            ap.error(f"--mappers: got {m!r}, expected some of {list(MAPPERS)}")
    keys = _list(args.scenes) if args.scenes else list(SUITES[args.suite])
    try:
        suite_scenes(args.suite, keys, size=8, precision=args.precision)  # fail before long work
    except ValueError as exc:
        ap.error(str(exc))
    import numba
    from volpipe.synth import generate
    if args.threads:
        numba.set_num_threads(args.threads)
        try:
            import vtk
            vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
        except Exception as exc:  # the VTK columns then run on VTK's default threads
            print(f"  (VTK threads not set: {exc})", flush=True)
    load0 = os.getloadavg()
    t_start = time.strftime("%H:%M UTC", time.gmtime())
    print(f"volpipe bench ({args.suite}, {args.precision}): numba threads "
          f"{numba.get_num_threads()}, cpus {os.cpu_count()}, affinity "
          f"{len(os.sched_getaffinity(0))}, load {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"{t_start}", flush=True)
    rows = []
    for n in sizes:
        t = time.perf_counter()
        ts = generate("yA31", 24095, resolution=n, fields=["v02", "v03", "tev"])
        print(f"  ({n}^3 generated in {time.perf_counter() - t:.1f} s)", flush=True)
        for px in images:
            for key, sc in suite_scenes(args.suite, keys, size=px,
                                        precision=args.precision).items():
                use = [] if key in VOLPIPE_ONLY else mappers
                row = {"suite": args.suite, "size": n, "image": px, "scene": key,
                       **bench_scene(sc, ts, use, args.repeat), "load": os.getloadavg()[0]}
                rows.append(row)
                print(_row_line(row, mappers), flush=True)
        del ts
    explorer = None
    if args.explorer is not None:
        explorer = run_explorer(args.explorer, args.explorer_frames)
        print(_explorer_line(explorer), flush=True)
    load1 = os.getloadavg()
    t_end = time.strftime("%H:%M UTC", time.gmtime())
    print(f"load at the end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}, {t_end}")
    if args.markdown:
        print(f"\n{t_start}–{t_end}, load {load0[0]:.1f} → {load1[0]:.1f}, "
              f"{numba.get_num_threads()} threads, {args.precision}, "
              f"`{' '.join(sys.argv[1:] if argv is None else argv)}`\n")
        print(markdown(rows, mappers, explorer))
    if args.json:
        from volpipe.io._common import atomic_path
        with atomic_path(Path(args.json)) as tmp, open(tmp, "w") as fh:
            json.dump({"suite": args.suite, "precision": args.precision, "start": t_start,
                       "end": t_end, "load_start": load0, "load_end": load1,
                       "threads": numba.get_num_threads(), "rows": rows,
                       "explorer": explorer}, fh, indent=1, default=_jsonable)
    return 0


if __name__ == "__main__":
    sys.exit(main())
