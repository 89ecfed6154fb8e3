"""Tests of the synthetic asteroid-impact generator (volpipe.synth) and `volpipe synth`."""
from __future__ import annotations

import numpy as np
import pytest

from volpipe import synth
from volpipe.cli import main
from volpipe.synth import BOUNDS_CM, LANL_FRACTIONS, OCEAN_V02, P0, generate

N = 40  # fast default resolution for these tests


def _axes(ts):
    g = ts.grid
    return [g.origin[i] + np.arange(g.dims[i]) * g.spacing[i] for i in range(3)]


@pytest.fixture(scope="module")
def series():
    """yA31 and yB31 at the LANL ids, 48³, v02/v03/tev/prs."""
    ids = [0, 4566, 8948, 16118, 24095, 32088, 44009]
    return {run: {i: generate(run, i, resolution=48) for i in ids} for run in synth.RUNS}


# ----------------------------------------------------------------------------- layout
def test_grid_is_the_contest_grid():
    ts = generate("yA31", 0, resolution=N)
    g = ts.grid
    assert g.dims == (N, N, N)
    assert np.allclose(g.bounds, BOUNDS_CM, rtol=0, atol=1e-6 * 4.6e6)
    assert g.origin == (BOUNDS_CM[0], BOUNDS_CM[2], BOUNDS_CM[4])
    assert np.allclose(g.spacing, [4.6e6 / (N - 1), 2.8e6 / (N - 1), 2.4e6 / (N - 1)])
    assert len(set(g.spacing)) == 3   # spacing differs per axis, as in the contest


def test_default_and_all_fields_dtypes_and_units():
    ts = generate("yA31", 16118, resolution=24)
    assert ts.names == ["v02", "v03", "tev", "prs"]
    assert ts.run == "yA31" and ts.timestep == 16118
    full = generate("yB31", 16118, resolution=24, fields="all")
    assert full.names == list(synth.ALL_FIELDS)
    for name in full:
        vol = full[name]
        assert vol.data.dtype == np.float32 and vol.data.flags.c_contiguous
        assert vol.data.shape == (24, 24, 24)
        assert vol.units == synth.UNITS[name]
        assert vol.stats.nonfinite == 0, name
    sub = generate("yA31", 16118, resolution=24, fields="prs,v02")
    assert sub.names == ["prs", "v02"]
    # the same field is the same whatever else is asked for
    assert np.array_equal(sub["v02"].data, ts["v02"].data)
    assert np.array_equal(full["prs"].data, generate("yB31", 16118, resolution=24, fields=["prs"])["prs"].data)


@pytest.mark.parametrize("run", synth.RUNS)
def test_value_ranges(series, run):
    for tid, ts in series[run].items():
        v02, v03, tev, prs = (ts[n].data for n in ("v02", "v03", "tev", "prs"))
        assert v02.min() >= 0 and v02.max() <= 1.016 + 1e-6, tid
        assert v03.min() >= 0 and v03.max() <= 1.016 + 1e-6, tid
        assert tev.min() >= 0.018 and tev.max() <= 1.5, tid
        assert prs.min() > 1e4 and prs.max() < 5e9, tid
        # the undisturbed ocean carries the contest's value (slightly above 1)
        assert abs(float(v02.max()) - OCEAN_V02) < 1e-6
    all_fields = generate(run, 24095, resolution=24, fields="all")
    mat = all_fields["mat"].data
    assert set(np.unique(mat)) <= {1.0, 2.0, 3.0}
    assert all_fields["rho"].data.min() > 0 and all_fields["snd"].data.min() > 0
    grd = all_fields["grd"].data
    assert np.array_equal(grd, np.floor(grd)) and grd.min() >= 1 and grd.max() <= 5
    for tid in (4566, 8948):   # nothing moves faster than the 20 km/s body (+ the 3 km/s cap)
        vel = generate(run, tid, resolution=32, fields="xdt,ydt,zdt")
        speed = np.sqrt(sum(vel[n].data.astype(np.float64) ** 2 for n in vel))
        assert 1e5 < speed.max() <= 2.0e6 + 3e5 + 1.0, (run, tid)


def test_rest_state_closed_forms():
    """Id 0: hydrostatic air and water, ambient temperature, ocean below y=0; the asteroid is
    a speck in the top corner (LANL: 24 of 27e6 points with v03 > 0)."""
    ts = generate("yA31", 0, resolution=N)
    x, y, z = _axes(ts)
    ykm = y * 1e-5
    assert 0 <= int((ts["v03"].data > 0).sum()) <= 8
    side = np.abs(z) > 3e5                       # z-planes away from the entry plane z = 0
    prs = ts["prs"].data[side]
    air = ykm > 0.5 * ts.grid.spacing[1] * 1e-5
    deep = ykm < -0.5 * ts.grid.spacing[1] * 1e-5
    expect_air = P0 * np.exp(-ykm[air] / 8.0)
    expect_water = P0 + 1.0 * 981.0 * (-y[deep])
    assert np.allclose(prs[:, air, :], expect_air[None, :, None], rtol=1e-5)
    assert np.allclose(prs[:, deep, :], expect_water[None, :, None], rtol=1e-5)
    assert prs.min() == pytest.approx(P0 * np.exp(-23.0 / 8.0), rel=1e-4)   # ~5.7e4 µbar at 23 km
    assert prs.max() == pytest.approx(P0 + 981.0 * 5e5, rel=1e-4)          # ~4.9e8 at the floor
    v02 = ts["v02"].data[side]
    assert np.all(v02[:, deep, :] == np.float32(OCEAN_V02)) and np.all(v02[:, air, :] == 0)
    assert not ts["v03"].data[side].any()
    tev = ts["tev"].data[side]
    assert np.allclose(tev[:, deep, :], 0.025) and np.all(tev <= 0.025 + 1e-7)
    assert tev[:, ykm > 11.5, :].max() == pytest.approx(0.01867, rel=1e-3)   # tropopause


@pytest.mark.parametrize("tid", [0, 8948, 24095])
def test_pressure_increases_with_depth_in_undisturbed_columns(tid):
    ts = generate("yA31", tid, resolution=N)
    prs = ts["prs"].data
    # the corner columns are far from the impact: the shocks have not reached them (or passed)
    for iz, ix in [(0, 0), (0, N - 1), (N - 1, 0), (N - 1, N - 1)]:
        col = prs[iz, :, ix].astype(np.float64)
        assert np.all(np.diff(col) < 0), (tid, iz, ix)


# ----------------------------------------------------------------------------- determinism
def test_same_seed_same_bytes_and_seeds_differ():
    a = generate("yA31", 24095, resolution=32, seed=7, fields="all")
    b = generate("yA31", 24095, resolution=32, seed=7, fields="all")
    for n in a:
        assert a[n].data.tobytes() == b[n].data.tobytes(), n
    c = generate("yA31", 24095, resolution=32, seed=8)
    assert not np.array_equal(a["v02"].data, c["v02"].data)
    assert not np.array_equal(a["tev"].data, c["tev"].data)


def test_resolution_independent_fields():
    """Band-limited noise and region sizes defined in world units: a 2N-1 grid contains the
    N grid's points, where temperature and asteroid material agree."""
    lo = generate("yA31", 24095, resolution=17, fields="tev,v03")
    hi = generate("yA31", 24095, resolution=33, fields="tev,v03")
    for n in ("tev", "v03"):
        assert np.allclose(hi[n].data[::2, ::2, ::2], lo[n].data, rtol=2e-4, atol=1e-7), n


def test_smooth_not_voxel_noise():
    """Neighbouring voxels of the lofted water differ far less than the values themselves."""
    v = generate("yA31", 44009, resolution=64, fields="v02")["v02"].data.astype(np.float64)
    air = v[:, 24:, :]
    step = np.abs(np.diff(air, axis=2)).mean()
    assert step < 0.25 * air[air > 0].std()


# ----------------------------------------------------------------------------- phenomena
def test_crater_and_splash(series):
    ts = series["yA31"][16118]
    x, y, z = _axes(ts)
    v02 = ts["v02"].data
    ix, iy, iz = np.argmin(abs(x - 0.4e5)), np.argmin(abs(y + 2.0e5)), np.argmin(abs(z))
    assert v02[iz, iy, ix] == 0                      # transient cavity 2 km below sea level
    assert v02[iz, iy, 0] == np.float32(OCEAN_V02)   # ocean far away at the same depth
    above = v02[:, y > 1e5, :]
    lofted = above[above > 0]
    assert lofted.size > 0 and np.any(lofted < 0.5) and np.any(lofted > 0.5)   # fractional spray
    # the airburst run has no deep crater
    b = series["yB31"][16118]["v02"].data
    assert b[iz, iy, ix] > 0.99


def test_shock_expands_and_decays():
    """Above the impact point the air blast front rises and weakens."""
    fronts = []
    for tid in (9200, 10500, 12244):
        ts = generate("yA31", tid, resolution=64, fields="prs")
        x, y, z = _axes(ts)
        col = ts["prs"].data[np.argmin(abs(z)), :, np.argmin(abs(x))].astype(np.float64)
        ok = y > 1.5e5
        ratio = col[ok] / (P0 * np.exp(-y[ok] / 8e5))
        fronts.append((y[ok][np.argmax(ratio)], ratio.max()))
    assert fronts[0][0] < fronts[1][0] < fronts[2][0]
    assert fronts[0][1] > fronts[1][1] > fronts[2][1] > 1.05


def test_surface_wave_moves_outwards():
    """The sea surface (water column height from v02) is disturbed ever farther out."""
    fronts = []
    for tid in (16118, 24095, 32088, 44009):
        ts = generate("yA31", tid, resolution=64, fields="v02")
        x, y, z = _axes(ts)
        v = ts["v02"].data[:, y < 0.8e5, :] / OCEAN_V02    # below the spray, sheet by sheet
        column = v.sum(axis=1) * ts.grid.spacing[1]         # water depth (cm) per (z, x)
        rest = column[0, 0]
        r = np.hypot(x[None, :], z[:, None])
        disturbed = np.abs(column - rest) > 0.02 * ts.grid.spacing[1]
        fronts.append(r[disturbed].max())
    assert all(a < b for a, b in zip(fronts, fronts[1:])), fronts
    assert 5e5 < fronts[0] and fronts[-1] < 2.6e6


def test_hot_trail_plume_and_airburst_differ_above_surface(series):
    a, b = series["yA31"], series["yB31"]
    ts = a[4566]                                           # entry: hot trail, no impact yet
    assert ts["tev"].data.max() > 0.3
    assert 0.6 < a[8948]["tev"].data.max() <= 1.5          # vapour plume ~1 eV right after impact
    x, y, z = _axes(ts)
    up = y > 2e5
    for tid in (8948, 16118, 24095):
        ta = a[tid]["tev"].data[:, up, :]
        tb = b[tid]["tev"].data[:, up, :]
        assert np.abs(ta - tb).max() > 0.05, tid
    # the airburst is hottest aloft (around 5 km) while the direct impact is hottest near the sea
    band = (y > 3e5) & (y < 9e5)
    assert b[8948]["tev"].data[:, band, :].max() > 2 * a[8948]["tev"].data[:, band, :].max()


def test_fractions_grow_and_match_lanl(series):
    for run in synth.RUNS:
        f02 = [float((ts["v02"].data > 0).mean()) for ts in series[run].values()]
        f03 = [float((ts["v03"].data > 0).mean()) for ts in series[run].values()]
        assert all(b >= a - 1e-4 for a, b in zip(f02, f02[1:])), (run, f02)
        assert all(b >= a for a, b in zip(f03, f03[1:])), (run, f03)
        assert f03[0] < 1e-4 and f03[-1] > 0.03
    g = series["yA31"][0].grid
    y = g.origin[1] + np.arange(g.dims[1]) * g.spacing[1]
    ocean_rest = float(np.mean(y <= 0.5 * g.spacing[1]))   # this grid's share of points in the sea
    for tid, ts in series["yA31"].items():
        want02, want03 = LANL_FRACTIONS[tid]
        got02 = float((ts["v02"].data > 0).mean()) - (ocean_rest - 0.18)
        got03 = float((ts["v03"].data > 0).mean())
        assert got02 == pytest.approx(want02, abs=0.01), tid         # within 1 point of the box
        assert got03 == pytest.approx(want03, rel=0.15, abs=2e-4), tid


def test_value_distributions_resemble_lanl(series):
    """Late on, most asteroid material is a dilute haze (LANL 44009: 98% of v03 > 0 is
    below 1e-4) and about a third of the lofted water is below 0.01 (LANL: 29%)."""
    ts = series["yA31"][44009]
    v03 = ts["v03"].data
    pos = v03[v03 > 0]
    assert np.mean(pos < 1e-4) > 0.85
    v02 = ts["v02"].data
    air = v02[(v02 > 0) & (v02 < 0.99)]
    assert 0.15 < np.mean(air < 0.01) < 0.5


def test_lanl_table_matches_histograms(shared_data):
    pq = pytest.importorskip("pyarrow.parquet")
    folder = shared_data / "asteroid-histograms"
    if not folder.is_dir():
        pytest.skip(f"{folder} not found")
    for tid, (f02, f03) in LANL_FRACTIONS.items():
        for name, want in (("v02", f02), ("v03", f03)):
            t = pq.read_table(folder / f"pv_insitu_300x300x300_{tid:05d}_2dxp_rowid_{name}.parquet")
            ymin = np.asarray(t.column("y-min"))
            counts = np.asarray(t.column("counts"), np.int64)
            assert counts.sum() == 300 ** 3
            assert counts[ymin > 0].sum() / 300 ** 3 == pytest.approx(want, abs=1e-6), (tid, name)


def test_target_interpolation():
    assert synth.lanl_target_fractions(4566) == pytest.approx(LANL_FRACTIONS[4566])
    mid = synth.lanl_target_fractions((16118 + 20060) // 2)
    assert LANL_FRACTIONS[16118][1] < mid[1] < LANL_FRACTIONS[20060][1]
    last = synth.lanl_target_fractions(49978)
    assert last[0] > LANL_FRACTIONS[44009][0] and last[1] > LANL_FRACTIONS[44009][1]


# ----------------------------------------------------------------------------- ids, bad input
def test_timestep_ids():
    assert synth.timestep_ids(1) == [0]
    assert synth.timestep_ids(2) == [0, 49978]
    ids = synth.timestep_ids(8)
    assert ids[0] == 0 and ids[-1] == 49978 and len(set(ids)) == 8 and ids == sorted(ids)
    assert synth.timestep_ids(8) == ids
    assert synth.file_name(300, 4566) == "pv_insitu_300x300x300_04566.vti"


@pytest.mark.parametrize("kwargs, match", [
    (dict(resolution=1), "resolution .* got 1"),
    (dict(resolution=1025), "resolution .* got 1025"),
    (dict(resolution=32.5), "resolution .* got 32.5"),
    (dict(resolution="big"), "resolution .* got 'big'"),
    (dict(run="yC31"), "run must be one of .* got 'yC31'"),
    (dict(timestep_id=-1), "timestep id .* got -1"),
    (dict(timestep_id=49979), "timestep id .* got 49979"),
    (dict(fields="v02,pressure"), r"unknown field\(s\) \['pressure'\]"),
    (dict(fields=[]), "at least one"),
    (dict(seed=-3), "seed .* got -3"),
    (dict(seed="x"), "seed .* got 'x'"),
])
def test_generate_rejects_bad_input(kwargs, match):
    args = dict(run="yA31", timestep_id=0, resolution=8)
    args.update(kwargs)
    run, tid = args.pop("run"), args.pop("timestep_id")
    with pytest.raises(ValueError, match=match):
        generate(run, tid, **args)


@pytest.mark.parametrize("n", [0, -2, 1.5, "3"])
def test_timestep_ids_rejects_bad_counts(n):
    with pytest.raises(ValueError, match="number of timesteps"):
        synth.timestep_ids(n)


# ----------------------------------------------------------------------------- files and CLI
def test_write_run_files_read_back(tmp_path):
    pv = pytest.importorskip("pyvista")
    paths = synth.write_run(tmp_path, run="yB31", resolution=20, timesteps=[0, 16118],
                            seed=3, fields="all", progress=False)
    assert [p.name for p in paths] == ["pv_insitu_20x20x20_00000.vti", "pv_insitu_20x20x20_16118.vti"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [p.name for p in paths]   # no temp files
    ref = generate("yB31", 16118, resolution=20, seed=3, fields="all")
    mesh = pv.read(str(paths[1]))
    assert tuple(mesh.dimensions) == (20, 20, 20)
    assert np.allclose(mesh.bounds, BOUNDS_CM, rtol=0, atol=1.0)
    assert list(mesh.point_data.keys()) == list(synth.ALL_FIELDS)
    for name in synth.ALL_FIELDS:
        arr = np.asarray(mesh.point_data[name])
        assert arr.dtype == np.float32
        assert np.array_equal(arr.reshape(20, 20, 20), ref[name].data), name


@pytest.mark.parametrize("timesteps, match", [(0, "number of timesteps"), (True, "timesteps"),
                                               ([], "at least one id"), ([5, 50000], "got 50000")])
def test_write_run_rejects_bad_timesteps(tmp_path, timesteps, match):
    with pytest.raises(ValueError, match=match):
        synth.write_run(tmp_path / "o", resolution=8, timesteps=timesteps, progress=False)
    assert not (tmp_path / "o").exists()


def test_cli_single_run(tmp_path, capsys):
    pv = pytest.importorskip("pyvista")
    assert main(["synth", "--resolution", "24", "--timesteps", "3", "--quiet", "--out", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("*.vti"))
    assert [f.name for f in files] == [f"pv_insitu_24x24x24_{i:05d}.vti" for i in (0, 24989, 49978)]
    mesh = pv.read(str(files[1]))
    assert np.allclose(mesh.bounds, BOUNDS_CM, rtol=0, atol=1.0)
    assert list(mesh.point_data.keys()) == ["v02", "v03", "tev", "prs"]


def test_cli_both_runs_and_ids(tmp_path):
    assert main(["synth", "--run", "both", "--resolution", "12", "--ids", "8948,0", "--fields", "v02",
                 "--quiet", "--out", str(tmp_path)]) == 0
    for run in synth.RUNS:
        assert sorted(f.name for f in (tmp_path / run).iterdir()) == [
            "pv_insitu_12x12x12_00000.vti", "pv_insitu_12x12x12_08948.vti"]


@pytest.mark.parametrize("argv, needle", [
    (["--resolution", "1"], "--resolution 1"),
    (["--resolution", "2000"], "--resolution 2000"),
    (["--resolution", "abc"], "--resolution 'abc'"),
    (["--timesteps", "0"], "--timesteps 0"),
    (["--ids", "5,60000"], "--ids 60000"),
    (["--ids", ","], "--ids ','"),
    (["--run", "yC31"], "--run 'yC31'"),
    (["--fields", "v02,velocity"], "--fields 'v02,velocity'"),
    (["--seed", "-1"], "--seed -1"),
])
def test_cli_rejects_bad_values(tmp_path, capsys, argv, needle):
    assert main(["synth", *argv, "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_cli_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["synth", "--resolution", "8", "--timesteps", "1", "--quiet", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err


# ----------------------------------------------------------------------------- properties
from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(run=st.sampled_from(synth.RUNS), tid=st.integers(0, synth.LAST_ID),
       seed=st.integers(0, 2**31), n=st.integers(2, 12))
def test_any_id_seed_resolution_gives_valid_fields(run, tid, seed, n):
    ts = generate(run, tid, resolution=n, seed=seed, fields="all")
    for name in ts:
        d = ts[name].data
        assert d.shape == (n, n, n) and d.dtype == np.float32 and np.isfinite(d).all(), name
    assert ts["v02"].data.min() >= 0 and ts["v02"].data.max() <= 1.016 + 1e-6
    assert ts["v03"].data.min() >= 0 and ts["v03"].data.max() <= 1.016 + 1e-6
    assert ts["prs"].data.min() > 0 and ts["tev"].data.min() > 0 and ts["rho"].data.min() > 0
