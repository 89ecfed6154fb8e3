"""AVS field files (``.fld``) as the course skeleton uses them.

Layout: a text header of ``key=value`` lines (``#`` starts a comment), two
form-feed characters ``\\f\\f``, the raw point data (x fastest), and for
uniform fields optionally the coordinate extents again as six float32
``xmin xmax ymin ymax zmin zmax``.

Header keys read: ``ndim`` (1-3), ``dim1``..``dim3``, ``nspace``, ``veclen``,
``data`` (``byte``, ``short``, ``integer``/``int``, ``float``, ``double``;
little-endian, or big-endian with the ``xdr_`` prefix), ``field`` (only
``uniform``), ``min_ext``/``max_ext`` (spacing = (max - min) / (dim - 1)),
``label`` (component names when ``veclen`` > 1) and ``unit``. When the
trailing extents disagree with the header, the header wins and a warning
names both values (real files are like that: ``pig8.fld`` says z 0..359 in the
header and 0..133 at the end).

Fields: ``veclen=1`` gives one field named ``"scalar"``; ``veclen>1`` gives one
field per component, named by the ``label`` entries (or ``c0``, ``c1``, ...).
"""
from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np

from ..volume import Grid, Timestep, Volume
from ._common import (FormatError, atomic_path, header_numbers, require_file, select_names,
                      timestep_from_name)

__all__ = ["read_fld", "write_fld", "FLD_TYPES"]

FLD_TYPES = {"byte": "u1", "short": "i2", "integer": "i4", "int": "i4",
             "float": "f4", "double": "f8"}
_NP_TO_FLD = {"u1": "byte", "i2": "short", "i4": "integer", "f4": "float", "f8": "double"}
_MAX_HEADER = 1 << 20


def _parse_header(path: Path, text: str) -> dict[str, str]:
    keys: dict[str, str] = {}
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if "=" not in line:
            raise FormatError(f"{path}: header line {lineno} {line!r} is not key=value")
        key, value = line.split("=", 1)
        key = key.strip().lower()
        if key in ("variable", "coord"):
            raise FormatError(f"{path}: header line {lineno} {line!r}: data in external files "
                              f"is not supported, expected the data after the \\f\\f marker")
        keys[key] = value.strip()
    return keys


def _int_key(path, keys, name, default=None) -> int:
    if name not in keys:
        if default is not None:
            return default
        raise FormatError(f"{path}: header has no {name}=, expected e.g. {name}=256")
    try:
        return int(keys[name])
    except ValueError:
        raise FormatError(f"{path}: {name}={keys[name]!r}, expected an integer") from None


def _floats_key(path, keys, name, n):
    if name not in keys:
        return None
    return header_numbers(path, name, keys[name], n, note=f" (nspace={n})")


def read_fld(path: str | os.PathLike, *, fields=None) -> Timestep:
    """Read an AVS uniform field file.

    Parameters
    ----------
    path : path-like
        The ``.fld`` file.
    fields : sequence of str, optional
        Names of the fields to keep (``"scalar"`` for ``veclen=1``).

    Returns
    -------
    Timestep
        float32 fields of shape ``(dim3, dim2, dim1)``; origin ``min_ext`` and
        spacing ``(max_ext - min_ext) / (dim - 1)`` in ``(x, y, z)``.

    Raises
    ------
    FormatError
        Missing ``\\f\\f`` marker, bad or unsupported header values, or a data
        size that does not match the header.
    """
    path = Path(path)
    require_file(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(min(size, _MAX_HEADER))
    marker = head.find(b"\f\f")
    if marker < 0:
        raise FormatError(f"{path}: no '\\f\\f' (two form feeds) ending the header in the first "
                          f"{len(head)} bytes; not an AVS field file")
    if not head.lstrip().startswith(b"#") and b"ndim" not in head[:marker]:
        raise FormatError(f"{path}: header does not start with '# AVS' and has no ndim=")
    keys = _parse_header(path, head[:marker].decode("latin-1"))
    ndim = _int_key(path, keys, "ndim")
    if not 1 <= ndim <= 3:
        raise FormatError(f"{path}: ndim={ndim}, expected 1, 2 or 3")
    dims = [_int_key(path, keys, f"dim{i + 1}") for i in range(ndim)] + [1] * (3 - ndim)
    if any(d < 1 for d in dims):
        raise FormatError(f"{path}: dims {dims[:ndim]}, expected each >= 1")
    nspace = _int_key(path, keys, "nspace", ndim)
    if nspace != ndim:
        raise FormatError(f"{path}: nspace={nspace} with ndim={ndim}; only nspace == ndim is supported")
    veclen = _int_key(path, keys, "veclen", 1)
    if veclen < 1:
        raise FormatError(f"{path}: veclen={veclen}, expected >= 1")
    ftype = keys.get("field", "uniform").lower()
    if ftype != "uniform":
        raise FormatError(f"{path}: field={ftype!r}, only 'uniform' is supported")
    dname = keys.get("data", "byte").lower()
    big = dname.startswith("xdr_")
    base = dname[4:] if big else dname
    if base not in FLD_TYPES:
        raise FormatError(f"{path}: data={dname!r}, expected one of {sorted(FLD_TYPES)} "
                          f"(optionally with xdr_ for big-endian)")
    dtype = np.dtype(FLD_TYPES[base]).newbyteorder(">" if big else "<")

    npts = dims[0] * dims[1] * dims[2]
    nbytes = npts * veclen * dtype.itemsize
    start = marker + 2
    avail = size - start
    trailer = avail - nbytes
    if trailer not in (0, 4 * 2 * nspace):
        raise FormatError(f"{path}: {avail} bytes after the header, expected {nbytes} = "
                          f"{dims[:ndim]} x veclen {veclen} x {dtype.itemsize} bytes ({base}), "
                          f"optionally followed by {4 * 2 * nspace} bytes of extents")

    mins = _floats_key(path, keys, "min_ext", nspace)
    maxs = _floats_key(path, keys, "max_ext", nspace)
    with open(path, "rb") as fh:
        fh.seek(start)
        data = np.fromfile(fh, dtype=dtype, count=npts * veclen)
        tail = np.fromfile(fh, dtype="<f4" if not big else ">f4", count=2 * nspace) if trailer else None
    if tail is not None:
        tmin, tmax = [float(v) for v in tail[0::2]], [float(v) for v in tail[1::2]]
        if mins is None or maxs is None:
            mins, maxs = tmin, tmax
        elif not (np.allclose(tmin, mins) and np.allclose(tmax, maxs)):
            warnings.warn(f"{path}: trailing extents min {tmin} max {tmax} disagree with the header "
                          f"min_ext={mins} max_ext={maxs}; using the header", stacklevel=2)
    if mins is None:
        mins = [0.0] * nspace
    if maxs is None:
        maxs = [m + d - 1 for m, d in zip(mins, dims)]
    mins = mins + [0.0] * (3 - nspace)
    maxs = maxs + [0.0] * (3 - nspace)
    spacing = [(hi - lo) / (d - 1) if d > 1 else 1.0 for lo, hi, d in zip(mins, maxs, dims)]
    if any(s <= 0 for s in spacing):
        raise FormatError(f"{path}: min_ext={mins[:nspace]} max_ext={maxs[:nspace]} give spacing "
                          f"{spacing}, expected max_ext > min_ext on every axis with dim > 1")
    grid = Grid(tuple(dims), tuple(mins), tuple(spacing))

    if veclen == 1:
        names = ["scalar"]
    else:
        labels = keys.get("label", "").split()
        names = labels if len(labels) == veclen and len(set(labels)) == veclen else \
            [f"c{i}" for i in range(veclen)]
    units = keys.get("unit", "").split()
    keep = select_names(names, fields, path=path)
    data = data.reshape(grid.shape + (veclen,))
    vols = {}
    for i, name in enumerate(names):
        if name in keep:
            vols[name] = Volume(np.ascontiguousarray(data[..., i], dtype=np.float32), grid,
                                name=name, units=units[i] if len(units) == veclen else "",
                                source=str(path))
    return Timestep({n: vols[n] for n in keep}, timestep=timestep_from_name(path), source=str(path))


def write_fld(timestep: Timestep, path: str | os.PathLike, *, dtype="float",
              trailer: bool = True) -> Path:
    """Write a timestep as an AVS uniform field file (little-endian).

    Parameters
    ----------
    timestep : Timestep
        One field gives ``veclen=1``; several give one component each, in order
        (their names become the ``label`` entries).
    path : path-like
        Output file, written atomically.
    dtype : {"byte", "short", "integer", "float", "double"}
        Data type in the file; values are rounded and must fit it.
    trailer : bool
        Append the six float32 extents after the data, as AVS does.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        For another dtype, or (integer types) values that do not fit it or are not finite.
    """
    if dtype not in FLD_TYPES or dtype == "int":
        raise ValueError(f"dtype={dtype!r}, expected one of byte, short, integer, float, double")
    np_dt = np.dtype(FLD_TYPES[dtype]).newbyteorder("<")
    grid = timestep.grid
    names = timestep.names
    stack = np.stack([timestep[n].data for n in names], axis=-1)
    if np_dt.kind in "iu":
        info = np.iinfo(np_dt)
        fin = stack[np.isfinite(stack)]
        if fin.size != stack.size or (fin.size and (fin.min() < info.min or fin.max() > info.max)):
            raise ValueError(f"{path}: values do not fit data={dtype} ({info.min}..{info.max}) "
                             f"or are not finite")
        stack = np.rint(stack)
    b = grid.bounds
    lines = ["# AVS field file (written by volpipe)",
             "ndim=3", f"dim1={grid.dims[0]}", f"dim2={grid.dims[1]}", f"dim3={grid.dims[2]}",
             "nspace=3", f"veclen={len(names)}", f"data={dtype}", "field=uniform",
             f"min_ext={b[0]!r} {b[2]!r} {b[4]!r}", f"max_ext={b[1]!r} {b[3]!r} {b[5]!r}",
             "label=" + " ".join(names)]
    units = [timestep[n].units for n in names]
    if all(units) and not any(re.search(r"\s", u) for u in units):
        lines.append("unit=" + " ".join(units))
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(("\n".join(lines) + "\n").encode() + b"\f\f")
        stack.astype(np_dt).tofile(fh)
        if trailer:
            np.array(b, dtype="<f4").tofile(fh)
    return path
