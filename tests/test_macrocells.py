"""Macrocells: min/max build, O(1) range max, conservative emptiness (property
tests with hypothesis), and lattice-preserving skips."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from volpipe.render.gradient import gradient
from volpipe.render.macrocells import (SKIP_MARGIN, FieldCells, build_gradient_max, build_minmax,
                                cell_of, cell_runs, constant_labels, cube_exit_t, forward_max,
                                octant_of,
                                empty_cells, lut_empty, n_cells, range_max, range_max_table,
                                steps_to_skip)
from volpipe.render.transfer2d import LevoySurface, TransferFunction2D, Triangle, evaluate

from naive_shading import lut_opacity, trilinear

HYP = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _naive_minmax(f, b):
    nz, ny, nx = f.shape
    shape = (n_cells(nz, b), n_cells(ny, b), n_cells(nx, b))
    mn, mx = np.empty(shape), np.empty(shape)
    for cz in range(shape[0]):
        for cy in range(shape[1]):
            for cx in range(shape[2]):
                blk = f[cz * b: min((cz + 1) * b, nz - 1) + 1, cy * b: min((cy + 1) * b, ny - 1) + 1,
                        cx * b: min((cx + 1) * b, nx - 1) + 1]
                if not np.all(np.isfinite(blk)):
                    mn[cz, cy, cx], mx[cz, cy, cx] = -np.inf, np.inf
                else:
                    mn[cz, cy, cx], mx[cz, cy, cx] = blk.min(), blk.max()
    return mn, mx


@pytest.mark.parametrize("shape, block", [((17, 9, 33), 8), ((8, 8, 8), 8), ((9, 9, 9), 8),
                                          ((1, 5, 4), 2), ((5, 6, 7), 1)])
def test_minmax_matches_brute_force(shape, block):
    rng = np.random.default_rng(0)
    f = rng.normal(size=shape).astype(np.float32)
    f.flat[rng.integers(0, f.size)] = np.nan
    mn, mx = build_minmax(f, block=block)
    emn, emx = _naive_minmax(f, block)
    np.testing.assert_array_equal(mn, emn)
    np.testing.assert_array_equal(mx, emx)


def test_cells_overlap_by_one_voxel():
    f = np.zeros((17, 17, 17), np.float32)
    f[8, 8, 8] = 1.0  # on the shared corner of 8 cells: all of them see it
    mn, mx = build_minmax(f, block=8)
    assert mx.shape == (2, 2, 2) and np.all(mx == 1.0)


def test_gradient_max_matches_brute_force():
    rng = np.random.default_rng(1)
    g = gradient(rng.normal(size=(10, 11, 12)).astype(np.float32), spacing=(1, 2, 3))
    gm = np.linalg.norm(g.astype(np.float64), axis=0)
    _, emx = _naive_minmax(gm, 4)
    np.testing.assert_allclose(build_gradient_max(g, block=4), emx, rtol=1e-12)


@given(st.lists(st.floats(0, 1), min_size=1, max_size=70), st.data())
@HYP
def test_range_max_equals_numpy(values, data):
    t = range_max_table(values)
    i0 = data.draw(st.integers(0, len(values) - 1))
    i1 = data.draw(st.integers(i0, len(values) - 1))
    assert range_max(t, i0, i1) == max(values[i0: i1 + 1])


def _sparse_lut(draw_floats, n):
    lut = np.zeros(n)
    for centre, width, h in draw_floats:
        lo, hi = int(centre * (n - 1)), int(min(n - 1, centre * (n - 1) + width * n))
        lut[lo: hi + 1] = np.maximum(lut[lo: hi + 1], h)
    return lut


def _random_points(rng, shape, n):
    nz, ny, nx = shape
    pts = rng.uniform(0, 1, (n, 3)) * [nx - 1, ny - 1, nz - 1]
    # snap some coordinates onto cell planes and the volume's far faces
    snap = rng.uniform(size=(n, 3)) < 0.3
    pts[snap] = np.floor(pts[snap])
    far = rng.uniform(size=(n, 3)) < 0.05
    pts[far] = np.array([nx - 1, ny - 1, nz - 1], float)[np.nonzero(far)[1]]
    return pts


@given(nz=st.integers(2, 14), ny=st.integers(2, 14), nx=st.integers(2, 14), block=st.integers(1, 8),
       bumps=st.lists(st.tuples(st.floats(0, 1), st.floats(0, 0.2), st.floats(0.01, 1)), max_size=3),
       seed=st.integers(0, 2 ** 16), log=st.booleans())
@HYP
def test_emptiness_is_conservative_1d(nz, ny, nx, block, bumps, seed, log):
    """No sample in a cell marked empty has nonzero opacity (trilinear, the renderer's clamping)."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0, 1, (nz, ny, nx)) ** 3  # skewed, so that some cells are empty
    if log:
        f = 10.0 ** (4 * f - 2)
        f[rng.uniform(size=f.shape) < 0.05] = 0.0  # log10(0): bottom entry
    n = 64
    lut = _sparse_lut(bumps, n)
    lo, hi = (1e-2, 1e2) if log else (0.1, 0.9)
    mn, mx = build_minmax(f.astype(np.float32), block=block)
    empty = empty_cells([FieldCells(mn, mx, opacity=lut, range=(lo, hi),
                                    scale="log10" if log else "linear")])
    f32 = f.astype(np.float32)
    ncz, ncy, ncx = mn.shape
    for ix, iy, iz in _random_points(rng, f.shape, 300):
        cx, cy, cz = cell_of(ix, iy, iz, block, ncx, ncy, ncz)
        if empty[cz, cy, cx]:
            v = trilinear(f32, ix, iy, iz)
            if log:
                v = math.log10(v) if v > 0 else -math.inf
                a = lut_opacity(lut, v, math.log10(lo), math.log10(hi)) if v > -math.inf else lut[0]
            else:
                a = lut_opacity(lut, v, lo, hi)
            assert a == 0.0, (ix, iy, iz, v)


@given(nz=st.integers(2, 12), ny=st.integers(2, 12), nx=st.integers(2, 12), block=st.integers(2, 8),
       fv=st.floats(0, 1), r=st.floats(0.05, 3), tv=st.floats(0, 1), tw=st.floats(0.01, 0.5),
       gtop=st.floats(0.05, 2), grange=st.tuples(st.floats(0, 1), st.floats(0, 1)),
       seed=st.integers(0, 2 ** 16))
@HYP
def test_emptiness_is_conservative_2d(nz, ny, nx, block, fv, r, tv, tw, gtop, grange, seed):
    """Same for a Levoy surface plus a triangle over (value, |∇f| of the
    trilinearly sampled gradient vector)."""
    rng = np.random.default_rng(seed)
    sp = (1.0, 1.5, 0.7)
    f = rng.uniform(0, 1, (nz, ny, nx)).astype(np.float32)
    f = (f + np.roll(f, 1, 0) + np.roll(f, 1, 2)).astype(np.float32) / 3  # some structure
    g = gradient(f, spacing=sp)
    gmin, gmax = sorted(grange)
    tri = Triangle(tv, tw, gtop, 0.7, gradient_range=(gmin, gmax + 1e-3))
    tf = TransferFunction2D((LevoySurface(fv, r * 0.1, 0.9),), (tri,))
    mn, mx = build_minmax(f, block=block)
    gcell = build_gradient_max(g, block=block)
    empty = empty_cells([FieldCells(mn, mx, tf2d=tf, gmax=gcell)])
    ncz, ncy, ncx = mn.shape
    for ix, iy, iz in _random_points(rng, f.shape, 200):
        cx, cy, cz = cell_of(ix, iy, iz, block, ncx, ncy, ncz)
        if empty[cz, cy, cx]:
            v = trilinear(f, ix, iy, iz)
            gv = [trilinear(g[c], ix, iy, iz) for c in range(3)]
            a = evaluate(tf, [v], [math.sqrt(sum(x * x for x in gv))])[0, 3]
            assert a == 0.0


def test_emptiness_is_useful_on_a_sparse_field():
    f = np.zeros((32, 32, 32), np.float32)
    f[1:8, 1:8, 1:8] = 1.0  # voxels 1..7: inside cell 0 (voxels 0..8) only
    mn, mx = build_minmax(f)
    lut = np.linspace(0, 1, 1024)
    empty = empty_cells([FieldCells(mn, mx, opacity=lut, range=(0, 1))])
    assert empty.sum() == empty.size - 1 and not empty[0, 0, 0]
    tf = TransferFunction2D((LevoySurface(0.5, 1.0, 1.0),))
    empty2 = empty_cells([FieldCells(mn, mx, tf2d=tf, gmax=build_gradient_max(gradient(f)))])
    # |∇f| ≠ 0 reaches voxel 8 (central differences), the shared plane with the next cells
    assert not empty2[0, 0, 0] and 1 < (~empty2).sum() <= 8
    # multi-field: a cell is empty only where both are
    f2 = np.zeros_like(f)
    f2[20:24, 20:24, 20:24] = 1.0
    mn2, mx2 = build_minmax(f2)
    both = empty_cells([FieldCells(mn, mx, opacity=lut, range=(0, 1)),
                        FieldCells(mn2, mx2, opacity=lut, range=(0, 1))])
    np.testing.assert_array_equal(both, empty & empty_cells([FieldCells(mn2, mx2, opacity=lut, range=(0, 1))]))


def test_lut_empty_edges():
    t = range_max_table([0.0, 0.0, 0.0, 0.5])
    assert lut_empty(t, -5.0, 0.3, 0.0, 1.0, 0)       # entries 0..1 (x ≤ 0.9)
    assert not lut_empty(t, 0.0, 0.7, 0.0, 1.0, 0)    # x = 2.1 reaches entry 3
    assert not lut_empty(t, 5.0, 9.0, 0.0, 1.0, 0)    # clamped to the top entry
    assert not lut_empty(t, -math.inf, math.inf, 0.0, 1.0, 0)
    assert not lut_empty(t, math.nan, 0.1, 0.0, 1.0, 0)


@given(o=st.tuples(st.floats(0, 20), st.floats(0, 12), st.floats(0, 9)),
       d=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
       ds=st.floats(0.01, 3), block=st.integers(1, 8), t0=st.floats(0, 2),
       r=st.integers(0, 3))
@HYP
def test_skip_keeps_lattice_and_never_leaves_the_cube(o, d, ds, block, t0, r):
    """Samples skipped from sample k all lie in k's cell (``cube_exit_t`` with r = 0) or, for a cube
    of Chebyshev radius r (``cube_exit_t``), in cells within r of it (clipped to the
    grid); the landing sample is k + n on the same lattice t0 + j·Δs."""
    dims = (21, 13, 10)  # nx, ny, nz
    nrm = math.sqrt(sum(x * x for x in d))
    if nrm < 1e-3:
        return
    d = tuple(x / nrm for x in d)
    sp = (1.0, 0.5, 2.0)
    di = tuple(x / s for x, s in zip(d, sp))  # index units per unit t
    nc = tuple(n_cells(n, block) for n in dims)

    def idx(t):
        return tuple(o[a] + t * di[a] for a in range(3))

    def inside(p):
        return all(0 <= p[a] <= dims[a] - 1 for a in range(3))

    k = 0
    while k < 400 and inside(idx(t0 + k * ds)):
        p = idx(t0 + k * ds)
        c = cell_of(*p, block, *nc)
        dist = cube_exit_t(*p, *di, *c, r, block, *nc, *dims)
        n = steps_to_skip(dist, ds)
        assert n >= 1
        for j in range(1, n):
            q = cell_of(*idx(t0 + (k + j) * ds), block, *nc)
            assert max(abs(q[a] - c[a]) for a in range(3)) <= r, (k, j, n, q, c)
        k += n


def test_cube_exit_of_radius_zero_is_the_cell_exit():
    # cell (1, 1, 0) with block 4 ends at index x = 8, y = 8, z = 4; the ray leaves through z
    args = (3.3 + 4, 2.2 + 4, 1.1, 0.6, -0.3, 0.74)
    assert cube_exit_t(*args, 1, 1, 0, 0, 4, 6, 4, 3, 21, 13, 10) == \
        pytest.approx(min((8 - SKIP_MARGIN - 7.3) / 0.6, (4 - SKIP_MARGIN - 1.1) / 0.74,
                          (6.2 - 4 - SKIP_MARGIN) / 0.3))
    # radius 2 around cell 1 along +x with block 4: cells 0..3 end at x = 16
    assert cube_exit_t(0.5, 1.0, 1.0, 1.0, 0.0, 0.0, 1, 0, 0, 2, 4, 6, 4, 3, 25, 13, 10) == \
        pytest.approx(16 - SKIP_MARGIN - 0.5)
    # ... and the last cell ends at the last grid point (x = 20 of 21 points)
    assert cube_exit_t(0.5, 1.0, 1.0, 1.0, 0.0, 0.0, 1, 0, 0, 9, 4, 5, 4, 3, 21, 13, 10) == \
        pytest.approx(20 - SKIP_MARGIN - 0.5)


def _brute_runs(e):
    """Per octant and cell: grow the box ahead of the ray while it holds one kind."""
    nz, ny, nx = e.shape
    cap = max(e.shape)
    out = np.empty((8,) + e.shape, dtype=np.int64)
    for o in range(8):
        sz, sy, sx = (-1 if o & 4 else 1), (-1 if o & 2 else 1), (-1 if o & 1 else 1)
        for z, y, x in np.ndindex(e.shape):
            r = 1
            while r < cap:
                zs = sorted((z, min(max(z + sz * r, 0), nz - 1)))
                ys = sorted((y, min(max(y + sy * r, 0), ny - 1)))
                xs = sorted((x, min(max(x + sx * r, 0), nx - 1)))
                blk = e[zs[0]:zs[1] + 1, ys[0]:ys[1] + 1, xs[0]:xs[1] + 1]
                if not np.all(blk == e[z, y, x]):  # the box of edge r + 1 is mixed
                    break
                r += 1
            out[o, z, y, x] = r if e[z, y, x] else -r
    return out


@pytest.mark.parametrize("seed, shape, p", [(0, (5, 6, 7), 0.5), (1, (9, 4, 11), 0.9),
                                            (2, (3, 3, 3), 0.1), (3, (1, 8, 8), 0.7)])
def test_cell_runs_match_brute_force(seed, shape, p):
    e = np.random.default_rng(seed).random(shape) < p
    np.testing.assert_array_equal(cell_runs(e), _brute_runs(e))


def test_cell_runs_of_uniform_grids_and_bad_input():
    assert np.all(cell_runs(np.ones((2, 3, 4), bool)) == 4)
    assert np.all(cell_runs(np.zeros((2, 3, 4), bool)) == -4)
    with pytest.raises(ValueError, match="3-D"):
        cell_runs(np.ones((3, 3), bool))


def test_a_ray_stays_in_its_box_of_cells_until_the_box_exit():
    """The promise the kernels rely on: from a point in cell c, a ray heading into octant
    o meets only cells of c's kind before ``cube_exit_t`` with radius |runs[o, c]| − 1."""
    rng = np.random.default_rng(7)
    block, n = 4, 25
    e = rng.random((6, 6, 6)) < 0.6
    runs = cell_runs(e)
    for _ in range(400):
        d = rng.normal(size=3)
        d[rng.random(3) < 0.15] = 0.0  # axis-parallel rays too
        if not d.any():
            continue
        d /= np.linalg.norm(d)
        p = rng.uniform(0, n - 1, size=3)
        cx, cy, cz = cell_of(p[0], p[1], p[2], block, 6, 6, 6)
        o = octant_of(d[0], d[1], d[2])
        r = abs(int(runs[o, cz, cy, cx])) - 1
        t = cube_exit_t(p[0], p[1], p[2], d[0], d[1], d[2], cx, cy, cz, r, block, 6, 6, 6,
                        n, n, n)
        for s in np.linspace(0.0, max(t, 0.0), 50):
            q = p + s * d
            if np.any(q < 0) or np.any(q > n - 1):
                break  # left the grid
            qx, qy, qz = cell_of(q[0], q[1], q[2], block, 6, 6, 6)
            assert e[qz, qy, qx] == e[cz, cy, cx], (p, d, s)


def test_forward_max_matches_brute_force():
    v = np.random.default_rng(5).normal(size=(6, 7, 9))
    v[2, 3, 4] = np.inf
    d = forward_max(v, levels=4)
    assert d.shape == (8, 4) + v.shape
    for o in range(8):
        s = (-1 if o & 4 else 1, -1 if o & 2 else 1, -1 if o & 1 else 1)
        np.testing.assert_array_equal(d[o, 0], v)
        for lev in range(1, 4):
            e = 1 << lev
            for c in np.ndindex(v.shape):
                lo = [min(c[a], c[a] + s[a] * (e - 1)) for a in range(3)]
                hi = [max(c[a], c[a] + s[a] * (e - 1)) for a in range(3)]
                box = v[max(lo[0], 0):hi[0] + 1, max(lo[1], 0):hi[1] + 1, max(lo[2], 0):hi[2] + 1]
                assert d[o, lev][c] == box.max(), (o, lev, c)
    with pytest.raises(ValueError, match="3-D"):
        forward_max(v[0])
    with pytest.raises(ValueError, match="levels"):
        forward_max(v, levels=0)


def test_skip_count_on_an_axis_ray():
    # x from 0.25 along +x, unit index speed, block 8: exit plane x = 8 − margin
    dist = cube_exit_t(0.25, 3.0, 3.0, 1.0, 0.0, 0.0, 0, 0, 0, 0, 8, 3, 3, 3, 20, 20, 20)
    assert dist == pytest.approx(8 - SKIP_MARGIN - 0.25)
    assert steps_to_skip(dist, 0.5) == 16   # samples 0.75 … 7.75 skipped, 8.25 taken
    assert steps_to_skip(-1.0, 0.5) == 1


@pytest.mark.parametrize("kw, match", [
    (dict(fields=[]), "no fields"),
    (dict(fields=[{"mn": 1}]), "expected FieldCells"),
])
def test_empty_cells_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        empty_cells(**kw)


def test_empty_cells_bad_field_values():
    mn, mx = build_minmax(np.zeros((17, 17, 17), np.float32))
    with pytest.raises(ValueError, match="range"):
        empty_cells([FieldCells(mn, mx, opacity=[0, 1], range=(1, 0))])
    with pytest.raises(ValueError, match="range"):
        empty_cells([FieldCells(mn, mx, opacity=[0, 1], range=(0, 1), scale="log10")])
    with pytest.raises(ValueError, match="scale"):
        empty_cells([FieldCells(mn, mx, opacity=[0, 1], scale="ln")])
    with pytest.raises(ValueError, match="no gmax"):
        empty_cells([FieldCells(mn, mx, tf2d=TransferFunction2D((LevoySurface(0, 1),)))])
    with pytest.raises(ValueError, match="cell shapes"):
        empty_cells([FieldCells(mn, mx), FieldCells(mn[:1], mx[:1])])
    with pytest.raises(ValueError, match="block"):
        build_minmax(np.zeros((2, 2, 2)), block=0)
    with pytest.raises(ValueError, match="3-D"):
        build_minmax(np.zeros((2, 2)))


def test_fieldcells_build_matches_parts():
    rng = np.random.default_rng(4)
    f = rng.uniform(0, 1, (10, 12, 14)).astype(np.float32)
    g = gradient(f)
    tf = TransferFunction2D((LevoySurface(0.5, 0.3, 1.0),))
    fc = FieldCells.build(f, block=4, opacity=np.zeros(16), tf2d=tf, gradient=g)
    mn, mx = build_minmax(f, block=4)
    np.testing.assert_array_equal(fc.mn, mn)
    np.testing.assert_array_equal(fc.gmax, build_gradient_max(g, block=4))
    assert FieldCells.build(f, block=4).gmax is None
    with pytest.raises(ValueError, match="needs the gradient"):
        FieldCells.build(f, tf2d=tf)


# --------------------------------------------------------------------------- in the renderer

@pytest.fixture(scope="module")
def synth_step():
    from volpipe.synth import generate
    return generate("yA31", 24095, resolution=40, fields="v02,v03,tev")


def _three_field_scene(skip, shading=True, precision="float64"):
    from volpipe import Scene
    d = {"fields": ["v02", "v03", "tev"], "image": {"width": 40, "height": 32},
         "camera": {"azimuth": 35, "elevation": 25, "distance": 2.2},
         "render": {"precision": precision, "step": 0.5, "early_termination": 0.99,
                    "empty_space_skipping": skip, "macrocell": 4},
         "transfer": {
             "v02": {"range": [0, 1], "color": [0.2, 0.45, 0.9],
                     "levoy": [{"value": 0.5, "radius": 1.0, "opacity": 0.6}]},
             "v03": {"range": [0, 1], "color": [0.55, 0.35, 0.2],
                     "opacity": [[0.05, 0.0], [0.5, 0.8]]},
             "tev": {"range": [0.02, 0.7], "colormap": "inferno",
                     "opacity": [[0.1, 0.0], [0.7, 0.3]]}}}
    if shading:
        d["shading"] = {}
    return Scene.from_dict(d)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_skipping_does_not_change_a_shaded_three_field_image(synth_step, precision):
    import volpipe
    on = volpipe.render(_three_field_scene(True, precision=precision), synth_step)
    off = volpipe.render(_three_field_scene(False, precision=precision), synth_step)
    assert on.rgba[..., 3].max() > 0.5  # the scene shows something
    np.testing.assert_allclose(on.rgba, off.rgba, rtol=0, atol=1e-6)
    assert on.stats["samples_skipped"] > 0.2 * off.stats["samples"]
    assert on.stats["samples"] + on.stats["samples_skipped"] == off.stats["samples"]
    assert off.stats["samples_skipped"] == 0


def test_auto_macrocell_edge_follows_the_cell_count():
    from volpipe.render.macrocells import AUTO_MAX_CELLS, block_for
    assert AUTO_MAX_CELLS == 40 ** 3
    assert block_for("auto", (128, 128, 128)) == 4
    assert block_for("auto", (161, 161, 161)) == 4  # 40 cells of edge 4 per axis
    assert block_for("auto", (162, 161, 161)) == 8  # 41 · 40 · 40 cells
    assert block_for("auto", (300, 300, 300)) == 8
    assert block_for("auto", (2, 1100, 1100)) == 8  # a slab: the count decides, not an axis
    assert block_for("auto", (2, 500, 500)) == 4
    assert block_for(6, (128, 128, 128)) == 6 and block_for(16, (300, 300, 300)) == 16


def test_auto_macrocell_renders_as_its_edge_does():
    from volpipe import Scene
    from volpipe.render.api import prepare, render
    from volpipe.synth import generate
    ts = generate("yA31", 24095, resolution=24, fields=["v02"])
    base = {"name": "auto", "fields": ["v02"],
            "camera": {"azimuth": 30, "elevation": 20, "distance": 3.0},
            "image": {"width": 24, "height": 24},
            "render": {"precision": "float64", "step": 0.5, "jitter": False},
            "transfer": {"v02": {"range": [0, 1], "colormap": "viridis",
                                 "opacity": [[0.0, 0.0], [0.4, 0.0], [0.6, 0.5], [1.0, 0.9]]}}}
    auto = Scene(base)
    four = Scene({**base, "render": {**base["render"], "macrocell": 4}})
    eight = Scene({**base, "render": {**base["render"], "macrocell": 8}})
    assert prepare(auto, ts).cells.block == 4
    a, f, e = (render(s, ts).rgba for s in (auto, four, eight))
    np.testing.assert_array_equal(a, f)
    np.testing.assert_allclose(a, e, rtol=0, atol=1e-12)  # skipping never changes the image


def test_constant_labels_mark_finite_constant_cells_by_value():
    """One label per constant (cells of equal constants share it); varying, NaN and
    infinite cells get 0."""
    mn = np.array([[[1.0, 2.0, 1.0, 0.0, -np.inf, np.inf, 3.0]]])
    mx = np.array([[[1.0, 2.0, 1.0, 0.5, np.inf, np.inf, 3.0]]])
    lab = constant_labels(mn, mx)
    assert lab.dtype == np.int32 and lab.shape == mn.shape
    v = lab[0, 0]
    assert v[0] == v[2] > 0 and v[1] > 0 and v[6] > 0 and len({v[0], v[1], v[6]}) == 3
    assert v[3] == v[4] == v[5] == 0
    with pytest.raises(ValueError, match="differ"):
        constant_labels(mn, mx[..., :3])
