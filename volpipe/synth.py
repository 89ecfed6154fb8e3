"""Synthetic stand-in for the LANL deep-water asteroid-impact ensemble (SciVis 2018).

:func:`generate` builds one timestep with the contest's layout — point fields
indexed ``[z, y, x]`` on an N×N×N grid over the contest bounds (cm), float32,
the contest's array names and units — and :func:`write_run` writes a series of
``pv_insitu_{N}x{N}x{N}_{id:05d}.vti`` files. Two runs are modelled:

``yA31``
    a 250 m asteroid entering at 45° at 20 km/s that hits the ocean intact:
    hot entry trail, transient crater, splash curtain and spray dome, vapour
    plume with asteroid material, hemispherical shocks in air and water (with
    the sea-floor reflection), outgoing surface wave.
``yB31``
    the same body fragmenting from 15 km altitude and bursting at 5 km: a
    fireball and blast wave above the surface, a shallow blast depression and a
    weaker splash, the debris cloud aloft.

The phenomena are parametric shapes (paraboloids, cones, ellipsoids, shells),
broken up with band-limited noise (sums of random plane waves with 1.5–12 km
wavelengths, so the same seed gives the same physical field at every
resolution). The sizes of the water-spray and asteroid-material regions are
calibrated each step so that the fraction of points with ``v02 > 0`` and
``v03 > 0`` follows LANL's published yA31 histograms (:data:`LANL_FRACTIONS`).
It is a stand-in with plausible magnitudes, not a physical simulation.

All lengths inside this module are km and times s unless named otherwise;
outputs are in the contest's units (cm, µbar, eV, g/cm³, cm/s).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .volume import Grid, Timestep, Volume

__all__ = [
    "RUNS", "ALL_FIELDS", "DEFAULT_FIELDS", "UNITS", "BOUNDS_CM", "LAST_ID", "LANL_FRACTIONS",
    "OCEAN_V02", "contest_grid", "timestep_ids", "parse_fields", "generate", "file_name",
    "write_run", "lanl_target_fractions", "calibration_table", "calibration_markdown",
]

# --------------------------------------------------------------------------- layout
RUNS = ("yA31", "yB31")
#: The eleven point arrays of a full contest file, in the contest's order.
ALL_FIELDS = ("rho", "prs", "tev", "xdt", "ydt", "zdt", "snd", "grd", "mat", "v02", "v03")
DEFAULT_FIELDS = ("v02", "v03", "tev", "prs")
UNITS = {"rho": "g/cm^3", "prs": "ubar", "tev": "eV", "xdt": "cm/s", "ydt": "cm/s",
         "zdt": "cm/s", "snd": "cm/s", "grd": "", "mat": "", "v02": "", "v03": ""}
#: Contest bounds in cm: (xmin, xmax, ymin, ymax, zmin, zmax); y is up, sea level at y = 0.
BOUNDS_CM = (-2.3e6, 2.3e6, -5.0e5, 2.3e6, -1.2e6, 1.2e6)
LAST_ID = 49978
MAX_RESOLUTION = 1024

#: LANL's yA31 histograms (``../shared/data/asteroid-histograms``, 300³ = 27e6 points):
#: timestep id -> (fraction of points with v02 > 0, fraction with v03 > 0). Measured
#: from the parquet files by summing the counts of buckets with y-min > 0.
LANL_FRACTIONS = {
    0: (0.180000, 0.000001), 4566: (0.180000, 0.001600), 8948: (0.180117, 0.004736),
    12244: (0.182839, 0.008321), 16118: (0.192291, 0.016088), 20060: (0.214875, 0.029513),
    24095: (0.236145, 0.041273), 28108: (0.260115, 0.043191), 32088: (0.274155, 0.043072),
    36069: (0.283385, 0.044708), 40045: (0.298089, 0.047011), 44009: (0.326468, 0.048919),
}
#: v02 of the undisturbed ocean in the contest files (all of it lies in [1.015625, 1.01587)).
OCEAN_V02 = 1.0157

# --------------------------------------------------------------------------- physics constants
P0 = 1.01325e6          # sea-level air pressure, µbar (= dyn/cm²)
H_SCALE = 8.0           # atmospheric scale height, km
RHO_AIR0 = 1.225e-3     # sea-level air density, g/cm³
RHO_WATER = 1.0         # g/cm³
RHO_ROCK = 3.0          # asteroid (stony) density, g/cm³
G_CGS = 981.0           # cm/s²
DPDY_WATER = RHO_WATER * G_CGS * 1e5   # hydrostatic gradient, µbar per km of depth (≈9.8e7)
K_WATER = 2.2e10        # bulk modulus of water, µbar
T_SEA = 0.0250          # air / water temperature at sea level, eV (≈290 K)
T_TROPO = 0.01867       # tropopause temperature, eV (216.65 K)
LAPSE = (T_SEA - T_TROPO) / 11.0       # eV per km up to 11 km
C_AIR = 3.4e4           # sound speed in air at T_SEA, cm/s
C_WATER = 1.5e5         # cm/s
C_ROCK = 5.0e5          # cm/s
SIN45 = COS45 = float(np.sqrt(0.5))

V_ENTRY = 20.0          # km/s along the path
R_BODY = 0.125          # asteroid radius, km (250 m diameter)
A_START = 31.0          # path distance of the body from the impact point at id 0 (inside the box's
                        # top corner: LANL's id 0 already has 24 points with v03 > 0)
TAU_IMPACT = 0.17       # fraction of the id range at which the body reaches the sea (id ≈ 8496)
T_IMPACT = A_START / V_ENTRY           # 1.55 s of flight
S_END = 90.0            # seconds after impact at the last id
X_IMPACT = 0.0          # impact point (x, z) = (0, 0) km

H_FRAG = 15.0           # yB31: fragmentation starts at this altitude, km
H_BURST = 5.0           # yB31: airburst altitude, km
N_FRAGMENTS = 6
A_FRAG = H_FRAG / SIN45
A_BURST = H_BURST / SIN45
T_BURST = (A_START - A_BURST) / V_ENTRY
YB_WATER_SCALE = 0.6    # yB31 lofts this share of yA31's extra water (our choice, no LANL figure)

#: Smallest positive volume fraction written (LANL's histograms have no positive value below
#: their finest bucket, 2^-20 ≈ 9.5e-7; most of the late v03 > 0 points sit just above it).
V_FLOOR = 1.2e-6
CAL_N = 64              # calibration grid (points per axis) for the v02 / v03 region sizes


# --------------------------------------------------------------------------- small helpers
def contest_grid(resolution: int = 128) -> Grid:
    """The contest grid with ``resolution`` points per axis.

    Parameters
    ----------
    resolution : int
        Points per axis, 2 to :data:`MAX_RESOLUTION`.

    Returns
    -------
    Grid
        Spanning :data:`BOUNDS_CM` (world units: cm); the spacing differs per axis.

    Raises
    ------
    ValueError
        For a resolution that is not an integer in that range.
    """
    n = _check_resolution(resolution)
    lo = np.array(BOUNDS_CM[0::2])
    hi = np.array(BOUNDS_CM[1::2])
    return Grid((n, n, n), tuple(lo), tuple((hi - lo) / (n - 1)))


def _check_int(value, lo: int, hi: int, what: str) -> int:
    """``value`` as an int when it is an integer in ``lo..hi``, else a ValueError naming
    ``what``, the value and the range."""
    try:
        n = int(value)
    except (TypeError, ValueError):
        n = None
    if n is None or n != value or not lo <= n <= hi:
        raise ValueError(f"{what} must be an integer in {lo}..{hi}, got {value!r}")
    return n


def _check_resolution(resolution) -> int:
    return _check_int(resolution, 2, MAX_RESOLUTION, "resolution")


def _check_run(run) -> str:
    if run not in RUNS:
        raise ValueError(f"run must be one of {list(RUNS)}, got {run!r}")
    return run


def _check_id(timestep_id) -> int:
    return _check_int(timestep_id, 0, LAST_ID, "timestep id")


def parse_fields(fields) -> tuple[str, ...]:
    """Normalise a field selection.

    Parameters
    ----------
    fields : str or sequence of str
        ``"all"``, comma-separated names (``"v02,v03"``) or a sequence of names.

    Returns
    -------
    tuple of str
        The names without repeats, in the given order (``"all"``: :data:`ALL_FIELDS`).

    Raises
    ------
    ValueError
        For an empty selection or a name outside :data:`ALL_FIELDS`.
    """
    if isinstance(fields, str):
        if fields.strip() == "all":
            return ALL_FIELDS
        fields = [f.strip() for f in fields.split(",") if f.strip()]
    names = list(dict.fromkeys(fields))
    if not names:
        raise ValueError(f"fields must name at least one of {list(ALL_FIELDS)} (or 'all'), got {fields!r}")
    bad = [f for f in names if f not in ALL_FIELDS]
    if bad:
        raise ValueError(f"unknown field(s) {bad}; expected names among {list(ALL_FIELDS)} or 'all'")
    return tuple(names)


def timestep_ids(n: int) -> list[int]:
    """``n`` contest-like timestep ids spread evenly over ``0..49978`` (both ends included).

    Parameters
    ----------
    n : int
        Number of ids, 1 to ``LAST_ID + 1``.

    Returns
    -------
    list of int
        ``[0]`` for ``n == 1``; else ``round(linspace(0, 49978, n))``.

    Raises
    ------
    ValueError
        For ``n`` that is not an integer in that range.
    """
    k = _check_int(n, 1, LAST_ID + 1, "number of timesteps")
    if k == 1:
        return [0]
    return [int(v) for v in np.rint(np.linspace(0, LAST_ID, k))]


def file_name(resolution: int, timestep_id: int) -> str:
    """The contest file name of one timestep.

    Parameters
    ----------
    resolution : int
        Points per axis, 2 to :data:`MAX_RESOLUTION`.
    timestep_id : int
        Timestep id, 0 to :data:`LAST_ID`.

    Returns
    -------
    str
        e.g. ``pv_insitu_300x300x300_04566.vti``.

    Raises
    ------
    ValueError
        For a resolution or id out of range.
    """
    n = _check_resolution(resolution)
    return f"pv_insitu_{n}x{n}x{n}_{_check_id(timestep_id):05d}.vti"


def lanl_target_fractions(timestep_id: int) -> tuple[float, float]:
    """LANL's yA31 (v02 > 0, v03 > 0) point fractions, linearly interpolated in id.

    After the last histogram (44009) the mean trend of the last three is continued.

    Parameters
    ----------
    timestep_id : int
        Timestep id.

    Returns
    -------
    f02, f03 : float
        Fractions (0 to 1) of grid points with ``v02 > 0`` and with ``v03 > 0``.
    """
    ids = np.array(sorted(LANL_FRACTIONS), float)
    f02 = np.array([LANL_FRACTIONS[int(i)][0] for i in ids])
    f03 = np.array([LANL_FRACTIONS[int(i)][1] for i in ids])
    i = float(timestep_id)
    if i <= ids[-1]:
        return float(np.interp(i, ids, f02)), float(np.interp(i, ids, f03))
    slope = lambda f: (f[-1] - f[-3]) / (ids[-1] - ids[-3])  # noqa: E731
    return float(f02[-1] + slope(f02) * (i - ids[-1])), float(f03[-1] + slope(f03) * (i - ids[-1]))


def _smoothstep(a, b, x):
    t = np.clip((x - a) / (b - a), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _blast_profile(xi):
    """Friedlander-like shell in ``xi = (r - R) / width``: 1 at the front, decaying behind it
    with a negative phase (minimum −e⁻² at xi = −2), the front smoothed over 0.35 width."""
    # |xi| clipped at 30 before squaring: exp(-(30/0.35)^2) is already 0.0 in float64, and
    # an unclipped square of a huge xi (any seed and resolution) would overflow.
    return np.where(xi <= 0, (1.0 + xi) * np.exp(np.maximum(xi, -30.0)),
                    np.exp(-(np.minimum(np.abs(xi), 30.0) / 0.35) ** 2))


def _below(h, y, cell):
    """Volume fraction of a cell of height ``cell`` centred at ``y`` lying below level ``h``."""
    return np.clip(0.5 + (h - y) / cell, 0.0, 1.0)


# --------------------------------------------------------------------------- band-limited noise
class _Noise:
    """A smooth random field: a sum of plane waves with random directions/phases.

    Values lie in [-1, 1] (clipped, typical spread about ±0.6); wavelengths are in
    ``[lam_min, lam_max]`` km, so the field is band-limited and independent of
    the sampling grid. Phases drift slowly with time for coherent animations.
    """

    def __init__(self, rng: np.random.Generator, *, modes: int, lam_min: float, lam_max: float,
                 drift: float = 0.02) -> None:
        d = rng.normal(size=(modes, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        lam = np.exp(rng.uniform(np.log(lam_min), np.log(lam_max), modes))
        self.k = (2 * np.pi / lam)[:, None] * d          # rad/km, (modes, 3)
        self.phase = rng.uniform(0, 2 * np.pi, modes)
        self.omega = rng.normal(0.0, drift, modes)         # rad/s
        amp = (lam / lam_max) ** 0.5                       # a gentle red spectrum
        self.amp = amp / np.sqrt(0.5 * np.sum(amp ** 2)) * 0.6

    def __call__(self, x, y, z, t: float) -> np.ndarray:
        out = None
        for (kx, ky, kz), ph, om, a in zip(self.k, self.phase, self.omega, self.amp):
            arg = (np.float32(kx) * x + np.float32(ky) * y) + (np.float32(kz) * z + np.float32(ph + om * t))
            term = np.sin(arg, dtype=np.float32) * np.float32(a)
            out = term if out is None else out + term
        return np.clip(out, -1.0, 1.0)


@dataclass(frozen=True)
class _Scenario:
    """What does not change with time for one (run, seed): noise fields, fragments."""

    run: str
    shape: _Noise      # breaks up the v02 / v03 regions
    texture: _Noise    # modulates values inside them
    heat: _Noise       # temperature texture
    surface: _Noise    # azimuthal variation of crater rim and waves
    dust: _Noise       # modulates the asteroid-material values
    frag_dirs: np.ndarray   # (N_FRAGMENTS, 3) unit offsets perpendicular to the path


@lru_cache(maxsize=8)
def _scenario(run: str, seed: int) -> _Scenario:
    ss = np.random.SeedSequence([int(seed), RUNS.index(run)])
    rngs = [np.random.default_rng(s) for s in ss.spawn(6)]
    # directions perpendicular to the path (cos45, -sin45, 0) for the fragments (yB31)
    e1 = np.array([SIN45, COS45, 0.0])
    e2 = np.array([0.0, 0.0, 1.0])
    ang = np.linspace(0, 2 * np.pi, N_FRAGMENTS, endpoint=False) + rngs[4].uniform(0, 2 * np.pi)
    mag = rngs[4].uniform(0.5, 1.0, N_FRAGMENTS)
    frag = (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2) * mag[:, None]
    return _Scenario(
        run=run,
        shape=_Noise(rngs[0], modes=8, lam_min=2.5, lam_max=12.0),
        texture=_Noise(rngs[1], modes=8, lam_min=1.5, lam_max=6.0, drift=0.05),
        heat=_Noise(rngs[2], modes=6, lam_min=1.5, lam_max=8.0, drift=0.05),
        surface=_Noise(rngs[3], modes=6, lam_min=3.0, lam_max=12.0, drift=0.01),
        dust=_Noise(rngs[5], modes=8, lam_min=1.5, lam_max=6.0, drift=0.05),
        frag_dirs=frag,
    )


# --------------------------------------------------------------------------- time-dependent state
@dataclass
class _State:
    """Scalars describing one instant; lengths km, times s."""

    run: str
    tid: int
    t: float            # s since id 0
    s: float            # s since impact (negative before)
    a_head: float       # path distance of the (main) body from the impact point
    body: bool          # intact body present
    frag: float         # yB31: path length travelled since fragmentation (0 if none)
    fragments: bool     # yB31: fragments present
    burst_s: float      # yB31: s since the burst (negative before)
    # crater (centre xc, 0, 0)
    xc: float
    crater_r: float
    crater_d: float
    rim_h: float
    # blast depression (yB31) centre xb
    dep_h: float
    dep_r: float
    # surface waves: list of (centre x, front radius, amplitude at 3 km, wavelength)
    waves: tuple
    # shocks: list of (source (x, y), radius, amplitude, width, medium, is sea-floor image)
    shocks: tuple
    # spray (v02 in the air): curtain and dome
    curtain_h: float
    dome: tuple         # (x, y, a_h, a_v) nominal
    # asteroid material cloud (v03), also the hot vapour plume
    cloud: tuple        # (x, y, a_h, a_v) nominal, a_h == 0: none
    cloud_hot: float    # peak excess temperature of the plume, eV
    fireball: tuple     # (x, y, radius, excess eV), radius 0: none
    # calibration results
    f02: float = 0.0    # target fraction of the box with v02 > 0 outside the resting ocean
    f03: float = 0.0
    s02: float = 0.0    # thresholds on the normalised distances
    s03: float = 0.0
    core03: float = 1.0 # inner share (in u) of the v03 region holding bulk values (> 1e-4)
    core02: float = 0.7 # same for the lofted water (values > 0.01)


def _time(tid: int) -> tuple[float, float]:
    """(t since id 0, s since impact) in seconds. The cycle clock runs ~11× slower per id
    during the hypervelocity entry (small adaptive steps), as in the contest runs."""
    tau = tid / LAST_ID
    if tau <= TAU_IMPACT:
        t = tau / TAU_IMPACT * T_IMPACT
    else:
        t = T_IMPACT + (tau - TAU_IMPACT) / (1 - TAU_IMPACT) * S_END
    return t, t - T_IMPACT


def _air_shock_radius(s):
    """Blast radius in air, km: Sedov-like growth (∝ s^0.4) plus sound speed 0.34 km/s."""
    s = max(s, 0.0)
    return 0.34 * s + 2.6 * s ** 0.4


def _state(run: str, tid: int) -> _State:
    t, s = _time(tid)
    a_head = max(A_START - V_ENTRY * t, 0.0)
    yB = run == "yB31"
    burst_s = t - T_BURST if yB else -1.0
    body = a_head > 0 and not (yB and a_head <= A_FRAG)
    fragments = yB and A_BURST < a_head <= A_FRAG
    frag = (A_FRAG - a_head) if fragments else 0.0
    sp = max(s, 0.0)
    grow = 1.0 - np.exp(-sp / 5.0)
    collapse = 1.0 if sp < 30 else float(np.exp(-((sp - 30.0) / 25.0) ** 2))
    if not yB:
        crater_r, crater_d, rim = 4.0 * grow * (0.6 + 0.4 * collapse), 3.6 * grow * collapse, 0.45 * grow
        dep_h, dep_r = 0.0, 1.0
        waves = ((X_IMPACT, 4.0 + 0.2 * sp, 0.35 * grow, 6.0),) if s > 0 else ()
        xc = X_IMPACT + 0.4
        shocks = []
        if s > 0:
            ra, rw = _air_shock_radius(s), 1.5 * s
            shocks.append(((X_IMPACT, 0.0), ra, 40.0, 0.6 + 0.05 * ra, "air", False))
            shocks.append(((X_IMPACT, 0.0), rw, 3.0e9, 0.5 + 0.03 * rw, "water", False))
            shocks.append(((X_IMPACT, -10.0), rw, 1.5e9, 0.5 + 0.03 * rw, "water", True))
        curtain_h = max(0.0, 0.45 * sp - 0.5 * 0.0098 * sp ** 2) if sp < 46 else 10.3 * np.exp(-(sp - 46) / 60)
        dome = (xc + 0.5, 0.0, 0.6 + 0.14 * sp, 0.5 + 0.1 * sp)
        cloud = (xc + 1.0, 0.3 + 0.09 * sp, 0.6 + 0.09 * sp, 0.6 + 0.085 * sp) if s > 0 else (0, 0, 0, 0)
        cloud_hot = 1.0 * (1 + sp / 8.0) ** -0.7 if s > 0 else 0.0
        fireball = (0.0, 0.0, 0.0, 0.0)
    else:
        xb = X_IMPACT - A_BURST * COS45
        bs = max(burst_s, 0.0)
        s_hit = 2.3    # when the blast reaches the sea surface below the burst
        dep = _smoothstep(s_hit, s_hit + 3, bs) * np.exp(-max(bs - s_hit - 3, 0) / 15.0)
        crater_r, crater_d, rim = 1.3 * grow * (0.6 + 0.4 * collapse), 0.8 * grow * collapse, 0.15 * grow
        dep_h, dep_r = 0.3 * dep, 6.0
        xc = X_IMPACT + 0.4
        waves = []
        if bs > s_hit:
            waves.append((xb, 6.0 + 0.2 * (bs - s_hit), 0.25 * _smoothstep(s_hit, s_hit + 5, bs), 8.0))
        if s > 0:
            waves.append((X_IMPACT, 1.3 + 0.2 * sp, 0.1 * grow, 4.0))
        waves = tuple(waves)
        shocks = []
        if burst_s > 0:
            ra = _air_shock_radius(bs)
            shocks.append(((xb, H_BURST), ra, 60.0, 0.6 + 0.05 * ra, "air", False))
        if bs > s_hit:
            rw = 1.5 * (bs - s_hit)
            shocks.append(((xb, 0.0), rw, 6.0e8, 0.5 + 0.03 * rw, "water", False))
            shocks.append(((xb, -10.0), rw, 3.0e8, 0.5 + 0.03 * rw, "water", True))
        if s > 0:
            rw = 1.5 * s
            shocks.append(((X_IMPACT, 0.0), rw, 5.0e8, 0.5 + 0.03 * rw, "water", False))
        sh = max(bs - s_hit, 0.0)
        curtain_h = max(0.0, 0.2 * sp - 0.5 * 0.0098 * sp ** 2) if sp < 20 else 2.0 * np.exp(-(sp - 20) / 30)
        dome = (xb + 1.0, 0.0, 1.0 + 0.16 * sh, 0.3 + 0.06 * sh)
        rise = H_BURST + 0.05 * bs
        cloud = (xb + 0.5 * np.sqrt(bs), rise, 0.8 + 0.12 * bs, 0.6 + 0.08 * bs) if burst_s > 0 else (0, 0, 0, 0)
        cloud_hot = 0.4 * (1 + bs / 8.0) ** -0.7 if burst_s > 0 else 0.0
        fb_r = 0.6 + 2.5 * (1 - np.exp(-bs / 1.5)) + 0.03 * bs
        fireball = (xb, rise, fb_r, 1.2 * (1 + bs / 6.0) ** -0.8) if burst_s > 0 else (0.0, 0.0, 0.0, 0.0)
    return _State(run=run, tid=tid, t=t, s=s, a_head=a_head, body=body, frag=frag,
                  fragments=fragments, burst_s=burst_s, xc=xc, crater_r=crater_r,
                  crater_d=crater_d, rim_h=rim, dep_h=dep_h, dep_r=dep_r, waves=tuple(waves),
                  shocks=tuple(shocks), curtain_h=float(curtain_h), dome=dome, cloud=cloud,
                  cloud_hot=cloud_hot, fireball=fireball)


# --------------------------------------------------------------------------- geometry on arrays
class _Coords:
    """Broadcastable km coordinates of a block of points: x (1,1,nx), y (1,ny,1), z (nz,1,1)."""

    def __init__(self, x, y, z, cell):
        self.x = np.asarray(x, np.float32)[None, None, :]
        self.y = np.asarray(y, np.float32)[None, :, None]
        self.z = np.asarray(z, np.float32)[:, None, None]
        self.cell = cell    # (dx, dy, dz) km, for interface smoothing
        self.shape = (self.z.shape[0], self.y.shape[1], self.x.shape[2])

    def hdist(self, xc, zc=0.0):
        """Horizontal distance from (xc, zc): shape (nz, 1, nx)."""
        return np.sqrt((self.x - np.float32(xc)) ** 2 + (self.z - np.float32(zc)) ** 2)

    def dist(self, px, py, pz=0.0):
        return np.sqrt(self.hdist(px, pz) ** 2 + (self.y - np.float32(py)) ** 2)


def _surface(c: _Coords, st: _State, sc: _Scenario):
    """Height of the water top (km), shape (nz, 1, nx): waves, rim, crater cavity floor."""
    var = 1.0 + 0.25 * sc.surface(c.x, np.float32(0.0), c.z, st.t)
    rho = c.hdist(st.xc)
    h = np.zeros_like(rho)
    for xw, front, amp, lam in st.waves:
        r = c.hdist(xw)
        behind = front - r
        env = _smoothstep(0.0, 0.5 * lam, behind) * np.exp(-np.maximum(behind, 0) / (2.5 * lam))
        h += amp * np.sqrt(3.0 / np.maximum(r, 3.0)) * np.sin(2 * np.pi * behind / lam) * env * var
    if st.dep_h > 0:
        xb = X_IMPACT - A_BURST * COS45
        h -= st.dep_h * np.exp(-(c.hdist(xb) / st.dep_r) ** 2)
    if st.crater_r > 0:
        R = st.crater_r * var ** 0.3
        h += st.rim_h * np.exp(-((rho - 1.1 * R) / (0.35 * R + 0.3)) ** 2) * var
        q = np.clip(1.0 - (rho / R) ** 2, 0.0, None)
        cav = -st.crater_d * q
        h = np.where(q > 0, np.minimum(h, cav), h)
    return h.astype(np.float32)


def _ocean(c: _Coords, h):
    """Water volume fraction of the ocean body (0..1) given the water top ``h``."""
    floor = np.float32(BOUNDS_CM[2] * 1e-5)
    return _below(h, c.y, c.cell[1]).astype(np.float32) * (c.y >= floor)


def _spray_distance(c: _Coords, st: _State, sc: _Scenario, noise):
    """Normalised distance defining the lofted-water region (curtain ∪ dome); (d, is_curtain)."""
    rho = c.hdist(st.xc)
    tan_t, cos_t = np.tan(np.radians(35.0)), np.cos(np.radians(35.0))
    big = np.float32(1e6)
    if st.curtain_h > 0:
        yy = np.maximum(c.y, 0.0)
        off = (rho - st.crater_r - 0.2 - yy * tan_t) * cos_t
        over = np.maximum(c.y - st.curtain_h, 0.0)
        d_cur = np.sqrt(off * off + over * over) / np.float32(0.6 + 0.02 * max(st.s, 0))
    else:
        d_cur = big
    xd, yd, ah, av = st.dome
    if st.s > 0 or st.burst_s > 0:
        d_dome = np.sqrt((c.hdist(xd) / ah) ** 2 + ((c.y - yd) / av) ** 2)
    else:
        d_dome = big
    d = np.minimum(d_cur, d_dome) * (1.0 + 0.3 * noise)
    return d.astype(np.float32), (d_cur < d_dome)


def _path_frame(c: _Coords, px: float, py: float, u, pz: float = 0.0):
    """Along-path coordinate ``a`` (km, increasing back up the path) and squared distance
    from the line through (px, py, pz) with direction ``-u`` (u = direction of travel)."""
    w = -np.asarray(u, float)
    dx, dy, dz = c.x - np.float32(px), c.y - np.float32(py), c.z - np.float32(pz)
    a = np.float32(w[0]) * dx + np.float32(w[1]) * dy + np.float32(w[2]) * dz
    r2 = dx * dx + dy * dy + dz * dz
    return a, np.maximum(r2 - a * a, 0.0)


U_PATH = np.array([COS45, -SIN45, 0.0])


def _trail(c: _Coords, st: _State):
    """Entry trail of the main body: (normalised distance, age s, perpendicular distance km)."""
    a, p2 = _path_frame(c, X_IMPACT, 0.0, U_PATH)
    # the trail ends at the body (yA31, and yB31 before it breaks up) or at the break-up point
    a_lo = max(st.a_head, A_FRAG) if st.run == "yB31" else st.a_head
    age = np.maximum(st.t - (A_START - a) / V_ENTRY, 0.0)
    r = 0.35 + 0.3 * np.sqrt(age)
    perp = np.sqrt(p2)
    # beyond the lower end use the distance to the end point (a rounded cap)
    da = np.maximum(a_lo - a, 0.0) + np.maximum(a - A_START, 0.0)
    d = np.sqrt(p2 + da * da) / r
    return d.astype(np.float32), age, perp


def _fragments(c: _Coords, st: _State, sc: _Scenario):
    """yB31 fragments: list of (normalised trail distance, distance to head km, head point)."""
    out = []
    if not st.fragments:
        return out
    p_frag = np.array([X_IMPACT - A_FRAG * COS45, A_FRAG * SIN45, 0.0])
    for off in sc.frag_dirs:
        u = U_PATH + 0.06 * off
        u = u / np.linalg.norm(u)
        head = p_frag + u * st.frag
        # head at a = 0, trail from 0 to st.frag back up the path
        a, p2 = _path_frame(c, head[0], head[1], u, pz=head[2])
        da = np.maximum(-a, 0.0) + np.maximum(a - st.frag, 0.0)
        age = np.maximum(a, 0.0) / V_ENTRY
        d = np.sqrt(p2 + da * da) / (0.25 + 0.3 * np.sqrt(age))
        dh = np.sqrt(p2 + a * a)
        out.append((d.astype(np.float32), dh, head))
    return out


def _material_distance(c: _Coords, st: _State, sc: _Scenario, noise):
    """Normalised distance defining the asteroid-material region, plus its parts."""
    d_trail, age, perp = _trail(c, st)
    # after the impact / burst the trail disperses and the plume cloud takes over
    since = max(st.s if st.run == "yA31" else st.burst_s, 0.0)
    parts = {"trail": d_trail * np.float32(1.0 + since / 12.0)}
    frags = _fragments(c, st, sc)
    for i, (d, _, _) in enumerate(frags):
        parts[f"frag{i}"] = d
    cx, cy, ah, av = st.cloud
    if ah > 0:
        parts["cloud"] = np.sqrt((c.hdist(cx) / ah) ** 2 + ((c.y - cy) / av) ** 2)
    d = None
    for v in parts.values():
        d = v if d is None else np.minimum(d, v)
    d = np.broadcast_to(d, c.shape) * (1.0 + 0.3 * noise)
    return d.astype(np.float32), parts, (age, perp), frags


def _profile(u, *, core, top, knee, low, p=1.0, tail=1.0, log_core=False):
    """Values inside a region from its normalised distance ``u`` in [0, 1).

    The inner ``core`` share of ``u`` holds bulk values from ``top`` down to ``knee``
    (linearly in ``(1 - u/core)**p``, or log-linearly when ``log_core``);
    the outer shell falls from ``knee`` to ``low`` (dilute spray and dust, like the
    long tails of LANL's histograms), log-linearly in ``((u - core)/(1 - core))**tail``
    (``tail < 1`` piles values up near ``low``); ``u >= 1`` gives 0.
    """
    u = np.asarray(u, np.float32)
    u1 = np.float32(core)
    w = np.clip(1.0 - u / u1, 0.0, 1.0) ** np.asarray(p, np.float32)
    if log_core:
        inner = knee * np.exp(np.float32(np.log(top / knee)) * w)
    else:
        inner = knee + (top - knee) * w
    frac = np.clip((u - u1) / (1.0 - u1), 0.0, 1.0) ** np.float32(tail)
    outer = knee * np.exp(np.float32(np.log(low / knee)) * frac)
    v = np.where(u < u1, inner, outer)
    return np.where(u < 1.0, v, 0.0).astype(np.float32)


# --------------------------------------------------------------------------- calibration
@lru_cache(maxsize=2)
def _cal_coords() -> _Coords:
    """A fixed cell-centred CAL_N³ grid over the box (km), independent of the output grid."""
    b = np.array(BOUNDS_CM) * 1e-5
    ax = [b[2 * i] + (np.arange(CAL_N) + 0.5) * (b[2 * i + 1] - b[2 * i]) / CAL_N for i in range(3)]
    cell = tuple((b[2 * i + 1] - b[2 * i]) / CAL_N for i in range(3))
    return _Coords(ax[0], ax[1], ax[2], cell)


def _calibrate(st: _State, sc: _Scenario) -> None:
    """Choose the thresholds ``s02``/``s03`` so the regions fill the LANL fractions.

    On the calibration grid, the ocean's change from rest (crater, rim, waves)
    is counted against the v02 target; the lofted-water region then takes the
    remaining points above the sea level in order of increasing normalised
    distance. Same for v03 over all points. Region shapes do not depend on the
    output resolution, only their sampling does.
    """
    f02, f03 = lanl_target_fractions(st.tid)
    # LANL counted points of a 300³ node grid: a region inside the box holding a fraction f of
    # those points fills f·(300/299)³ of the box volume (the calibration grid measures volume).
    to_volume = (300 / 299) ** 3
    f03 *= to_volume
    extra = max(f02 - LANL_FRACTIONS[0][0], 0.0) * to_volume
    extra *= YB_WATER_SCALE if st.run == "yB31" else 1.0
    st.f02, st.f03 = extra, f03
    c = _cal_coords()
    n = c.shape[0] * c.shape[1] * c.shape[2]
    t_noise = sc.shape(c.x, c.y, c.z, st.t)
    h = _surface(c, st, sc)
    ocean_now = _ocean(c, h) > 0
    ocean_rest = _ocean(c, np.zeros_like(h)) > 0
    want = extra * n - (int(ocean_now.sum()) - int(ocean_rest.sum()))
    if want >= 1 and (st.s > 0 or st.burst_s > 0):
        d, _ = _spray_distance(c, st, sc, t_noise)
        cand = np.sort(d[(~ocean_now) & (np.broadcast_to(c.y, d.shape) > 0)])
        st.s02 = _rank_value(cand, want)
    want3 = f03 * n
    if want3 >= 1:
        d, _, _, _ = _material_distance(c, st, sc, -t_noise)
        st.s03 = _rank_value(np.sort(d.ravel()), want3)
    # The bulk share (values > ~1e-4) of the material region shrinks as it dilutes (LANL:
    # ~100% before the impact, 94% at 08948, 68% at 16118, 35% at 24095, 8% at 32088, 2% at
    # 44009); for a blob the share of u < core is about core³. The lofted water keeps
    # about 70% of its points above 0.01 throughout (LANL 16118–44009: 71–74%).
    st.core03 = float(np.interp(st.tid, [0, 4566, 8948, 16118, 24095, 32088, 44009, LAST_ID],
                                [0.995, 0.995, 0.98, 0.88, 0.70, 0.43, 0.27, 0.25]))
    st.core02 = float(np.interp(st.tid, [8948, 16118, 24095, 32088, 44009],
                                [0.66, 0.70, 0.74, 0.80, 0.86]))


def _rank_value(sorted_vals: np.ndarray, k: float) -> float:
    """Threshold admitting ~k of the sorted values (linear between neighbours)."""
    if sorted_vals.size == 0:
        return 0.0
    k = min(k, sorted_vals.size)
    i = int(np.floor(k)) - 1
    lo = sorted_vals[max(i, 0)]
    hi = sorted_vals[min(i + 1, sorted_vals.size - 1)]
    return float(lo + (hi - lo) * (k - np.floor(k)) + 1e-6)


# --------------------------------------------------------------------------- fields of a block
def _block(c: _Coords, st: _State, sc: _Scenario, want: set[str]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    shape = c.shape
    n_shape = sc.shape(c.x, c.y, c.z, st.t)
    h = _surface(c, st, sc)
    ocean = np.broadcast_to(_ocean(c, h), shape)

    # -- water (v02): ocean body + lofted spray in the air
    spray = np.zeros(shape, np.float32)
    is_cur = None
    if st.s02 > 0:
        d02, is_cur = _spray_distance(c, st, sc, n_shape)
        u = d02 / np.float32(st.s02)
        # clumpy spray: dense sheets (values near 1) beside dilute mist, set by a smooth field
        clump = 0.5 + 0.5 * sc.texture(c.x, c.y, c.z, st.t)
        top = np.where(is_cur, 1.0, 0.97).astype(np.float32)
        spray = _profile(u, core=st.core02, top=1.0, knee=0.01, low=V_FLOOR,
                         p=0.05 + 0.7 * clump ** 3, log_core=True) * top
        spray = np.where((c.y > 0) & (spray > 0), np.maximum(spray, np.float32(V_FLOOR)), 0.0)
    v02 = np.maximum(ocean * np.float32(OCEAN_V02), spray).astype(np.float32)

    # -- asteroid material (v03): trail, fragments, cloud; the body itself
    v03 = np.zeros(shape, np.float32)
    trail_info = None
    frags = []
    if st.s03 > 0:
        d03, parts, trail_info, frags = _material_distance(c, st, sc, -n_shape)
        u = d03 / np.float32(st.s03)
        tex = 0.75 + 0.25 * sc.dust(c.x, c.y, c.z, st.t)
        # ablated material in the trail is dilute (fresh near the head, thinning with age)
        trail_top = 0.03 + 0.35 * np.exp(-trail_info[0] / 2.0)
        others = [v for k, v in parts.items() if k != "trail"]
        top = trail_top
        if others:
            nearest_other = others[0] if len(others) == 1 else np.minimum.reduce(others)
            top = np.where(parts["trail"] <= nearest_other, trail_top, 0.9)
        v03 = _profile(u, core=st.core03, top=1.0, knee=1.4e-4, low=V_FLOOR, p=1.5,
                       tail=0.3) * tex * top
        v03 = np.where(v03 > 0, np.maximum(v03, np.float32(V_FLOOR)), np.float32(0.0))
    cell = float(max(c.cell))
    heads = []
    if st.body:
        hx, hy = X_IMPACT - st.a_head * COS45, st.a_head * SIN45
        heads.append((hx, hy, 0.0, R_BODY))
    for _, _, head in frags:
        heads.append((head[0], head[1], head[2], 0.6 * R_BODY))
    for hx, hy, hz, rb in heads:
        r = c.dist(hx, hy, hz)
        # the body (radius rb) as a volume fraction smoothed over at least one cell, so it
        # shows as a blob of a few points even where the cell is larger than the body
        blob = 0.97 * np.clip(0.5 + (rb - r) / max(cell, rb), 0.0, 1.0)
        v03 = np.maximum(v03, blob.astype(np.float32))
    v03 = np.minimum(v03, np.float32(1.016))
    water = np.minimum(v02, 1.0)
    if "v02" in want:
        out["v02"] = v02
    if "v03" in want:
        out["v03"] = v03.astype(np.float32)

    need_t = bool(want & {"tev", "rho", "snd", "grd", "mat"})
    need_p = bool(want & {"prs", "rho", "xdt", "ydt", "zdt", "grd"})

    # -- temperature (eV)
    if need_t:
        y = c.y
        t_amb = np.where(y > 0, np.maximum(T_SEA - LAPSE * y, T_TROPO), T_SEA).astype(np.float32)
        hot_max = np.zeros(shape, np.float32)   # excess over ambient: the hottest source wins
        tex = 0.75 + 0.25 * sc.heat(c.x, c.y, c.z, st.t)
        if trail_info is None and (st.body or st.fragments or st.s > 0):
            _, age, perp = _trail(c, st)
            trail_info = (age, perp)
        if trail_info is not None and st.t > 0:
            age, perp = trail_info
            a, _ = _path_frame(c, X_IMPACT, 0.0, U_PATH)
            lo = st.a_head if st.run == "yA31" or st.a_head > A_FRAG else A_FRAG
            behind = _smoothstep(lo - 0.5, lo + 0.2, a) * (a <= A_START)
            r = 0.2 + 0.25 * np.sqrt(age)
            hot = (0.8 * np.exp(-age / 0.5) + 0.06 * np.exp(-age / 40.0)) * np.exp(-(perp / r) ** 2) * behind
            hot_max = np.maximum(hot_max, hot * tex)
        for hx, hy, hz, rb in heads:   # shock layer around the body
            r = c.dist(hx, hy, hz)
            hot_max = np.maximum(hot_max, 0.9 * np.exp(-(r / 0.4) ** 2))
        for d, dh, _ in frags:
            hot_max = np.maximum(hot_max, 0.5 * np.exp(-(d * 0.8) ** 2) * np.exp(-dh / 3.0))
        if st.cloud_hot > 0:
            cx, cy, ah, av = st.cloud
            dc = np.sqrt((c.hdist(cx) / ah) ** 2 + ((c.y - cy) / av) ** 2) / np.float32(max(st.s03, 0.5))
            hot_max = np.maximum(hot_max, st.cloud_hot * np.exp(-2.0 * dc * dc) * tex)
        if st.crater_d > 0 and st.run == "yA31":
            # hot vapour fills the cavity, hottest at its floor
            inside = (c.hdist(st.xc) < st.crater_r) & (c.y > h) & (c.y < 0)
            depth = np.clip(-c.y / max(st.crater_d, 0.1), 0.0, 1.0)
            hot_max = np.where(inside, np.maximum(hot_max, st.cloud_hot * (0.4 + 0.5 * depth) * tex), hot_max)
        fx, fy, fr, fhot = st.fireball
        if fr > 0:
            r = c.dist(fx, fy)
            hot_max = np.maximum(hot_max, fhot * np.exp(-(r / fr) ** 2 * 1.5) * tex)
        tev = (t_amb + hot_max).astype(np.float32)
        if "tev" in want:
            out["tev"] = tev

    # -- pressure (µbar): hydrostatic about the local water top, shocks, cavity overpressure
    if need_p:
        y = c.y
        p_air = (P0 * np.exp(-y / H_SCALE)).astype(np.float32)
        p_water = (P0 + DPDY_WATER * np.maximum(h - y, 0.0)).astype(np.float32)
        wfrac = ocean
        prs = (wfrac * p_water + (1 - wfrac) * p_air).astype(np.float32)
        over = np.zeros(shape, np.float32)
        for (sx, sy), R, amp, wdt, medium, image in st.shocks:
            r = c.dist(sx, sy)
            f = _blast_profile((r - np.float32(R)) / np.float32(wdt))
            if medium == "air":
                a = amp * (1.0 / max(R, 0.5)) ** 1.6
                over += ((1 - wfrac) * p_air * a * f).astype(np.float32)
            else:   # (the image source's shell only ever reaches the box above the floor)
                a = amp * (1.0 / max(R, 0.5)) ** 1.2
                over += (wfrac * a * f).astype(np.float32)
        if st.crater_d > 0:
            # the water below the cavity floor stays compressed while the cavity grows
            r = c.dist(st.xc, -st.crater_d - 0.8)
            over += (wfrac * (1.8e9 if st.run == "yA31" else 2e8) * np.exp(-max(st.s, 0) / 30.0)
                     * np.exp(-(r / 2.0) ** 2)).astype(np.float32)
        prs = np.maximum(prs + over, 0.05 * prs).astype(np.float32)
        if "prs" in want:
            out["prs"] = prs

    if want & {"xdt", "ydt", "zdt"}:
        vel = [np.zeros(shape, np.float32) for _ in range(3)]
        rho_c = np.where(ocean > 0.5, RHO_WATER * C_WATER, RHO_AIR0 * np.exp(-c.y / H_SCALE) * C_AIR)
        for (sx, sy), R, amp, wdt, medium, image in st.shocks:
            dx, dy, dz = c.x - np.float32(sx), c.y - np.float32(sy), c.z
            r = np.sqrt(dx * dx + dy * dy + dz * dz) + np.float32(1e-3)
            f = _blast_profile((r - np.float32(R)) / np.float32(wdt))
            pa = (1 - ocean) * p_air * amp * (1.0 / max(R, 0.5)) ** 1.6 if medium == "air" else \
                ocean * amp * (1.0 / max(R, 0.5)) ** 1.2
            up = np.clip(pa * f / rho_c, -3e5, 3e5)
            for k, comp in enumerate((dx, dy, dz)):
                vel[k] += (up * comp / r).astype(np.float32)
        if st.s02 > 0:   # spray thrown outwards and up
            dx, dz = c.x - np.float32(st.xc), c.z
            rr = np.sqrt(dx * dx + dz * dz) + np.float32(1e-3)
            w = spray * 3e4
            vel[0] += w * dx / rr
            vel[2] += w * dz / rr
            vel[1] += w * 0.8
        if st.cloud_hot > 0:
            vel[1] += (v03 > 1e-6) * np.float32(1.5e4 * np.exp(-max(st.s, 0) / 60.0))
        if heads:   # the body / fragments and the air they drag along move at V_ENTRY
            m = np.maximum.reduce([np.exp(-(c.dist(hx, hy, hz) / max(0.3, cell)) ** 2)
                                   for hx, hy, hz, _ in heads])
            vel[0] += (m * V_ENTRY * 1e5 * COS45).astype(np.float32)
            vel[1] -= (m * V_ENTRY * 1e5 * SIN45).astype(np.float32)
        for k, name in enumerate(("xdt", "ydt", "zdt")):
            if name in want:
                out[name] = np.broadcast_to(vel[k], shape).astype(np.float32)

    if want & {"rho", "snd", "mat", "grd"}:
        rock = np.minimum(v03, 1.0)
        air = np.clip(1.0 - water - rock, 0.0, 1.0)
        if "rho" in want:
            rho_air = RHO_AIR0 * (prs / P0) * (T_SEA / tev)
            rho_w = RHO_WATER * (1.0 + (prs - P0) / K_WATER)
            out["rho"] = (water * rho_w + rock * RHO_ROCK + air * rho_air).astype(np.float32)
        if "snd" in want:
            snd = water * C_WATER + rock * C_ROCK + air * C_AIR * np.sqrt(tev / T_SEA)
            out["snd"] = (snd / np.maximum(water + rock + air, 1e-6)).astype(np.float32)
        if "mat" in want:
            mat = np.where(rock > np.maximum(water, air), 3.0, np.where(water > air, 2.0, 1.0))
            out["mat"] = mat.astype(np.float32)
        if "grd" in want:
            # AMR level (illustrative): finer near interfaces, shocks, material and heat
            feat = np.zeros(shape, np.float32)
            feat = np.maximum(feat, ((water > 0.01) & (water < 0.99)).astype(np.float32))
            feat = np.maximum(feat, 0.7 * (v03 > 1e-4))
            feat = np.maximum(feat, np.clip((tev - 0.03) / 0.1, 0, 1) * 0.8)
            p_base = np.where(ocean > 0.5, P0 + DPDY_WATER * np.maximum(-c.y, 0), P0 * np.exp(-c.y / H_SCALE))
            feat = np.maximum(feat, 0.6 * np.clip(np.abs(prs / p_base - 1.0) * 4, 0, 1))
            out["grd"] = np.floor(1.0 + 4.0 * feat).astype(np.float32)
    return out


# --------------------------------------------------------------------------- public API
def generate(run: str = "yA31", timestep_id: int = 0, *, resolution: int = 128, seed: int = 0,
             fields: str | Sequence[str] = DEFAULT_FIELDS, block_points: int = 1 << 21) -> Timestep:
    """One synthetic timestep in the contest's layout.

    Parameters
    ----------
    run : {"yA31", "yB31"}
        Direct impact (``yA31``) or airburst at 5 km (``yB31``).
    timestep_id : int
        Contest-like cycle id in ``0..49978``; the impact happens at id ≈ 8496
        (1.55 s after id 0), the last id is 90 s after the impact.
    resolution : int
        Points per axis N (2..1024); the grid is N×N×N over :data:`BOUNDS_CM`.
    seed : int
        Seed of the band-limited noise; same seed, same bytes.
    fields : "all", comma-separated str or sequence of str
        Which of :data:`ALL_FIELDS` to produce (default v02, v03, tev, prs).
    block_points : int
        Points evaluated per block of z-planes (bounds the temporary memory).

    Returns
    -------
    Timestep
        float32 fields of shape (N, N, N) indexed ``[z, y, x]``, with ``run`` and
        ``timestep`` set and :data:`UNITS` as units. The fields are in the order asked.
    """
    run = _check_run(run)
    tid = _check_id(timestep_id)
    grid = contest_grid(resolution)
    names = parse_fields(fields)
    try:
        seed = int(seed)
    except (TypeError, ValueError):
        raise ValueError(f"seed must be an integer, got {seed!r}") from None
    if seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    sc = _scenario(run, seed)
    st = _state(run, tid)
    _calibrate(st, sc)

    nx, ny, nz = grid.dims
    axes = [np.asarray(grid.origin[i] + np.arange(grid.dims[i]) * grid.spacing[i]) * 1e-5
            for i in range(3)]
    cell = tuple(s * 1e-5 for s in grid.spacing)
    data = {n: np.empty(grid.shape, np.float32) for n in names}
    planes = max(1, int(block_points) // (nx * ny))
    want = set(names)
    for z0 in range(0, nz, planes):
        z1 = min(nz, z0 + planes)
        c = _Coords(axes[0], axes[1], axes[2][z0:z1], cell)
        block = _block(c, st, sc, want)
        for n in names:
            data[n][z0:z1] = block[n]
    vols = {n: Volume(data[n], grid, name=n, units=UNITS[n]) for n in names}
    return Timestep(vols, timestep=tid, run=run, source=f"synthetic:{run}:seed={seed}",
                    time=_time(tid)[0])


def write_run(out_dir: str | os.PathLike, *, run: str = "yA31", resolution: int = 128,
              timesteps: int | Iterable[int] = 8, seed: int = 0,
              fields: str | Sequence[str] = DEFAULT_FIELDS, progress: bool = True,
              compress: bool = True) -> list[Path]:
    """Write a synthetic run as ``out_dir/pv_insitu_{N}x{N}x{N}_{id:05d}.vti`` files.

    Parameters
    ----------
    out_dir : path-like
        Directory for the files (created). Each file is written to a temporary
        name and renamed when complete.
    run, resolution, seed, fields
        As for :func:`generate`.
    timesteps : int or iterable of int
        A count (ids from :func:`timestep_ids`) or explicit ids.
    progress : bool
        Show a tqdm progress bar on stderr.
    compress : bool
        zlib-compress the arrays (as the contest files are).

    Returns
    -------
    list of Path
        The files written, in id order.
    """
    from .io.vti import write_vti

    run = _check_run(run)
    n = _check_resolution(resolution)
    names = parse_fields(fields)
    if isinstance(timesteps, bool):
        raise ValueError(f"timesteps: expected a count >= 1 or a list of ids, got {timesteps!r}")
    if isinstance(timesteps, (int, np.integer)):
        ids = timestep_ids(int(timesteps))
    else:
        ids = sorted({_check_id(i) for i in timesteps})
        if not ids:
            raise ValueError("timesteps: expected a count >= 1 or at least one id, got none")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    it = ids
    if progress:
        from tqdm import tqdm
        it = tqdm(ids, desc=f"synth {run} {n}³", unit="step")
    for tid in it:
        ts = generate(run, tid, resolution=n, seed=seed, fields=names)
        path = out / file_name(n, tid)
        write_vti(ts, path, compress=compress)
        paths.append(path)
    return paths


def calibration_table(*, run: str = "yA31", resolution: int = 128, seed: int = 0,
                      ids: Iterable[int] | None = None) -> list[dict]:
    """Measure the generator against LANL's yA31 histogram figures.

    Parameters
    ----------
    run : str
        One of :data:`RUNS`.
    resolution : int
        Points per axis of the generated grids.
    seed : int
        Generator seed.
    ids : iterable of int, optional
        Timestep ids; default those of :data:`LANL_FRACTIONS`.

    Returns
    -------
    list of dict
        One per id: ``id``, the measured fractions of points ``v02 > 0`` / ``v03 > 0``
        (``f02``, ``f03``), LANL's (``lanl02``, ``lanl03``; NaN for other ids), the share of
        ``v03 > 0`` points below 1e-4 (``v03_dilute``) and the share of lofted water
        (0 < v02 < 0.99) below 0.01 (``v02_dilute``).
    """
    rows = []
    for tid in (sorted(LANL_FRACTIONS) if ids is None else ids):
        ts = generate(run, tid, resolution=resolution, seed=seed, fields=("v02", "v03"))
        v02, v03 = ts["v02"].data, ts["v03"].data
        pos03 = v03[v03 > 0]
        air02 = v02[(v02 > 0) & (v02 < 0.99)]
        lanl = LANL_FRACTIONS.get(int(tid), (float("nan"), float("nan")))
        rows.append({"id": int(tid), "f02": float((v02 > 0).mean()), "lanl02": lanl[0],
                     "f03": float((v03 > 0).mean()), "lanl03": lanl[1],
                     "v03_dilute": float((pos03 < 1e-4).mean()) if pos03.size else float("nan"),
                     "v02_dilute": float((air02 < 0.01).mean()) if air02.size else float("nan")})
    return rows


def calibration_markdown(rows: list[dict]) -> str:
    """The rows of :func:`calibration_table` as a Markdown table (percent).

    Parameters
    ----------
    rows : list of dict
        :func:`calibration_table`'s result.

    Returns
    -------
    str
        Header, separator and one line per row; NaN shown as ``–``.
    """
    out = ["| id | v02 > 0 synth | v02 > 0 LANL | v03 > 0 synth | v03 > 0 LANL | "
           "v03 > 0 below 1e-4 | lofted v02 below 0.01 |", "|---|---|---|---|---|---|---|"]
    pct = lambda v, d: "–" if v != v else f"{100 * v:.{d}f}%"  # noqa: E731
    for r in rows:
        out.append(f"| {r['id']:05d} | {pct(r['f02'], 2)} | {pct(r['lanl02'], 2)} | "
                   f"{pct(r['f03'], 3)} | {pct(r['lanl03'], 3)} | {pct(r['v03_dilute'], 0)} | "
                   f"{pct(r['v02_dilute'], 0)} |")
    return "\n".join(out)
