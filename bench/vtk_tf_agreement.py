"""How closely volpipe's transfer-function interpolation follows VTK's own classes.

For each colour space, random colour transfer functions (2–40 nodes in [−3, 5], colours
uniform in [0, 1]; every other one with random midpoints and sharpness drawn from 0, 0.005,
0.3, 0.7, 0.995 and 1) are sampled at 256 values past both ends by
``volpipe.colormaps.interp.color_function`` and by ``vtkColorTransferFunction.GetTable``;
likewise ``piecewise_function`` against ``vtkPiecewiseFunction.GetTable``. Prints the
largest absolute difference per space (colours in [0, 1] sRGB, opacity in [0, 1]).

    python bench/vtk_tf_agreement.py [--trials 200] [--seed 0]
"""
from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    from vtkmodules.vtkRenderingCore import vtkColorTransferFunction

    from volpipe.colormaps.interp import SPACES, color_function, piecewise_function

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    names = {"rgb": "RGB", "hsv": "HSV", "lab": "Lab", "diverging": "Diverging", "step": "Step"}
    sharp_choices = [0.0, 0.005, 0.3, 0.7, 0.995, 1.0]

    def nodes(k):
        n = int(rng.integers(2, 41))
        x = np.sort(rng.uniform(-3, 5, n))
        mid = rng.uniform(0, 1, n) if k % 2 else np.full(n, 0.5)
        sharp = rng.choice(sharp_choices, n) if k % 2 else np.zeros(n)
        return n, x, mid, sharp

    for space in SPACES:
        worst = 0.0
        for k in range(args.trials):
            n, x, mid, sharp = nodes(k)
            rgb = rng.uniform(0, 1, (n, 3))
            c = vtkColorTransferFunction()
            getattr(c, f"SetColorSpaceTo{names[space]}")()
            for i in range(n):
                c.AddRGBPoint(x[i], *rgb[i], mid[i], sharp[i])
            q = np.linspace(x[0] - 0.5, x[-1] + 0.5, 256)
            ref = np.empty(768)
            c.GetTable(q[0], q[-1], 256, ref)
            ours = color_function(x, rgb, q, space=space, midpoint=mid, sharpness=sharp)
            worst = max(worst, float(np.abs(ours - ref.reshape(256, 3)).max()))
        print(f"colour {space:9s}: max |volpipe - VTK| = {worst:.1e}  ({args.trials} functions x 256 samples)")
    worst = 0.0
    for k in range(args.trials):
        n, x, mid, sharp = nodes(k + 1)
        y = rng.uniform(0, 1, n)
        p = vtkPiecewiseFunction()
        for i in range(n):
            p.AddPoint(x[i], y[i], mid[i], sharp[i])
        q = np.linspace(x[0] - 0.5, x[-1] + 0.5, 256)
        ref = np.empty(256)
        p.GetTable(q[0], q[-1], 256, ref)
        worst = max(worst, float(np.abs(piecewise_function(x, y, q, midpoint=mid, sharpness=sharp) - ref).max()))
    print(f"opacity         : max |volpipe - VTK| = {worst:.1e}  ({args.trials} functions x 256 samples)")


if __name__ == "__main__":
    main()
