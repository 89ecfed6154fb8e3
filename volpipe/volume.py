"""The data model: a regular grid, a scalar field on it (:class:`Volume`) and a
set of fields of one simulation output step (:class:`Timestep`).

Conventions (see docs/architecture.md): arrays are indexed ``[z, y, x]`` with x fastest;
``dims``, ``origin`` and ``spacing`` are given in ``(x, y, z)`` order in world
units. Non-finite values are counted and reported, never silently used.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .errors import VolumeError

__all__ = ["Grid", "FieldStats", "Volume", "Timestep", "VolumeError"]


@dataclass(frozen=True)
class Grid:
    """A regular (uniform, axis-aligned) grid of points.

    Parameters
    ----------
    dims : tuple of int, (nx, ny, nz)
        Number of points per axis, each >= 1.
    origin : tuple of float, (x, y, z)
        World position of point ``[0, 0, 0]``.
    spacing : tuple of float, (dx, dy, dz)
        Distance between neighbouring points per axis, each > 0 and finite.

    Raises
    ------
    VolumeError
        For dims < 1, a non-finite origin, or a spacing that is not finite and > 0.

    Examples
    --------
    >>> g = Grid((4, 3, 2), origin=(0.0, 0.0, 0.0), spacing=(0.5, 1.0, 2.0))
    >>> g.shape, g.bounds, g.min_spacing
    ((2, 3, 4), (0.0, 1.5, 0.0, 2.0, 0.0, 2.0), 0.5)
    """

    dims: tuple[int, int, int]
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        dims = tuple(int(d) for d in self.dims)
        origin = tuple(float(o) for o in self.origin)
        spacing = tuple(float(s) for s in self.spacing)
        if len(dims) != 3 or any(d < 1 for d in dims):
            raise VolumeError(f"grid dims must be three integers >= 1 (x, y, z), got {self.dims!r}")
        if len(origin) != 3 or not all(np.isfinite(origin)):
            raise VolumeError(f"grid origin must be three finite numbers (x, y, z), got {self.origin!r}")
        if len(spacing) != 3 or not all(np.isfinite(spacing)) or any(s <= 0 for s in spacing):
            raise VolumeError(f"grid spacing must be three finite numbers > 0 (x, y, z), got {self.spacing!r}")
        object.__setattr__(self, "dims", dims)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "spacing", spacing)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Array shape ``(nz, ny, nx)`` of a field on this grid."""
        nx, ny, nz = self.dims
        return (nz, ny, nx)

    @property
    def bounds(self) -> tuple[float, float, float, float, float, float]:
        """``(xmin, xmax, ymin, ymax, zmin, zmax)`` in world units (point positions)."""
        lo = np.asarray(self.origin)
        hi = lo + (np.asarray(self.dims) - 1) * np.asarray(self.spacing)
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2]))

    @property
    def extent(self) -> tuple[float, float, float]:
        """Edge lengths ``(Lx, Ly, Lz)`` of the bounding box in world units."""
        b = self.bounds
        return (b[1] - b[0], b[3] - b[2], b[5] - b[4])

    @property
    def center(self) -> tuple[float, float, float]:
        """Centre of the bounding box ``(x, y, z)``."""
        b = self.bounds
        return ((b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2)

    @property
    def min_spacing(self) -> float:
        """The smallest spacing: the unit of step sizes and default opacity unit."""
        return float(min(self.spacing))

    @property
    def n_points(self) -> int:
        """Number of grid points ``nx · ny · nz``."""
        nx, ny, nz = self.dims
        return nx * ny * nz

    def to_dict(self) -> dict:
        """JSON-ready description of the grid.

        Returns
        -------
        dict
            ``dims``, ``origin``, ``spacing`` (lists in x, y, z order; world units) and
            ``bounds`` ``[xmin, xmax, ymin, ymax, zmin, zmax]``.
        """
        return {"dims": list(self.dims), "origin": list(self.origin),
                "spacing": list(self.spacing), "bounds": list(self.bounds)}

    @classmethod
    def from_dict(cls, d: Mapping) -> "Grid":
        """The grid of a :meth:`to_dict` mapping (``bounds`` is ignored).

        Parameters
        ----------
        d : mapping
            ``{"dims": [nx, ny, nz], "origin": [x, y, z], "spacing": [dx, dy, dz]}``.

        Returns
        -------
        Grid

        Examples
        --------
        >>> g = Grid((4, 3, 2), (1.0, 0.0, 0.0), (0.5, 0.5, 0.5))
        >>> Grid.from_dict(g.to_dict()) == g
        True
        """
        return cls(tuple(d["dims"]), tuple(d["origin"]), tuple(d["spacing"]))

    def allclose(self, other: "Grid", *, rtol: float = 1e-6) -> bool:
        """Same dims and (to ``rtol`` of the extent) the same origin and spacing.

        Parameters
        ----------
        other : Grid
            The grid to compare with.
        rtol : float
            Tolerance: origins may differ by ``rtol`` times the larger of the extent and the
            spacing, spacings by ``rtol`` relative.

        Returns
        -------
        bool
        """
        if self.dims != other.dims:
            return False
        scale = max(max(self.extent), max(self.spacing))
        return bool(np.allclose(self.origin, other.origin, rtol=0, atol=rtol * scale)
                    and np.allclose(self.spacing, other.spacing, rtol=rtol, atol=0))


@dataclass(frozen=True)
class FieldStats:
    """Statistics of the finite values of a field.

    ``min``/``max``/``mean`` are NaN when no value is finite. ``nan`` and ``inf``
    count the non-finite values (``inf`` counts both signs).

    Parameters
    ----------
    min, max, mean : float
        Of the finite values, in the field's units.
    finite, nan, inf : int
        Counts of finite, NaN and infinite values.

    Examples
    --------
    >>> import numpy as np
    >>> s = FieldStats.of(np.array([1.0, np.nan, 3.0, np.inf], np.float32))
    >>> s.min, s.max, s.mean, s.nonfinite
    (1.0, 3.0, 2.0, 2)
    """

    min: float
    max: float
    mean: float
    finite: int
    nan: int
    inf: int

    @property
    def nonfinite(self) -> int:
        """Count of NaN and infinite values."""
        return self.nan + self.inf

    def to_dict(self) -> dict:
        """Mapping of the six statistics.

        Returns
        -------
        dict
            ``min``, ``max``, ``mean`` (float, NaN when no value is finite), ``finite``, ``nan``,
            ``inf`` (int).
        """
        return {"min": self.min, "max": self.max, "mean": self.mean,
                "finite": self.finite, "nan": self.nan, "inf": self.inf}

    @classmethod
    def of(cls, data: np.ndarray, *, chunk: int = 1 << 22) -> "FieldStats":
        """Compute the statistics of ``data`` in chunks (no full-size temporaries).

        Parameters
        ----------
        data : ndarray, any shape
            The values (float32 memory maps are read chunk by chunk).
        chunk : int
            Values per chunk.

        Returns
        -------
        FieldStats
        """
        flat = data.reshape(-1)
        lo, hi, total, nfin, nnan, ninf = np.inf, -np.inf, 0.0, 0, 0, 0
        for start in range(0, flat.size, chunk):
            part = np.asarray(flat[start:start + chunk])
            fin = np.isfinite(part)
            nf = int(fin.sum())
            if nf == part.size:
                vals = part
            else:
                isn = np.isnan(part)
                nnan += int(isn.sum())
                ninf += part.size - nf - int(isn.sum())
                vals = part[fin]
            if nf:
                lo = min(lo, float(vals.min()))
                hi = max(hi, float(vals.max()))
                total += float(vals.sum(dtype=np.float64))
            nfin += nf
        if nfin == 0:
            return cls(float("nan"), float("nan"), float("nan"), 0, nnan, ninf)
        return cls(lo, hi, total / nfin, nfin, nnan, ninf)


class Volume:
    """One scalar field on a regular grid.

    Parameters
    ----------
    data : array_like, shape (nz, ny, nx)
        Field values, indexed ``[z, y, x]``. Stored as float32, C-contiguous; an
        array that already is (a memory map, say) is kept without a copy.
    grid : Grid, optional
        The grid; by default unit spacing at the origin with dims from ``data``.
    name : str
        Field name (e.g. ``"v02"``).
    units : str
        Units of the values (e.g. ``"ubar"``), ``""`` when unknown.
    source : str, optional
        Where the data came from (a file path), for error messages and provenance.

    Raises
    ------
    VolumeError
        For data that is not 3-D or not numeric, or whose shape is not ``grid.shape``.

    Examples
    --------
    >>> import numpy as np
    >>> v = Volume(np.zeros((2, 3, 4)), Grid((4, 3, 2)), name="rho", units="g/cm^3")
    >>> v.data.dtype, v.shape
    (dtype('float32'), (2, 3, 4))
    """

    __slots__ = ("data", "grid", "name", "units", "source", "_stats")

    def __init__(self, data, grid: Grid | None = None, *, name: str = "scalar",
                 units: str = "", source: str | None = None) -> None:
        arr = data if isinstance(data, np.ndarray) else np.asarray(data)
        if arr.ndim != 3:
            raise VolumeError(f"field {name!r}: data must be 3-D [z, y, x], got shape {arr.shape}")
        if arr.dtype != np.float32 or not arr.flags.c_contiguous:
            if arr.dtype.kind not in "fiub":
                raise VolumeError(f"field {name!r}: data must be numeric, got dtype {arr.dtype}")
            arr = np.ascontiguousarray(arr, dtype=np.float32)
        if grid is None:
            grid = Grid((arr.shape[2], arr.shape[1], arr.shape[0]))
        if tuple(arr.shape) != grid.shape:
            raise VolumeError(f"field {name!r}: data shape {arr.shape} (z, y, x) does not match "
                              f"grid dims {grid.dims} (x, y, z); expected shape {grid.shape}")
        self.data = arr
        self.grid = grid
        self.name = str(name)
        self.units = str(units)
        self.source = source
        self._stats: FieldStats | None = None

    @property
    def stats(self) -> FieldStats:
        """Finite-value statistics, computed once."""
        if self._stats is None:
            self._stats = FieldStats.of(self.data)
        return self._stats

    @property
    def shape(self) -> tuple[int, int, int]:
        """Array shape ``(nz, ny, nx)``."""
        return self.grid.shape

    def __repr__(self) -> str:
        return (f"Volume(name={self.name!r}, dims={self.grid.dims}, spacing={self.grid.spacing}, "
                f"units={self.units!r})")


class Timestep:
    """Several named fields on one grid: one output step of a simulation run.

    Parameters
    ----------
    fields : mapping of str to Volume
        The fields; all must share one grid.
    timestep : int, optional
        The timestep id (e.g. 4566 for ``..._04566.vti``).
    run : str, optional
        The run name (e.g. ``"yA31"``).
    source : str, optional
        The file it was read from.
    time : float, optional
        The simulation time, where the data records one (a ``.vti`` file's ``TimeValue``
        field data, the synthetic generator's seconds since id 0); shown on figure labels.

    Raises
    ------
    VolumeError
        For no fields, a value that is not a :class:`Volume`, or fields on different grids.

    Examples
    --------
    >>> import numpy as np
    >>> g = Grid((4, 3, 2))
    >>> ts = Timestep({"a": Volume(np.zeros(g.shape), g, name="a"),
    ...                "b": Volume(np.ones(g.shape), g, name="b")}, timestep=7)
    >>> ts.names, float(ts["b"].data.max()), ts.select(["b"]).names
    (['a', 'b'], 1.0, ['b'])
    """

    def __init__(self, fields: Mapping[str, Volume], *, timestep: int | None = None,
                 run: str | None = None, source: str | None = None,
                 time: float | None = None) -> None:
        if not fields:
            raise VolumeError(f"a timestep needs at least one field (source: {source})")
        vols = dict(fields)
        grid = next(iter(vols.values())).grid
        for key, vol in vols.items():
            if not isinstance(vol, Volume):
                raise VolumeError(f"field {key!r} is a {type(vol).__name__}, expected a Volume")
            if not vol.grid.allclose(grid):
                raise VolumeError(f"field {key!r} has grid {vol.grid}, expected {grid} like the others")
        self.fields: dict[str, Volume] = vols
        self.grid = grid
        self.timestep = timestep
        self.run = run
        self.source = source
        self.time = None if time is None else float(time)

    def __getitem__(self, name: str) -> Volume:
        try:
            return self.fields[name]
        except KeyError:
            raise KeyError(f"field {name!r} not in timestep (source: {self.source}); "
                           f"it has {sorted(self.fields)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.fields

    def __iter__(self):
        return iter(self.fields)

    @property
    def names(self) -> list[str]:
        """The field names, in order."""
        return list(self.fields)

    def select(self, names) -> "Timestep":
        """A timestep with only ``names`` (the same arrays, no copy).

        Parameters
        ----------
        names : sequence of str
            The fields to keep, in the order wanted.

        Returns
        -------
        Timestep

        Raises
        ------
        KeyError
            Naming the missing fields and those present.
        """
        missing = [n for n in names if n not in self.fields]
        if missing:
            raise KeyError(f"fields {missing} not in timestep (source: {self.source}); "
                           f"it has {sorted(self.fields)}")
        return Timestep({n: self.fields[n] for n in names}, timestep=self.timestep,
                        run=self.run, source=self.source, time=self.time)

    def __repr__(self) -> str:
        return (f"Timestep(run={self.run!r}, timestep={self.timestep!r}, dims={self.grid.dims}, "
                f"fields={self.names})")
