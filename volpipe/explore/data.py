"""The explorer's data directory: its timesteps, safe paths inside it, cached reads, histograms.

The explorer is started on INPUT, a volume file or a directory. The *data
directory* is INPUT itself when it is a directory (a directory of timestep files
or a volume-store entry), else the directory holding the file. Every path that
arrives from the browser (scenes to load or save) is resolved and must lie inside
it (:meth:`DataDir.safe_path`); symbolic links that lead out are refused too.
"""
from __future__ import annotations

import math
import re
import threading
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..io import SUPPORTED, detect_format, field_names, is_store_entry, read
from ..io._common import FormatError
from ..volume import Timestep

__all__ = ["DataDir", "ExploreError", "histogram_1d", "histogram_2d"]

_ID_RE = re.compile(r"(\d+)(?!.*\d)")  # the last run of digits in a name: the timestep id

#: Held around every parallel Numba call of the explorer (renders, gradients). Numba's
#: fallback threading layer (workqueue, where neither OpenMP nor TBB is present) must not be
#: entered from two threads at once; on two cores serialising them costs no throughput.
KERNEL_LOCK = threading.RLock()


class ExploreError(ValueError):
    """Bad input from the explorer's UI or command line (the message says what and why)."""


def _is_volume(path: Path) -> bool:
    if path.is_dir():
        return is_store_entry(path)
    try:
        detect_format(path)
    except FormatError:
        return False
    return True


def _timestep_id(path: Path) -> int | None:
    m = _ID_RE.search(path.stem if path.is_file() else path.name)
    return int(m.group(1)) if m else None


class DataDir:
    """The timesteps the explorer shows and the directory its paths are confined to.

    Parameters
    ----------
    input : path-like
        A volume file, a volume-store entry, or a directory of timestep files
        (``*.vti``, ``*.fld``, ... or store entries), ordered by the last number in
        each name (the contest's ``pv_insitu_300x300x300_04566.vti`` → 4566).
    cache : int
        Timesteps (with the fields read so far) kept in memory.
    """

    def __init__(self, input, *, cache: int = 3) -> None:
        p = Path(input).expanduser()
        if not p.exists():
            raise FileNotFoundError(f"explore: INPUT {str(p)!r} does not exist")
        p = p.resolve()
        if p.is_dir() and not is_store_entry(p):
            files = [c for c in p.iterdir() if not c.name.startswith(".") and _is_volume(c)]
            if not files:
                raise ExploreError(f"explore: INPUT directory {str(p)!r} holds no volume files; "
                                   f"expected one of: {', '.join(SUPPORTED)}")
            files.sort(key=lambda c: (_timestep_id(c) is None, _timestep_id(c) or 0, c.name))
            self.root = p
            self.files = files
        else:
            detect_format(p)  # raises naming the supported formats
            self.root = p if p.is_dir() else p.parent
            self.files = [p]
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = max(1, int(cache))
        self._lock = threading.Lock()
        self._fields: dict[int, list[str]] = {}
        self._hist: dict = {}

    # -- paths ------------------------------------------------------------------------------
    def safe_path(self, rel: str, *, must_exist: bool = False, suffixes=(".yaml", ".yml")) -> Path:
        """Resolve a path from the UI; it must lie inside :attr:`root`.

        Relative paths are taken relative to the root.

        Parameters
        ----------
        rel : str
            The path as the UI sent it (``~`` expanded).
        must_exist : bool, default False
            Require an existing file.
        suffixes : tuple of str, default (".yaml", ".yml")
            Accepted suffixes (lower case); empty accepts any.

        Returns
        -------
        pathlib.Path
            The resolved path, inside :attr:`root`.

        Raises
        ------
        ExploreError
            A path outside the root (``..``, absolute paths elsewhere, links that lead
            out), a suffix not in ``suffixes`` and, with ``must_exist``, a missing file.
        """
        if not isinstance(rel, str) or not rel.strip() or "\x00" in rel:
            raise ExploreError(f"path: got {rel!r}, expected a file name inside {self.root}")
        p = Path(rel.strip()).expanduser()
        if not p.is_absolute():
            p = self.root / p
        q = p.resolve()
        if q != self.root and self.root not in q.parents:
            raise ExploreError(f"path: {rel!r} is outside the data directory {self.root}; "
                               "the explorer only reads and writes inside it")
        if suffixes and q.suffix.lower() not in suffixes:
            raise ExploreError(f"path: {rel!r} has suffix {q.suffix!r}, expected one of {list(suffixes)}")
        if must_exist and not q.is_file():
            raise ExploreError(f"path: {rel!r} not found in {self.root}")
        return q

    def relative(self, path: Path) -> str:
        """``path`` relative to :attr:`root`, as text.

        Parameters
        ----------
        path : pathlib.Path
            A path inside the root.

        Returns
        -------
        str
        """
        return str(Path(path).relative_to(self.root))

    # -- timesteps --------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.files)

    def index(self, i) -> int:
        """Check a timestep index.

        Parameters
        ----------
        i : int
            An index into :attr:`files`.

        Returns
        -------
        int

        Raises
        ------
        ExploreError
            Not an integer, or out of range.
        """
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise ExploreError(f"timestep: got {i!r}, expected an index 0..{len(self) - 1}")
        if not 0 <= int(i) < len(self):
            raise ExploreError(f"timestep: got {i}, expected an index 0..{len(self) - 1}")
        return int(i)

    def timestep_labels(self) -> list[dict]:
        """The timesteps for the UI's list.

        Returns
        -------
        list of dict
            ``{"index", "name" (file name), "id" (timestep id from the name, or None)}``.
        """
        return [{"index": k, "name": f.name, "id": _timestep_id(f)} for k, f in enumerate(self.files)]

    def fields(self, i: int = 0) -> list[str]:
        """Field names of timestep ``i`` (from the header where the format allows).

        Parameters
        ----------
        i : int, default 0
            Timestep index.

        Returns
        -------
        list of str
        """
        i = self.index(i)
        if i not in self._fields:
            names = field_names(self.files[i])
            if names is None:  # single-field formats: read to find out
                names = read(self.files[i]).names
            self._fields[i] = list(names)
        return self._fields[i]

    def load(self, i: int, fields) -> Timestep:
        """Timestep ``i`` with ``fields``; only fields not yet cached are read.

        Parameters
        ----------
        i : int
            Timestep index.
        fields : iterable of str
            Field names (duplicates ignored).

        Returns
        -------
        Timestep
            Holding exactly ``fields``.

        Raises
        ------
        ExploreError
            A bad index, or fields the timestep does not have.
        """
        i = self.index(i)
        want = list(dict.fromkeys(fields))
        have = self.fields(i)
        missing = [f for f in want if f not in have]
        if missing:
            raise ExploreError(f"field: {missing} not in {self.files[i].name}; it has {have}")
        with self._lock:
            ts = self._cache.get(i)
            if ts is not None:
                self._cache.move_to_end(i)
                need = [f for f in want if f not in ts]
            else:
                need = want
        if need:
            new = read(self.files[i], fields=need)
            with self._lock:
                old = self._cache.get(i)
                vols = dict(old.fields) if old is not None else {}
                vols.update(new.fields)
                ts = Timestep(vols, timestep=new.timestep, run=new.run, source=new.source)
                self._cache[i] = ts
                self._cache.move_to_end(i)
                while len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
        return ts.select(want)

    # -- histograms -------------------------------------------------------------------------
    def histogram(self, i: int, field: str, *, scale: str = "linear", bins: int = 256,
                  value_range=None) -> dict:
        """:func:`histogram_1d` of a field of timestep ``i`` (cached).

        Parameters
        ----------
        i : int
            Timestep index.
        field : str
            Field name.
        scale, bins, value_range
            As :func:`histogram_1d`.

        Returns
        -------
        dict
            As :func:`histogram_1d`.
        """
        key = ("1d", self.index(i), field, scale, bins,
               None if value_range is None else tuple(value_range))
        if key not in self._hist:
            ts = self.load(i, [field])
            if len(self._hist) > 512:  # bounded: ranges change with every edit
                self._hist.clear()
            self._hist[key] = histogram_1d(ts[field].data, scale=scale, bins=bins, name=field,
                                           value_range=value_range)
        return self._hist[key]

    def histogram2d(self, i: int, field: str, *, bins: int = 128) -> dict:
        """:func:`histogram_2d` of a field of timestep ``i`` (cached).

        Parameters
        ----------
        i, field : int, str
            As for :meth:`histogram`.
        bins : int, default 128
            Bins per axis (2..1024).

        Returns
        -------
        dict
            As :func:`histogram_2d`.
        """
        key = ("2d", self.index(i), field, bins)
        if key not in self._hist:
            ts = self.load(i, [field])
            with KERNEL_LOCK:
                self._hist[key] = histogram_2d(ts[field], bins=bins, name=field)
        return self._hist[key]


def _finite_range(data: np.ndarray) -> tuple[float, float, int]:
    fin = np.isfinite(data)
    n = int(fin.sum())
    if n == 0:
        return math.nan, math.nan, 0
    v = data[fin] if n < data.size else data
    return float(v.min()), float(v.max()), n


def histogram_1d(data, *, scale: str = "linear", bins: int = 256, name: str = "field",
                 value_range=None) -> dict:
    """Histogram of the finite values of a field for the 1-D editor.

    Parameters
    ----------
    data : ndarray
        The field (any shape).
    scale : {"linear", "log10"}
        Bin edges uniform in the value or in log10 of it (then only values > 0 count).
    bins : int
        Number of bins (2..4096).
    name : str, default "field"
        The field's name, in ``field`` and the messages.
    value_range : (lo, hi), optional
        Bin over this range of values (the transfer function's) instead of the data's
        finite range; ``lo < hi``, both > 0 for log10. Values outside are not counted.

    Returns
    -------
    dict
        ``edges`` (bins + 1 values in data units), ``counts`` (ints), ``log_counts``
        (log10(1 + count)), ``min``/``max`` of the finite values, ``positive_min``
        (smallest value > 0 or null), ``finite``, ``total``, and ``message`` (null, or
        why the histogram is empty: no finite values, a constant field, no positive
        values for log10).

    Raises
    ------
    ExploreError
        A bad ``scale``, ``bins`` or ``value_range``.
    """
    if scale not in ("linear", "log10"):
        raise ExploreError(f"scale: got {scale!r}, expected one of ['linear', 'log10']")
    if isinstance(bins, bool) or not isinstance(bins, int) or not 2 <= bins <= 4096:
        raise ExploreError(f"bins: got {bins!r}, expected an integer in 2..4096")
    a = np.asarray(data)
    lo, hi, n = _finite_range(a)
    out = {"field": name, "scale": scale, "min": None if n == 0 else lo,
           "max": None if n == 0 else hi, "finite": n, "total": int(a.size),
           "positive_min": None, "edges": [], "counts": [], "log_counts": [], "message": None}
    if n == 0:
        out["message"] = f"field {name!r} has no finite values (all {a.size} are NaN or inf)"
        return out
    pos = a[np.isfinite(a) & (a > 0)]
    if pos.size:
        out["positive_min"] = float(pos.min())
    if scale == "log10":
        if not pos.size:
            out["message"] = f"field {name!r} has no values > 0: log10 scale impossible, use linear"
            return out
        v = np.log10(pos.astype(np.float64))
        elo, ehi = float(v.min()), float(v.max())
    else:
        v = a[np.isfinite(a)].astype(np.float64) if n < a.size else a.astype(np.float64, copy=False)
        elo, ehi = lo, hi
    if value_range is not None:
        try:
            rlo, rhi = (float(x) for x in value_range)
        except (TypeError, ValueError):
            raise ExploreError(f"range: got {value_range!r}, expected [lo, hi]") from None
        if not (math.isfinite(rlo) and math.isfinite(rhi) and rlo < rhi):
            raise ExploreError(f"range: got [{rlo:g}, {rhi:g}], expected finite lo < hi")
        if scale == "log10":
            if rlo <= 0:
                raise ExploreError(f"range: lo {rlo:g} <= 0 with log10 scale; expected lo > 0")
            rlo, rhi = math.log10(rlo), math.log10(rhi)
        elo, ehi = rlo, rhi
    elif not ehi > elo:  # constant field: one bin around the value
        out["message"] = f"field {name!r} is constant ({lo:g}): give a range around it by hand"
        pad = abs(elo) * 0.5 or 0.5
        elo, ehi = elo - pad, ehi + pad
    counts, edges = np.histogram(v.ravel(), bins=bins, range=(elo, ehi))
    if scale == "log10":
        edges = 10.0 ** edges
    out["edges"] = edges.tolist()
    out["counts"] = counts.astype(int).tolist()
    out["log_counts"] = np.log10(1.0 + counts).tolist()
    return out


def histogram_2d(volume, *, bins: int = 128, name: str | None = None) -> dict:
    """Histogram of (value, |∇f|) over the grid points for the 2-D editor.

    |∇f| is :func:`volpipe.render.gradient.gradient_magnitude` (value units per world
    unit, the 2-D transfer function's gradient axis).

    Parameters
    ----------
    volume : Volume
        The field.
    bins : int, default 128
        Bins per axis (2..1024).
    name : str, optional
        The field's name (default ``volume.name``).

    Returns
    -------
    dict
        ``field``, ``value_edges``, ``gradient_edges`` (both bins + 1 values),
        ``log_counts`` (log10(1 + count), a list of ``bins`` rows, one per value bin, of
        ``bins`` gradient columns), ``gradient_max`` (the 99.9th percentile of |∇f|, where
        the axis stops) and ``message`` (null, or why it is empty or degenerate).

    Raises
    ------
    ExploreError
        A bad ``bins``.
    """
    from ..render.gradient import gradient_magnitude
    name = name or getattr(volume, "name", "field")
    if isinstance(bins, bool) or not isinstance(bins, int) or not 2 <= bins <= 1024:
        raise ExploreError(f"bins: got {bins!r}, expected an integer in 2..1024")
    data = np.asarray(volume.data)
    gm = gradient_magnitude(volume)
    ok = np.isfinite(data) & np.isfinite(gm)
    out = {"field": name, "value_edges": [], "gradient_edges": [], "log_counts": [],
           "gradient_max": None, "message": None}
    if not ok.any():
        out["message"] = f"field {name!r} has no finite values"
        return out
    v, g = data[ok].astype(np.float64), gm[ok].astype(np.float64)
    vlo, vhi = float(v.min()), float(v.max())
    if not vhi > vlo:
        pad = abs(vlo) * 0.5 or 0.5
        vlo, vhi = vlo - pad, vhi + pad
        out["message"] = f"field {name!r} is constant"
    # The top percentile of |∇f| sets the axis: a few shock voxels would squash the rest.
    gmax = float(np.quantile(g, 0.999))
    if not gmax > 0:
        gmax = float(g.max()) or 1.0
    counts, ve, ge = np.histogram2d(v, np.minimum(g, gmax), bins=bins, range=((vlo, vhi), (0, gmax)))
    out.update(value_edges=ve.tolist(), gradient_edges=ge.tolist(),
               log_counts=np.round(np.log10(1.0 + counts), 4).tolist(), gradient_max=gmax)
    return out
