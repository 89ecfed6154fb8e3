"""The data model: grids, statistics with non-finite values, volumes, timesteps."""
from __future__ import annotations

import numpy as np
import pytest

from volpipe import FieldStats, Grid, Timestep, Volume, VolumeError


def test_grid_geometry_is_xyz_and_shape_is_zyx():
    g = Grid((4, 3, 2), origin=(1.0, -2.0, 0.5), spacing=(0.5, 2.0, 3.0))
    assert g.shape == (2, 3, 4)
    assert g.bounds == (1.0, 2.5, -2.0, 2.0, 0.5, 3.5)
    assert g.extent == (1.5, 4.0, 3.0)
    assert g.center == (1.75, 0.0, 2.0)
    assert g.min_spacing == 0.5
    assert Grid.from_dict(g.to_dict()) == g


@pytest.mark.parametrize("kwargs, key", [
    ({"dims": (0, 3, 3)}, "dims"),
    ({"dims": (3, 3)}, "dims"),
    ({"dims": (3, 3, 3), "spacing": (1, 0, 1)}, "spacing"),
    ({"dims": (3, 3, 3), "spacing": (1, float("nan"), 1)}, "spacing"),
    ({"dims": (3, 3, 3), "origin": (0, float("inf"), 0)}, "origin"),
])
def test_grid_rejects_bad_values_naming_them(kwargs, key):
    with pytest.raises(VolumeError, match=key):
        Grid(**kwargs)


def test_stats_count_nonfinite_and_ignore_them():
    a = np.arange(24, dtype=np.float32).reshape(2, 3, 4)
    a[0, 0, 0] = np.nan
    a[1, 2, 3] = np.inf
    a[1, 2, 2] = -np.inf
    s = FieldStats.of(a, chunk=5)  # chunking must not change the result
    finite = a[np.isfinite(a)]
    assert (s.nan, s.inf, s.finite) == (1, 2, 21)
    assert s.min == finite.min() and s.max == finite.max()
    assert s.mean == pytest.approx(finite.mean(dtype=np.float64))


def test_stats_of_all_nan_field():
    s = FieldStats.of(np.full((2, 2, 2), np.nan, dtype=np.float32))
    assert s.finite == 0 and s.nan == 8 and np.isnan(s.min) and np.isnan(s.max)


def test_volume_is_float32_c_contiguous_and_keeps_such_arrays():
    a64 = np.asfortranarray(np.random.default_rng(0).random((3, 4, 5)))
    v = Volume(a64, name="rho")
    assert v.data.dtype == np.float32 and v.data.flags.c_contiguous
    assert v.grid.dims == (5, 4, 3)
    a32 = np.zeros((3, 4, 5), np.float32)
    assert Volume(a32).data is a32  # memory maps stay memory maps


def test_volume_rejects_mismatched_grid_and_bad_dtype():
    with pytest.raises(VolumeError, match=r"shape \(3, 4, 5\).*expected shape \(5, 4, 3\)"):
        Volume(np.zeros((3, 4, 5)), Grid((3, 4, 5)), name="v02")
    with pytest.raises(VolumeError, match="3-D"):
        Volume(np.zeros((3, 4)))
    with pytest.raises(VolumeError, match="numeric"):
        Volume(np.array([[["a"]]]))


def test_timestep_requires_one_grid_and_names_missing_fields():
    g = Grid((2, 2, 2))
    ts = Timestep({"a": Volume(np.zeros(g.shape), g, name="a"),
                   "b": Volume(np.ones(g.shape), g, name="b")}, timestep=4566, run="yA31")
    assert ts.names == ["a", "b"] and ts.grid == g
    assert ts.select(["b"]).names == ["b"]
    with pytest.raises(KeyError, match=r"\['c'\].*\['a', 'b'\]"):
        ts.select(["c"])
    with pytest.raises(KeyError, match="'zz'"):
        ts["zz"]
    other = Grid((2, 2, 2), spacing=(2, 1, 1))
    with pytest.raises(VolumeError, match="grid"):
        Timestep({"a": Volume(np.zeros(g.shape), g), "b": Volume(np.zeros(g.shape), other)})
    with pytest.raises(VolumeError, match="at least one field"):
        Timestep({})
