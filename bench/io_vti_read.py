"""Reading 2 of 11 point arrays from a contest-like .vti: volpipe's own reader
against vtkXMLImageDataReader with the other arrays switched off.

    python bench/io_vti_read.py [--n 128] [--repeat 3]

Writes a temporary contest-like file (11 float32 arrays, zlib, appended raw),
then reports the best wall time of each reader over ``--repeat`` runs and checks
that both return identical arrays.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from volpipe.io.vti import read_vti, write_vti
from volpipe.volume import Grid, Timestep, Volume

NAMES = ("rho", "prs", "tev", "xdt", "ydt", "zdt", "snd", "grd", "mat", "v02", "v03")


def contest_like(n: int) -> Timestep:
    """Smooth fields with some noise and flat regions: compresses like real data, roughly."""
    g = Grid((n, n, n), (-2.3e6, -5e5, -1.2e6), (4.6e6 / (n - 1), 2.8e6 / (n - 1), 2.4e6 / (n - 1)))
    rng = np.random.default_rng(0)
    z, y, x = np.meshgrid(*(np.linspace(-1, 1, n, dtype=np.float32),) * 3, indexing="ij")
    r = np.sqrt(x * x + y * y + z * z)
    fields = {}
    for i, name in enumerate(NAMES):
        base = np.sin(3 * r + i) * np.exp(-2 * r) + (y < -0.5) * 1.0
        noise = rng.standard_normal(base.shape).astype(np.float32) * 1e-3 * (r < 0.5)
        fields[name] = Volume((base + noise).astype(np.float32), g, name=name)
    return Timestep(fields)


def vtk_read(path: Path, names) -> dict:
    import vtk
    from vtk.util import numpy_support as ns
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    sel = r.GetPointDataArraySelection()
    sel.DisableAllArrays()
    for n in names:
        sel.EnableArray(n)
    r.Update()
    img = r.GetOutput()
    nx, ny, nz = img.GetDimensions()
    return {n: ns.vtk_to_numpy(img.GetPointData().GetArray(n)).reshape(nz, ny, nx) for n in names}


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    want = ["v02", "tev"]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"pv_insitu_{args.n}x{args.n}x{args.n}_00000.vti"
        t0 = time.perf_counter()
        write_vti(contest_like(args.n), path)
        t_write = time.perf_counter() - t0
        mine = read_vti(path, fields=want)
        theirs = vtk_read(path, want)
        for n in want:
            np.testing.assert_array_equal(mine[n].data, theirs[n])
        t_own2 = best(lambda: read_vti(path, fields=want), args.repeat)
        t_vtk2 = best(lambda: vtk_read(path, want), args.repeat)
        t_own_all = best(lambda: read_vti(path), args.repeat)
        t_vtk_all = best(lambda: vtk_read(path, NAMES), args.repeat)
        size = path.stat().st_size
    print(f"{args.n}^3, 11 arrays, file {size / 1e6:.1f} MB, write {t_write:.2f} s")
    print(f"2 arrays : volpipe {t_own2:.3f} s   vtk {t_vtk2:.3f} s   ratio vtk/volpipe {t_vtk2 / t_own2:.2f}")
    print(f"11 arrays: volpipe {t_own_all:.3f} s   vtk {t_vtk_all:.3f} s   ratio vtk/volpipe "
          f"{t_vtk_all / t_own_all:.2f}")


if __name__ == "__main__":
    main()
