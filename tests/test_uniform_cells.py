"""Uniform macrocells: visible cells whose every component is constant are composited in
closed form (one sample taken, the cell's other full steps added as a geometric series).

Truths: the cell grids equal brute-force references; with closed forms on (skipping on)
the image and depth equal the ones sampled step by step (skipping off) — with jitter,
early termination inside a uniform run, shading and mixed fields — and a constant medium
gives the exact transmittance ``(1 - a)^(L / unit)``.
"""
from __future__ import annotations

import numpy as np
import pytest

import volpipe
from volpipe import Grid, Scene, Timestep, Volume
from volpipe.render.macrocells import (UNIFORM_BASE, build_constant, build_uniform, cell_runs,
                                       n_cells, uniform_labels)


def _brute_uniform(vox, block):
    nz, ny, nx, _ = vox.shape
    shape = tuple(n_cells(n, block) for n in (nz, ny, nx))
    out = np.zeros(shape, bool)
    for cz, cy, cx in np.ndindex(shape):
        blk = vox[cz * block: min((cz + 1) * block, nz - 1) + 1,
                  cy * block: min((cy + 1) * block, ny - 1) + 1,
                  cx * block: min((cx + 1) * block, nx - 1) + 1]
        out[cz, cy, cx] = bool(np.all(blk == blk[0, 0, 0]))
    return out


def _blocky(seed, shape=(17, 13, 21), nc=2, block=4):
    """Random piecewise-constant components on a coarse lattice, noise in a few cells."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 2, size=(3, 3, 3, nc)).astype(np.float32)
    idx = [np.minimum(np.arange(n) * 3 // n, 2) for n in shape]
    vox = coarse[np.ix_(idx[0], idx[1], idx[2])].copy()
    for _ in range(3):
        z, y, x = (rng.integers(0, n) for n in shape)
        vox[z, y, x, rng.integers(0, nc)] += 0.5
    return vox


def _assert_labels(lab, uni, same):
    """``lab`` is 0 off ``uni`` and, on it, equal exactly where ``same(c, d)``."""
    np.testing.assert_array_equal(lab > 0, uni)
    cells = list(zip(*np.nonzero(uni)))
    for c in cells:
        for d in cells:
            assert (lab[c] == lab[d]) == same(c, d), (c, d)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("block", [2, 4])
def test_uniform_cells_and_labels_match_brute_force(seed, block):
    vox = _blocky(seed, block=block)
    uni = build_uniform(vox, block=block)
    np.testing.assert_array_equal(uni, _brute_uniform(vox, block))
    lab = uniform_labels(vox, uni, block=block)
    first = vox[::block, ::block, ::block]
    _assert_labels(lab, uni, lambda c, d: np.array_equal(first[c], first[d]))
    assert len(np.unique(lab[uni])) > 1  # more than one set of constants


def test_labels_take_minus_zero_as_zero():
    vox = np.zeros((5, 5, 9, 1), np.float32)
    vox[:, :, 4:] = -0.0
    lab = uniform_labels(vox, build_uniform(vox, block=4), block=4)
    assert lab.min() > 0 and np.all(lab == lab[0, 0, 0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_components_that_do_not_matter_in_a_cell_do_not_break_its_uniformity(seed):
    """``relevant`` leaves out, per cell, the components no visible channel reads there."""
    block = 4
    vox = _blocky(seed, nc=3, block=block)
    rng = np.random.default_rng(seed + 10)
    vox[..., 2] += rng.random(vox.shape[:3], dtype=np.float32)  # a component varying everywhere
    const = build_constant(vox, block=block)
    for c in range(3):
        np.testing.assert_array_equal(const[..., c], _brute_uniform(vox[..., c:c + 1], block))
    assert not const[..., 2].any()
    np.testing.assert_array_equal(build_uniform(vox, block=block), const.all(axis=3))
    rel = np.ones(const.shape, bool)
    rel[..., 2] = rng.random(const.shape[:3]) < 0.3  # component 2 matters in a few cells
    uni = build_uniform(vox, block=block, constant=const, relevant=rel)
    np.testing.assert_array_equal(uni, np.all(const | ~rel, axis=3))
    assert uni.sum() > build_uniform(vox, block=block).sum()
    lab = uniform_labels(vox, uni, block=block, relevant=rel)
    first = vox[::block, ::block, ::block]
    _assert_labels(lab, uni, lambda c, d: np.array_equal(rel[c], rel[d]) and np.array_equal(
        first[c][rel[c]], first[d][rel[c]]))
    with pytest.raises(ValueError, match="relevant has shape"):
        uniform_labels(vox, uni, block=block, relevant=rel[..., :2])
    with pytest.raises(ValueError, match="relevant has shape"):
        build_uniform(vox, block=block, relevant=rel[:1])


def test_a_nan_cell_is_never_uniform_and_bad_shapes_are_errors():
    vox = np.zeros((9, 9, 9, 1), np.float32)
    vox[1, 1, 1, 0] = np.nan
    uni = build_uniform(vox, block=4)
    assert not uni[0, 0, 0] and uni[1, 1, 1]
    with pytest.raises(ValueError, match=r"\(nz, ny, nx, nc\)"):
        build_uniform(np.zeros((4, 4, 4)), block=2)


def test_cell_runs_code_uniform_boxes_below_uniform_base():
    empty = np.zeros((3, 3, 3), bool)
    empty[0] = True
    lab = np.zeros((3, 3, 3), np.int32)
    lab[2] = 7  # uniform, one set of constants
    lab[2, 2, 2] = 5  # another
    lab[0, 0, 0] = 3  # ignored: the cell is empty
    runs = cell_runs(empty, lab)
    assert runs.shape == (8, 3, 3, 3)
    assert np.all(runs[:, 0] >= 1)
    assert np.all(runs[:, 2] <= UNIFORM_BASE - 1)
    assert np.all((runs[:, 1] < 0) & (runs[:, 1] > UNIFORM_BASE))  # visible, not uniform
    # heading +z, +y, +x from (2, 0, 0): the box of edge 2 would hold the other label
    assert runs[0, 2, 0, 0] == UNIFORM_BASE - 2
    assert runs[0, 2, 1, 1] == UNIFORM_BASE - 1
    assert runs[7, 2, 2, 2] == UNIFORM_BASE - 1  # heading -z meets the visible layer
    # heading +z (out of the grid), -y, -x from (2, 1, 1): the box, clipped to the grid,
    # holds label 7 alone however large: the cap, the grid's largest dimension
    assert runs[3, 2, 1, 1] == UNIFORM_BASE - 3
    assert np.all(runs[4, 0] == 3)  # the empty layer heading -z, out of the grid
    assert np.all(runs[0, 0] == 1)  # heading +z, into the visible layer
    # heading -z from the visible layer meets the empty one at once; +z the uniform one
    assert np.all(runs[4, 1] == -1) and np.all(runs[0, 1] == -1)


# --------------------------------------------------------------------------- renders

def _slab_timestep(n=33):
    """A constant slab (uniform cells) in front of a noisy one, in empty space: the
    second field is constant where the first is, noisy elsewhere."""
    rng = np.random.default_rng(7)
    a = np.zeros((n, n, n), np.float32)
    a[4:20, 3:30, 3:30] = 0.8
    a[20:29, 3:30, 3:30] = rng.random((9, 27, 27), dtype=np.float32)
    b = np.where(a > 0, 0.3, 0.0).astype(np.float32)
    b[20:29] = rng.random((9, n, n), dtype=np.float32) * (a[20:29] > 0)
    grid = Grid((n, n, n), origin=(0.0, 0.0, 0.0), spacing=(1.0, 1.2, 0.9))
    return Timestep({"a": Volume(a, grid, name="a"), "b": Volume(b, grid, name="b")})


OPAC = [[0.0, 0.0], [0.1, 0.0], [0.5, 0.03], [1.0, 0.2]]


def _veiled_timestep(n=33):
    """:func:`_slab_timestep` with the second field noisy inside the constant slab, but
    below the value where its transfer function becomes visible (``VEILED``)."""
    ts = _slab_timestep(n)
    a, b = ts["a"].data, ts["b"].data.copy()
    rng = np.random.default_rng(11)
    slab = (a == np.float32(0.8))
    b[slab] = rng.random(int(slab.sum()), dtype=np.float32) * 0.4
    return Timestep({"a": ts["a"], "b": Volume(b, ts["a"].grid, name="b")})


VEILED = {"range": [0, 1], "colormap": "magma", "opacity": [[0, 0], [0.5, 0.0], [1, 0.4]]}


def _scene(**over):
    d = {"fields": ["a"], "image": {"width": 24, "height": 20},
         "camera": {"azimuth": 20, "elevation": 70, "distance": 2.4},
         "render": {"precision": "float64", "step": 0.5, "jitter": False, "macrocell": 4},
         "transfer": {"a": {"range": [0, 1], "colormap": "viridis", "opacity": OPAC}}}
    for key, val in over.items():
        d[key] = {**d.get(key, {}), **val} if isinstance(val, dict) else val
    return Scene.from_dict(d)


CASES = {
    "plain": {},
    "jitter": {"render": {"jitter": True, "seed": 5}},
    "terminate": {"render": {"early_termination": 0.5},
                  "transfer": {"a": {"range": [0, 1], "colormap": "viridis",
                                     "opacity": [[0.0, 0.0], [0.1, 0.0], [0.8, 0.08], [1, 0.08]]}}},
    "shaded": {"shading": {"model": "phong"}},
    "mixed": {"fields": ["a", "b"],
              "transfer": {"a": {"range": [0, 1], "colormap": "viridis", "opacity": OPAC},
                           "b": {"range": [0, 1], "colormap": "magma",
                                 "opacity": [[0, 0], [0.2, 0.1], [1, 0.4]]}}},
    "float32": {"render": {"precision": "float32"}},
    # b varies inside a's constant slab but is transparent there: the slab stays uniform
    "veiled": {"fields": ["a", "b"],
               "transfer": {"a": {"range": [0, 1], "colormap": "viridis", "opacity": OPAC},
                            "b": VEILED}},
    "veiled_shaded": {"fields": ["a", "b"], "shading": {"model": "phong"},
                      "transfer": {"a": {"range": [0, 1], "colormap": "viridis",
                                         "opacity": OPAC}, "b": VEILED}},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_closed_form_uniform_cells_equal_sampling_every_step(case):
    ts = _veiled_timestep() if case.startswith("veiled") else _slab_timestep()
    s = _scene(**CASES[case])
    on = volpipe.render(s, ts)
    off = volpipe.render(s.with_overrides({"render.empty_space_skipping": False}), ts)
    share = 0.05 if case == "terminate" else 0.1  # rays there stop early, inside the slab
    assert on.stats["samples_closed_form"] > share * off.stats["samples"], on.stats
    assert on.stats["uniform_cells"] > 0
    assert off.stats["samples_closed_form"] == 0
    tol = 1e-6 if case == "float32" else 1e-12
    np.testing.assert_allclose(on.rgba, off.rgba, rtol=0, atol=tol)
    hit = np.isfinite(off.depth)
    assert np.array_equal(np.isfinite(on.depth), hit)
    # the sample that first reaches opacity 1/2 is the same one (same depth)
    np.testing.assert_allclose(on.depth[hit], off.depth[hit], rtol=0, atol=1e-9)
    if case == "terminate":  # some rays stop inside a uniform run
        assert off.rgba[..., 3].max() >= 0.5


@pytest.mark.parametrize("step", [0.3, 0.5, 1.7])
def test_a_constant_medium_transmits_the_closed_form(step):
    """An axis-aligned orthographic ray through a constant box of length L = 20 world
    units transmits (1 - a)^(L / unit), whatever the step, with the closed-form path."""
    n = 21
    d = np.full((n, 3, 3), 0.5, np.float32)
    grid = Grid((3, 3, n), origin=(0.0, 0.0, 0.0), spacing=(1.0, 1.0, 1.0))
    ts = Timestep({"f": Volume(d, grid, name="f")})
    a = 0.05
    s = Scene.from_dict({
        "fields": ["f"], "image": {"width": 1, "height": 1},
        "camera": {"position": [1.0, 1.0, 100.0], "focal_point": [1.0, 1.0, 0.0],
                   "view_up": [0.0, 1.0, 0.0], "projection": "orthographic",
                   "parallel_scale": 0.01},
        "render": {"precision": "float64", "step": step, "jitter": False, "macrocell": 4,
                   "early_termination": 1.0},
        "transfer": {"f": {"range": [0, 1], "color": [1.0, 1.0, 1.0],
                           "opacity": [[0, a], [1, a]]}}})
    r = volpipe.render(s, ts)
    assert r.stats["samples_closed_form"] > 0
    assert r.rgba[0, 0, 3] == pytest.approx(1.0 - (1.0 - a) ** 20.0, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_constant_cells_from_the_fields_min_max_claim_only_constant_cells(seed):
    # volpipe.render.api._constant_cells derives the constant grid of field components from
    # their min/max grids: equal to build_constant's on finite data, and never claiming a
    # cell build_constant would not (infinities, NaN, float64 values that round together)
    from volpipe.render.api import _constant_cells, _interleave
    for block in (2, 4):
        vox = _blocky(seed, block=block)
        fields = [np.ascontiguousarray(vox[..., c]) for c in range(vox.shape[3])]
        got = _constant_cells(_interleave(fields), block, fields)
        np.testing.assert_array_equal(got, build_constant(vox, block=block))
    rng = np.random.default_rng(seed)
    f = rng.random((13, 13, 13))  # cells of 4: points 0-4, 4-8 and 8-12 per axis
    f[:5, :5, :5] = np.inf  # a cell of equal infinities: constant, but not claimed
    f[8:, 8:, 8:] = np.where(rng.random((5, 5, 5)) < 0.5, -0.0, 0.0)  # −0 equals +0
    f[:5, 8:, 8:] = 0.25 + rng.integers(0, 2, size=(5, 5, 5)) * 1e-12  # one float32 value
    f[8:, :5, :5] = 0.5  # constant, finite: claimed
    f[6, 6, 6] = np.nan
    fields = [f, np.ones((13, 13, 13), np.float32)]
    vox = _interleave(fields)
    got = _constant_cells(vox, 4, fields)
    want = build_constant(vox, block=4)
    assert not (got & ~want).any()  # claims nothing that is not constant
    assert want[0, 0, 0, 0] and not got[0, 0, 0, 0]  # the infinite cell
    assert want[0, 2, 2, 0] and not got[0, 2, 2, 0]  # float64 values one float32 apart
    assert want[2, 2, 2, 0] and got[2, 2, 2, 0]  # −0 and +0
    assert want[2, 0, 0, 0] and got[2, 0, 0, 0]  # 0.5
    assert not want[1, 1, 1, 0] and not got[1, 1, 1, 0]  # NaN
    assert got[..., 1].all()
    # with a gradient among the components it scans the voxels (build_constant itself)
    np.testing.assert_array_equal(_constant_cells(vox, 4, [f, None]), want)
