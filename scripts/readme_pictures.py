"""Regenerate the README's pictures with their legends and labels.

    python scripts/readme_pictures.py [--resolution 128] [--size 320] [--out docs/img]

* ``scenes.png``: the three default scenes (water + asteroid, temperature MIP, log10
  pressure) on synthetic yA31 id 24095, each with its legends (colour under the opacity
  curve, over the field's histogram), the run/timestep/time label and a scale bar;
* ``shading_pair.png``: ``configs/scenes/asteroid_shaded.yaml`` Phong-shaded and unshaded,
  sharing one row of legends (the water entry's Levoy surface as the value × |∇f| plot).

Both are composed by :func:`volpipe.report.compose.write_figure`, as ``volpipe figure`` does.
"""
from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--size", type=int, default=320, help="render width and height in pixels")
    ap.add_argument("--timestep", type=int, default=24095)
    ap.add_argument("--out", default=str(ROOT / "docs" / "img"))
    args = ap.parse_args()

    from volpipe import Scene, render
    from volpipe.report.annotate import Annotations
    from volpipe.report.compose import scene_panels, write_figure
    from volpipe.synth import generate

    out = Path(args.out)
    ts_all = generate("yA31", args.timestep, resolution=args.resolution,
                      fields=["v02", "v03", "tev", "prs"])
    size = {"image.width": args.size, "image.height": args.size}
    ann = Annotations(label="{run}  timestep {timestep}", scale_bar=True)

    def panels(scene):
        ts = ts_all.select(scene.fields)
        return scene_panels(scene, [(ts, render(scene, ts))], annotations=ann)

    scenes = [Scene.from_yaml(ROOT / "configs" / "scenes" / f).with_overrides(size)
              for f in ("water_asteroid.yaml", "temperature_mip.yaml", "pressure.yaml")]
    ps = [p for s in scenes for p in panels(s)]
    for p, s in zip(ps, scenes):
        p.title = s.name
    write_figure(ps, out / "scenes.png", annotations=ann, width_mm=240, dpi=110)

    lit = Scene.from_yaml(ROOT / "configs" / "scenes" / "asteroid_shaded.yaml").with_overrides(size)
    pair = panels(lit) + panels(lit.with_overrides({"shading.model": "none"}))
    pair[0].title, pair[1].title = "Phong, headlight", "unshaded"
    write_figure(pair, out / "shading_pair.png", annotations=ann, width_mm=200, dpi=110)
    print(f"wrote {out / 'scenes.png'} and {out / 'shading_pair.png'}")


if __name__ == "__main__":
    main()
