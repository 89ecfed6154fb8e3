"""The volume store: the converted form the renderer reads.

One directory per timestep entry::

    <entry>/
        timestep.json     grid, run, timestep id, field list, source  (written LAST)
        <field>.npy       float32, C order, shape (nz, ny, nx): memory-mappable
        <field>.json      sidecar: grid, units, source, statistics, percentiles, histogram

Every file is written to a temporary name and renamed when complete, and
``timestep.json`` is written after all fields, so an entry without it is
incomplete (an interrupted write) and :func:`read_store` rejects it.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from ..volume import FieldStats, Grid, Timestep, Volume
from ._common import FormatError, atomic_path, select_names, write_json

__all__ = ["write_store", "read_store", "field_stats", "compute_field_stats", "is_store_entry",
           "store_entry_path", "load_index", "PERCENTILES", "HIST_BINS", "STORE_VERSION"]

STORE_VERSION = 1
PERCENTILES = (0.1, 1, 5, 25, 50, 75, 95, 99, 99.9)
HIST_BINS = 256
_INDEX = "timestep.json"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.+-]+$")


def _write_json(path: Path, obj) -> None:
    write_json(path, obj, nonfinite="null")  # strict JSON has no NaN


def store_entry_path(root: str | os.PathLike, run: str | None, timestep: int | None) -> Path:
    """The conventional entry directory ``<root>/<run>/<timestep:05d>``
    (``_`` for a missing run, ``static`` for a missing timestep id).

    Parameters
    ----------
    root : path-like
        The store's root directory.
    run : str or None
        The run name.
    timestep : int or None
        The timestep id.

    Returns
    -------
    Path

    Examples
    --------
    >>> store_entry_path("data/store", "yA31", 4566).as_posix()
    'data/store/yA31/04566'
    >>> store_entry_path("data/store", None, None).as_posix()
    'data/store/_/static'
    """
    return Path(root) / (run or "_") / (f"{timestep:05d}" if timestep is not None else "static")


def is_store_entry(path: str | os.PathLike) -> bool:
    """True for a directory holding a complete entry (it has ``timestep.json``).

    Parameters
    ----------
    path : path-like
        A directory (or anything else: False).

    Returns
    -------
    bool
    """
    return (Path(path) / _INDEX).is_file()


def compute_field_stats(data: np.ndarray) -> dict:
    """Statistics of the finite values of ``data`` for the sidecar.

    Parameters
    ----------
    data : numpy.ndarray
        One field's values, any shape (a store field is (nz, ny, nx)), float.

    Returns
    -------
    dict
        ``min``, ``max``, ``mean``, ``finite``, ``nan``, ``inf`` (as
        :class:`~volpipe.FieldStats`), ``positive`` (count of finite values > 0, e.g.
        the voxels holding any water for ``v02``), ``percentiles`` (``{"0.1": v, ...}`` at
        :data:`PERCENTILES`) and ``histogram`` (``counts`` of :data:`HIST_BINS`
        equal bins over [min, max] and their ``edges``). Values are ``None``
        when no value is finite.
    """
    st = FieldStats.of(data)
    out = st.to_dict()
    flat = data.reshape(-1)
    out["positive"] = 0
    if st.finite == 0:
        out["percentiles"] = {f"{p:g}": None for p in PERCENTILES}
        out["histogram"] = {"bins": HIST_BINS, "range": [None, None], "edges": None,
                            "counts": [0] * HIST_BINS}
        return out
    vals = flat if st.nonfinite == 0 else flat[np.isfinite(flat)]
    out["positive"] = int(np.count_nonzero(vals > 0))
    pct = np.percentile(vals, PERCENTILES)
    lo, hi = st.min, st.max
    if hi == lo:  # constant field: one nonzero bin around the value
        hi = lo + (abs(lo) * 1e-6 or 1e-6)
    # float64 edges: float32 ones cannot split a narrow range into 256 bins.
    counts, edges = np.histogram(vals, bins=HIST_BINS, range=(np.float64(lo), np.float64(hi)))
    out["percentiles"] = {f"{p:g}": float(v) for p, v in zip(PERCENTILES, pct)}
    out["histogram"] = {"bins": HIST_BINS, "range": [float(lo), float(hi)],
                        "edges": [float(e) for e in edges], "counts": [int(c) for c in counts]}
    return out


def write_store(timestep: Timestep, directory: str | os.PathLike, *, source: str | None = None,
                fields=None) -> Path:
    """Write (some of) the fields of a timestep as a store entry.

    Parameters
    ----------
    timestep : Timestep
        The data.
    directory : path-like
        The entry directory (created). If it already holds a complete entry on the
        same grid, fields not rewritten are kept; otherwise the old entry is replaced.
    source : str, optional
        Provenance recorded in the JSON (default: ``timestep.source``).
    fields : sequence of str, optional
        Which fields to write (default: all).

    Returns
    -------
    Path
        The entry directory.
    """
    directory = Path(directory)
    names = select_names(timestep.names, fields, path=timestep.source or "timestep")
    for n in names:
        if not _NAME_RE.match(n) or n == "timestep":
            raise ValueError(f"field name {n!r} cannot be a store file name (letters, digits, _ . + -)")
    source = source if source is not None else timestep.source
    directory.mkdir(parents=True, exist_ok=True)
    index = directory / _INDEX
    kept: list[str] = []
    if index.is_file():
        try:
            old = json.loads(index.read_text())
            same = Grid.from_dict(old["grid"]).allclose(timestep.grid) and \
                Grid.from_dict(old["grid"]).dims == timestep.grid.dims
            kept = [f for f in old.get("fields", []) if f not in names] if same else []
        except (ValueError, KeyError, TypeError):
            kept = []
        # From here until the new index exists the entry counts as incomplete.
        index.unlink()
    grid = timestep.grid
    for n in names:
        vol = timestep[n]
        data = np.ascontiguousarray(vol.data, dtype=np.float32)
        side = {"store_version": STORE_VERSION, "field": n, "units": vol.units,
                "dtype": "float32", "shape": list(grid.shape), "order": "C, [z, y, x]",
                "grid": grid.to_dict(), "source": vol.source or source,
                "timestep": timestep.timestep, "run": timestep.run, **compute_field_stats(data)}
        with atomic_path(directory / f"{n}.npy") as tmp, open(tmp, "wb") as fh:
            np.save(fh, data, allow_pickle=False)
        _write_json(directory / f"{n}.json", side)
    all_fields = kept + names
    entry = {"store_version": STORE_VERSION, "grid": grid.to_dict(),
             "run": timestep.run, "timestep": timestep.timestep,
             "fields": all_fields, "source": source}
    if timestep.time is not None:
        entry["time"] = timestep.time
    _write_json(index, entry)
    return directory


def load_index(directory: Path) -> dict:
    """The parsed ``timestep.json`` of a store entry directory.

    Parameters
    ----------
    directory : Path
        The store entry.

    Returns
    -------
    dict
        The index (``store_version``, ``run``, ``timestep``, ``fields``, ``source``, ...),
        its ``grid`` as a :class:`Grid`.

    Raises
    ------
    FileNotFoundError
        When the directory is missing.
    FormatError
        Naming the file, when the index is missing or invalid.
    """
    if not directory.is_dir():
        raise FileNotFoundError(f"{directory}: no such store entry directory")
    index = directory / _INDEX
    if not index.is_file():
        npys = sorted(p.name for p in directory.glob("*.npy"))
        subs = sorted(p.parent.name for p in directory.glob(f"*/{_INDEX}"))
        if subs and not npys:
            raise FormatError(f"{directory}: a directory of store entries ({subs[:5]}"
                              f"{'...' if len(subs) > 5 else ''}), expected one entry")
        raise FormatError(f"{directory}: incomplete store entry: no {_INDEX} (an interrupted write?"
                          f" found {npys or 'no .npy files'}); rewrite it with write_store")
    try:
        meta = json.loads(index.read_text())
        meta["grid"] = Grid.from_dict(meta["grid"])
        meta["fields"] = list(meta["fields"])
    except (ValueError, KeyError, TypeError) as exc:
        raise FormatError(f"{index}: not a valid store index ({exc!r})") from None
    return meta


def read_store(directory: str | os.PathLike, *, fields=None, mmap: bool = True) -> Timestep:
    """Read a store entry.

    Parameters
    ----------
    directory : path-like
        The entry directory (holding ``timestep.json``).
    fields : sequence of str, optional
        Fields to read (default: all listed in ``timestep.json``).
    mmap : bool
        Memory-map the ``.npy`` files read-only (no read until used) instead of
        loading them.

    Returns
    -------
    Timestep
        Fields whose ``stats`` come from the sidecars (no pass over the data).
    """
    directory = Path(directory)
    meta = load_index(directory)
    grid = meta["grid"]
    names = select_names(meta["fields"], fields, path=directory)
    vols = {}
    for n in names:
        npy = directory / f"{n}.npy"
        if not npy.is_file():
            raise FormatError(f"{directory}: field {n!r} is listed in {_INDEX} but {npy.name} is missing")
        try:
            data = np.load(npy, mmap_mode="r" if mmap else None, allow_pickle=False)
        except ValueError as exc:
            raise FormatError(f"{npy}: not a readable .npy file ({exc})") from None
        if data.dtype != np.float32 or data.shape != grid.shape or not data.flags.c_contiguous:
            raise FormatError(f"{npy}: dtype {data.dtype}, shape {data.shape}, expected float32 C-order "
                              f"{grid.shape} (grid dims {grid.dims})")
        side = field_stats(directory, n)
        vol = Volume(data, grid, name=n, units=side.get("units", ""), source=side.get("source"))
        nan = float("nan")
        vol._stats = FieldStats(*(nan if side.get(k) is None else float(side[k])
                                  for k in ("min", "max", "mean")),
                                int(side["finite"]), int(side["nan"]), int(side["inf"]))
        vols[n] = vol
    return Timestep(vols, timestep=meta.get("timestep"), run=meta.get("run"),
                    source=meta.get("source") or str(directory), time=meta.get("time"))


def field_stats(directory: str | os.PathLike, field: str) -> dict:
    """The sidecar of ``field`` in a store entry (statistics, percentiles, histogram).

    Parameters
    ----------
    directory : path-like
        The store entry.
    field : str
        The field name.

    Returns
    -------
    dict
        The parsed ``<field>.json`` (non-finite statistics are null).

    Raises
    ------
    KeyError
        For a field the entry has no sidecar for (the message lists those it has).
    """
    directory = Path(directory)
    path = directory / f"{field}.json"
    if not path.is_file():
        avail = sorted(p.stem for p in directory.glob("*.json") if p.name != _INDEX)
        raise KeyError(f"{directory}: no sidecar for field {field!r}; the entry has {avail}")
    try:
        side = json.loads(path.read_text())
        for k in ("min", "max", "finite", "nan", "inf"):
            side[k]
    except (ValueError, KeyError) as exc:
        raise FormatError(f"{path}: not a valid field sidecar ({exc!r})") from None
    return side
