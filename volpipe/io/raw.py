"""Raw volumes and their headers.

* MetaImage: ``.mhd`` header + detached data file, or ``.mha`` with the data
  inline (``ElementDataFile = LOCAL``); raw or zlib-compressed.
* NRRD: ``.nhdr`` header + detached data file, or attached ``.nrrd``;
  encodings ``raw``, ``gzip`` and ``bzip2``.
* ``name_WxHxD_dtype.raw``: headerless, dims and type from the file name
  (``skull_256x256x256_uint8.raw``), little-endian, unit spacing.
* ``.dat``: three little-endian uint16 dims (x, y, z), then uint16 voxels.

A single-channel volume is one field named ``"scalar"``; a multi-channel one
(MetaImage ``ElementNumberOfChannels``, an NRRD leading non-space axis) gives
``c0``, ``c1``, ... . A data size that disagrees with the header is an error
stating both byte counts.
"""
from __future__ import annotations

import bz2
import gzip
import os
import re
import zlib
from pathlib import Path

import numpy as np

from ..volume import Grid, Timestep, Volume
from ._common import (FormatError, atomic_write_bytes, header_numbers, require_file,
                      select_names, timestep_from_name)

__all__ = ["read_mhd", "write_mhd", "read_nrrd", "write_nrrd", "read_raw", "write_raw",
           "read_dat", "write_dat", "RAW_NAME_RE", "RAW_DTYPES"]

RAW_DTYPES = ("uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64")
RAW_NAME_RE = re.compile(r"^(?P<name>.*?)_?(?P<x>\d+)x(?P<y>\d+)x(?P<z>\d+)_(?P<dtype>"
                         + "|".join(RAW_DTYPES) + r")\.raw$", re.IGNORECASE)


def _timestep(arr: np.ndarray, grid: Grid, path: Path, fields, channels: int,
              units: str = "") -> Timestep:
    """Split ``arr`` (shape (nz, ny, nx, channels)) into named float32 fields."""
    names = ["scalar"] if channels == 1 else [f"c{i}" for i in range(channels)]
    keep = select_names(names, fields, path=path)
    vols = {n: Volume(np.ascontiguousarray(arr[..., names.index(n)], dtype=np.float32), grid,
                      name=n, units=units, source=str(path)) for n in keep}
    return Timestep(vols, timestep=timestep_from_name(path), source=str(path))


def _check_size(path: Path, found: int, dims, channels: int, dtype: np.dtype, what: str) -> None:
    expected = int(np.prod(dims)) * channels * dtype.itemsize
    if found != expected:
        raise FormatError(f"{path}: {what} has {found} bytes, expected {expected} = dims "
                          f"{tuple(dims)} x {channels} channel(s) x {dtype.itemsize} bytes "
                          f"({dtype.name})")


def _read_block(path: Path, offset: int, nbytes: int | None) -> bytes:
    with open(path, "rb") as fh:
        fh.seek(offset)
        return fh.read() if nbytes is None else fh.read(nbytes)


def _checked_grid(path: Path, dims, origin, spacing, keys: tuple[str, str, str]) -> Grid:
    """The grid of a header, each part checked with an error naming the header key
    (``keys``: the names of the dims, origin and spacing keys in this format)."""
    if len(dims) != 3 or any(d < 1 for d in dims):
        raise FormatError(f"{path}: {keys[0]} {list(dims)}, expected positive integers")
    if not all(np.isfinite(origin)):
        raise FormatError(f"{path}: {keys[1]} {list(origin)}, expected finite numbers")
    if not all(np.isfinite(spacing)) or any(s <= 0 for s in spacing):
        raise FormatError(f"{path}: {keys[2]} {list(spacing)}, expected finite numbers > 0")
    return Grid(tuple(int(d) for d in dims), tuple(origin), tuple(spacing))


def _data_offset(path: Path, dpath: Path, offset: int, skip: int, expected: int, key: str) -> int:
    """Where the data starts: ``offset`` + ``skip`` bytes, or (``skip`` -1) the last
    ``expected`` bytes of ``dpath``; the error names the header key and both sizes."""
    size = dpath.stat().st_size
    if skip == -1:
        if size - offset < expected:
            raise FormatError(f"{path}: {key} -1 (data at the end of {dpath.name}) but "
                              f"{dpath.name} holds {max(0, size - offset)} data bytes; expected "
                              f"at least {expected} for the header's dims and type")
        return size - expected
    if skip < 0:
        raise FormatError(f"{path}: {key} {skip}, expected -1 (data at the end) or >= 0")
    if offset + skip > size:
        raise FormatError(f"{path}: {key} {skip} skips past the end of {dpath.name} "
                          f"({size} bytes); expected at most {size - offset}")
    return offset + skip


def _inflate(path: Path, blob: bytes, expected: int, *, kind: str, source: str) -> bytes:
    """Decompress ``blob`` (``kind`` zlib, gzip or bzip2) to at most ``expected`` + 1 bytes
    (a bomb stops there; the size check then names both counts)."""
    try:
        if kind == "bzip2":
            out = bz2.BZ2Decompressor().decompress(blob, max_length=expected + 1)
        else:
            d = zlib.decompressobj(wbits=31 if kind == "gzip" else 15)
            out = d.decompress(blob, expected + 1)
            while kind == "gzip" and d.eof and d.unused_data and len(out) <= expected:
                rest = d.unused_data  # concatenated gzip members
                d = zlib.decompressobj(wbits=31)
                out += d.decompress(rest, expected + 1 - len(out))
    except (OSError, EOFError, ValueError, zlib.error) as exc:
        raise FormatError(f"{path}: corrupt {kind} data in {source} ({exc})") from None
    if len(out) > expected:
        raise FormatError(f"{path}: {kind} data in {source} decompresses to more than {expected} "
                          "bytes; expected exactly the header's dims x channels x type size")
    return out


def _stack(timestep: Timestep) -> tuple[np.ndarray, int]:
    names = timestep.names
    if len(names) == 1:
        return timestep[names[0]].data, 1
    return np.stack([timestep[n].data for n in names], axis=-1), len(names)


def _cast(arr: np.ndarray, dtype: np.dtype, path) -> np.ndarray:
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        if not np.isfinite(arr).all() or arr.min() < info.min or arr.max() > info.max:
            raise ValueError(f"{path}: values do not fit {dtype.name} ({info.min}..{info.max}) "
                             f"or are not finite")
        arr = np.rint(arr)
    return np.ascontiguousarray(arr, dtype=dtype.newbyteorder("<"))


# ----------------------------------------------------------------------------- MetaImage

_MET_TYPES = {"MET_UCHAR": "u1", "MET_CHAR": "i1", "MET_USHORT": "u2", "MET_SHORT": "i2",
              "MET_UINT": "u4", "MET_INT": "i4", "MET_ULONG_LONG": "u8", "MET_LONG_LONG": "i8",
              "MET_FLOAT": "f4", "MET_DOUBLE": "f8"}
_NP_TO_MET = {np.dtype(v).name: k for k, v in _MET_TYPES.items()}


def read_mhd(path: str | os.PathLike, *, fields=None) -> Timestep:
    """Read a MetaImage volume (``.mhd`` + data file, or ``.mha`` inline).

    The grid comes from ``DimSize``, ``ElementSpacing`` (or ``ElementSize``)
    and ``Offset``/``Origin``/``Position``; ``TransformMatrix`` must be the identity.

    Parameters
    ----------
    path : path-like
        The ``.mhd`` or ``.mha`` file.
    fields : sequence of str or comma-separated str, optional
        Only these fields (channels are named ``scalar`` or ``c0``, ``c1``, ...).

    Returns
    -------
    Timestep
        Arrays of shape ``(nz, ny, nx)``, float32; grid in the file's world units.

    Raises
    ------
    FileNotFoundError
        For a missing file (or data file).
    FormatError
        Naming the file, the header key or size found and what was expected.
    KeyError
        For a field not in the file (the message lists those present).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from volpipe import Grid, Timestep, Volume
    >>> g = Grid((4, 3, 2), spacing=(0.5, 0.5, 1.0))
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = write_mhd(Timestep({"f": Volume(np.arange(24.0).reshape(g.shape), g, name="f")}), d / "t.mhd")
    >>> read_mhd(p)["scalar"].grid.dims
    (4, 3, 2)
    """
    path = Path(path)
    require_file(path)
    keys: dict[str, str] = {}
    names: dict[str, str] = {}  # lower-case key → as written (for messages)
    data_offset = None
    with open(path, "rb") as fh:
        for lineno in range(1, 200):
            line = fh.readline()
            if not line:
                break
            text = line.decode("latin-1").strip()
            if not text:
                continue
            if "=" not in text:
                raise FormatError(f"{path}: header line {lineno} {text!r} is not 'Key = Value'")
            k, v = (s.strip() for s in text.split("=", 1))
            keys[k.lower()] = v
            names[k.lower()] = k
            if k.lower() == "elementdatafile":
                data_offset = fh.tell()
                break
    if "elementdatafile" not in keys:
        raise FormatError(f"{path}: no ElementDataFile line; not a MetaImage header")

    def ints(key, n):
        return header_numbers(path, names.get(key, key), keys.get(key), n, kind=int)

    def floats(key, n, default):
        for k in key:
            if k in keys:
                return header_numbers(path, names[k], keys[k], n)
        return default

    ndims = ints("ndims", 1)[0]
    if ndims not in (1, 2, 3):
        raise FormatError(f"{path}: NDims={ndims}, expected 1, 2 or 3")
    dims = ints("dimsize", ndims) + [1] * (3 - ndims)
    pad = [0.0] * (3 - ndims)
    spacing = floats(("elementspacing", "elementsize"), ndims, [1.0] * ndims) + [1.0] * (3 - ndims)
    origin = floats(("offset", "origin", "position"), ndims, [0.0] * ndims) + pad
    tm = floats(("transformmatrix", "rotation", "orientation"), ndims * ndims, None)
    if tm is not None and not np.allclose(tm, np.eye(ndims).ravel()):
        raise FormatError(f"{path}: TransformMatrix={tm} is not the identity; only axis-aligned "
                          f"grids are supported")
    etype = keys.get("elementtype", "").upper()
    if etype not in _MET_TYPES:
        raise FormatError(f"{path}: ElementType={keys.get('elementtype')!r}, expected one of "
                          f"{sorted(_MET_TYPES)}")
    msb = keys.get("binarydatabyteordermsb", keys.get("elementbyteordermsb", "False")).lower() == "true"
    dtype = np.dtype(_MET_TYPES[etype]).newbyteorder(">" if msb else "<")
    channels = ints("elementnumberofchannels", 1)[0] if "elementnumberofchannels" in keys else 1
    if channels < 1:
        raise FormatError(f"{path}: ElementNumberOfChannels={channels}, expected an integer >= 1")
    sp_key = next((names[k] for k in ("elementspacing", "elementsize") if k in keys),
                  "ElementSpacing")
    grid = _checked_grid(path, dims, origin, spacing, ("DimSize", "Offset", sp_key))
    compressed = keys.get("compresseddata", "False").lower() == "true"
    if keys.get("binarydata", "True").lower() != "true":
        raise FormatError(f"{path}: BinaryData=False (ASCII data) is not supported")
    dfile = keys["elementdatafile"]
    if dfile.upper() == "LOCAL":
        dpath, offset = path, data_offset
    elif dfile.upper().startswith("LIST") or "%" in dfile:
        raise FormatError(f"{path}: ElementDataFile={dfile!r} (a file list) is not supported")
    else:
        dpath = path.parent / dfile
        offset = 0
        if not dpath.is_file():
            raise FileNotFoundError(f"{path}: ElementDataFile {dfile!r} not found at {dpath}")
    expected = int(np.prod(dims)) * channels * dtype.itemsize
    hsize = ints("headersize", 1)[0] if "headersize" in keys else 0
    if compressed and hsize == -1:
        raise FormatError(f"{path}: HeaderSize -1 with CompressedData = True; expected a byte "
                          "count >= 0 (the end of compressed data is unknown)")
    offset = _data_offset(path, dpath, offset, hsize, expected, "HeaderSize")
    if compressed:
        blob = _inflate(path, _read_block(dpath, offset, None), expected, kind="zlib",
                        source=dpath.name)
    else:  # sizes first: never read more than the header's dims need
        _check_size(path, dpath.stat().st_size - offset, dims, channels, dtype,
                    f"data ({dpath.name})")
        blob = _read_block(dpath, offset, expected)
    _check_size(path, len(blob), dims, channels, dtype,
                f"data ({dpath.name}{', decompressed' if compressed else ''})")
    arr = np.frombuffer(blob, dtype).reshape(dims[2], dims[1], dims[0], channels)
    return _timestep(arr, grid, path, fields, channels)


def write_mhd(timestep: Timestep, path: str | os.PathLike, *, dtype: str = "float32",
              compress: bool = False) -> Path:
    """Write MetaImage: ``.mhd`` (+ ``<stem>.raw`` or ``.zraw``) or ``.mha`` (inline).

    Several fields are written as channels, in order.

    Parameters
    ----------
    timestep : Timestep
        The fields (on one grid).
    path : path-like
        ``.mhd`` (header + data file) or ``.mha`` (one file).
    dtype : str
        Voxel type (``MET_*`` element types);
        integer types round, and values outside their range or not finite are a
        ValueError.
    compress : bool
        zlib-compress the data (``.zraw``, ``CompressedData = True``).

    Returns
    -------
    Path
        ``path``: the ``.mha``, or the ``.mhd`` header (each file written atomically).

    Raises
    ------
    ValueError
        For an unknown dtype, or values that the dtype cannot hold.

    Examples
    --------
    See :func:`read_mhd`.
    """
    path = Path(path)
    npdt = np.dtype(dtype)
    if npdt.name not in _NP_TO_MET:
        raise ValueError(f"dtype={dtype!r}, expected one of {sorted(_NP_TO_MET)}")
    arr, channels = _stack(timestep)
    blob = _cast(arr, npdt, path).tobytes()
    if compress:
        blob = zlib.compress(blob, 6)
    g = timestep.grid
    inline = path.suffix.lower() == ".mha"
    dname = "LOCAL" if inline else path.with_suffix(".zraw" if compress else ".raw").name
    lines = ["ObjectType = Image", "NDims = 3", "BinaryData = True", "BinaryDataByteOrderMSB = False",
             f"CompressedData = {compress}", *( [f"CompressedDataSize = {len(blob)}"] if compress else []),
             "TransformMatrix = 1 0 0 0 1 0 0 0 1",
             "Offset = " + " ".join(repr(v) for v in g.origin),
             "ElementSpacing = " + " ".join(repr(v) for v in g.spacing),
             "DimSize = " + " ".join(str(v) for v in g.dims),
             *([f"ElementNumberOfChannels = {channels}"] if channels > 1 else []),
             f"ElementType = {_NP_TO_MET[npdt.name]}", f"ElementDataFile = {dname}"]
    header = ("\n".join(lines) + "\n").encode()
    if inline:
        atomic_write_bytes(path, header, blob)
    else:
        atomic_write_bytes(path.parent / dname, blob)  # data first: the header names it
        atomic_write_bytes(path, header)
    return path


# ----------------------------------------------------------------------------- NRRD

_NRRD_TYPES = {}
for _names, _dt in ((("signed char", "int8", "int8_t"), "i1"),
                    (("uchar", "unsigned char", "uint8", "uint8_t"), "u1"),
                    (("short", "short int", "signed short", "signed short int", "int16", "int16_t"), "i2"),
                    (("ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"), "u2"),
                    (("int", "signed int", "int32", "int32_t"), "i4"),
                    (("uint", "unsigned int", "uint32", "uint32_t"), "u4"),
                    (("longlong", "long long", "long long int", "signed long long",
                      "signed long long int", "int64", "int64_t"), "i8"),
                    (("ulonglong", "unsigned long long", "unsigned long long int", "uint64",
                      "uint64_t"), "u8"),
                    (("float",), "f4"), (("double",), "f8")):
    for _n in _names:
        _NRRD_TYPES[_n] = _dt
_NP_TO_NRRD = {"i1": "int8", "u1": "uint8", "i2": "int16", "u2": "uint16", "i4": "int32",
               "u4": "uint32", "i8": "int64", "u8": "uint64", "f4": "float", "f8": "double"}


def _parse_vector(text: str, path: Path, key: str) -> list[float] | None:
    text = text.strip()
    if text == "none":
        return None
    m = re.fullmatch(r"\(([^)]*)\)", text)
    try:
        return [float(v) for v in m.group(1).split(",")] if m else None
    except ValueError:
        pass
    raise FormatError(f"{path}: {key} entry {text!r}, expected a vector like (1,0,0) or none")


def read_nrrd(path: str | os.PathLike, *, fields=None) -> Timestep:
    """Read NRRD: attached ``.nrrd`` or detached ``.nhdr`` + data file.

    Three space axes (plus optionally one leading component axis); spacing from
    ``spacings`` or a diagonal ``space directions``; origin from ``space origin``
    or ``axis mins``.

    Parameters
    ----------
    path : path-like
        The ``.nrrd`` or ``.nhdr`` file.
    fields : sequence of str or comma-separated str, optional
        As :func:`read_mhd`.

    Returns
    -------
    Timestep
        As :func:`read_mhd`.

    Raises
    ------
    FileNotFoundError, FormatError, KeyError
        As :func:`read_mhd` (the messages name the NRRD field, e.g. ``sizes``).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from volpipe import Grid, Timestep, Volume
    >>> g = Grid((2, 2, 2), spacing=(1.0, 2.0, 3.0))
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.nhdr"
    >>> _ = write_nrrd(Timestep({"f": Volume(np.ones(g.shape), g, name="f")}), p, encoding="gzip")
    >>> read_nrrd(p).grid.spacing
    (1.0, 2.0, 3.0)
    """
    path = Path(path)
    require_file(path)
    with open(path, "rb") as fh:
        magic = fh.readline()
        if not magic.startswith(b"NRRD000"):
            raise FormatError(f"{path}: first line {magic[:20]!r}, expected the NRRD magic 'NRRD000N'")
        keys: dict[str, str] = {}
        while True:
            line = fh.readline()
            if not line or line in (b"\n", b"\r\n"):
                break
            text = line.decode("latin-1").rstrip("\r\n")
            if text.startswith("#"):
                continue
            if ":=" in text:
                continue  # key/value pairs: not needed
            if ": " not in text:
                raise FormatError(f"{path}: header line {text!r} is not 'field: value'")
            k, v = text.split(": ", 1)
            keys[k.strip().lower()] = v.strip()
        attached_offset = fh.tell()
    for req in ("type", "dimension", "sizes", "encoding"):
        if req not in keys:
            raise FormatError(f"{path}: header has no '{req}:' field")
    tname = keys["type"].lower()
    if tname not in _NRRD_TYPES:
        raise FormatError(f"{path}: type {keys['type']!r}, expected one of {sorted(set(_NRRD_TYPES))}")
    dtype = np.dtype(_NRRD_TYPES[tname])
    if dtype.itemsize > 1:
        endian = keys.get("endian", "little").lower()
        if endian not in ("little", "big"):
            raise FormatError(f"{path}: endian {endian!r}, expected little or big")
        dtype = dtype.newbyteorder("<" if endian == "little" else ">")
    try:
        ndim = int(keys["dimension"])
        sizes = [int(v) for v in keys["sizes"].split()]
    except ValueError:
        raise FormatError(f"{path}: dimension {keys['dimension']!r} / sizes {keys['sizes']!r} "
                          f"are not integers") from None
    if len(sizes) != ndim or ndim not in (3, 4):
        raise FormatError(f"{path}: dimension {ndim} with sizes {sizes}, expected 3 (x y z) or "
                          f"4 (components x y z)")
    if any(n < 1 for n in sizes):
        raise FormatError(f"{path}: sizes {keys['sizes']!r}, expected positive integers")
    channels = sizes[0] if ndim == 4 else 1
    dims = sizes[-3:]
    spacing, origin = [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]
    if "space directions" in keys:
        vecs = [_parse_vector(t, path, "space directions")
                for t in re.findall(r"\([^)]*\)|none", keys["space directions"])]
        vecs = [v for v in vecs if v is not None]
        if len(vecs) != 3 or any(len(v) != 3 for v in vecs):
            raise FormatError(f"{path}: space directions {keys['space directions']!r}, expected "
                              f"three 3-vectors")
        m = np.array(vecs)
        if not np.isfinite(m).all() or not np.allclose(m, np.diag(np.diag(m))) \
                or (np.diag(m) <= 0).any():
            raise FormatError(f"{path}: space directions {vecs} are not a positive diagonal; only "
                              f"axis-aligned grids are supported")
        spacing = list(np.diag(m))
    elif "spacings" in keys:
        vals = keys["spacings"].split()
        if ndim == 4 and len(vals) == 4 and vals[0].lower() == "nan":
            vals = vals[1:]  # the component axis has no spacing
        try:
            spacing = [float(v) for v in vals]
        except ValueError:
            spacing = []
        if len(spacing) != 3 or not all(np.isfinite(spacing)) or min(spacing) <= 0:
            raise FormatError(f"{path}: spacings {keys['spacings']!r}, expected three finite "
                              "numbers > 0 (and nan first for a component axis)")
    if "space origin" in keys:
        o = _parse_vector(keys["space origin"], path, "space origin")
        if o is None or len(o) != 3:
            raise FormatError(f"{path}: space origin {keys['space origin']!r}, expected (x,y,z)")
        origin = o
    elif "axis mins" in keys:
        vals = keys["axis mins"].split()
        if ndim == 4 and len(vals) == 4 and vals[0].lower() == "nan":
            vals = vals[1:]
        try:
            origin = [float(v) for v in vals]
        except ValueError:
            origin = []
        if len(origin) != 3 or not all(np.isfinite(origin)):
            raise FormatError(f"{path}: axis mins {keys['axis mins']!r}, expected three finite "
                              "numbers (and nan first for a component axis)")
    enc = keys["encoding"].lower()
    if enc not in ("raw", "gzip", "gz", "bzip2", "bz2"):
        raise FormatError(f"{path}: encoding {enc!r}, expected raw, gzip or bzip2")
    dfile = keys.get("data file", keys.get("datafile"))
    if dfile is None:
        dpath, offset = path, attached_offset
    else:
        if dfile.upper().startswith("LIST") or len(dfile.split()) > 1:
            raise FormatError(f"{path}: data file {dfile!r} (several files) is not supported")
        dpath = path.parent / dfile
        offset = 0
        if not dpath.is_file():
            raise FileNotFoundError(f"{path}: data file {dfile!r} not found at {dpath}")
    if int(keys.get("line skip", keys.get("lineskip", "0"))):
        raise FormatError(f"{path}: 'line skip' is not supported")
    skip_key = "byte skip" if "byte skip" in keys else "byteskip"
    try:
        skip = int(keys.get(skip_key, "0"))
    except ValueError:
        raise FormatError(f"{path}: {skip_key} {keys[skip_key]!r}, expected an integer") from None
    expected = int(np.prod(sizes)) * dtype.itemsize
    grid = _checked_grid(path, dims, origin, spacing,
                         ("sizes", "space origin" if "space origin" in keys else "axis mins",
                          "space directions" if "space directions" in keys else "spacings"))
    if enc == "raw":
        offset = _data_offset(path, dpath, offset, skip, expected, skip_key)
        _check_size(path, dpath.stat().st_size - offset, dims, channels, dtype,
                    f"data ({dpath.name}, {enc})")
        blob = _read_block(dpath, offset, expected)
    else:
        if skip < 0:
            raise FormatError(f"{path}: {skip_key} {skip} with encoding {enc}; expected >= 0")
        kind = "gzip" if enc in ("gzip", "gz") else "bzip2"
        blob = _inflate(path, _read_block(dpath, offset, None), expected + skip, kind=kind,
                        source=dpath.name)[skip:]
    _check_size(path, len(blob), dims, channels, dtype, f"data ({dpath.name}, {enc})")
    arr = np.frombuffer(blob, dtype)
    arr = (arr.reshape(dims[2], dims[1], dims[0], channels) if ndim == 4
           else arr.reshape(dims[2], dims[1], dims[0], 1))
    return _timestep(arr, grid, path, fields, channels)


def write_nrrd(timestep: Timestep, path: str | os.PathLike, *, dtype: str = "float32",
               encoding: str = "raw") -> Path:
    """Write NRRD: attached ``.nrrd``, or ``.nhdr`` + ``<stem>.raw`` (``.raw.gz`` for gzip).

    Several fields become a leading component axis, in order.

    Parameters
    ----------
    timestep : Timestep
        The fields (on one grid).
    path : path-like
        ``.nrrd`` (one file) or ``.nhdr`` (header + data file).
    dtype : str
        Voxel type, written little-endian; rounding and range as in :func:`write_mhd`.
    encoding : {'raw', 'gzip'}
        Data encoding.

    Returns
    -------
    Path
        ``path``: the ``.nrrd``, or the ``.nhdr`` header (each file written atomically).

    Raises
    ------
    ValueError
        For an unknown dtype or encoding, or values the dtype cannot hold.

    Examples
    --------
    See :func:`read_nrrd`.
    """
    path = Path(path)
    npdt = np.dtype(dtype).newbyteorder("<")
    if npdt.str[1:] not in _NP_TO_NRRD:
        raise ValueError(f"dtype={dtype!r}, expected one of {sorted(_NP_TO_NRRD.values())}")
    if encoding not in ("raw", "gzip"):
        raise ValueError(f"encoding={encoding!r}, expected 'raw' or 'gzip'")
    arr, channels = _stack(timestep)
    blob = _cast(arr, npdt, path).tobytes()
    if encoding == "gzip":
        blob = gzip.compress(blob, 6, mtime=0)
    g = timestep.grid
    sx, sy, sz = g.spacing
    dims = " ".join(str(v) for v in g.dims)
    lines = ["NRRD0004", "# written by volpipe", f"type: {_NP_TO_NRRD[npdt.str[1:]]}",
             f"dimension: {4 if channels > 1 else 3}", "space: 3D-right-handed",
             f"sizes: {channels} {dims}" if channels > 1 else f"sizes: {dims}",
             "space directions: " + ("none " if channels > 1 else "")
             + f"({sx!r},0,0) (0,{sy!r},0) (0,0,{sz!r})",
             "kinds: " + ("vector " if channels > 1 else "") + "domain domain domain",
             "endian: little", f"encoding: {encoding}",
             "space origin: (" + ",".join(repr(v) for v in g.origin) + ")"]
    if path.suffix.lower() == ".nhdr":
        dname = path.with_suffix(".raw.gz" if encoding == "gzip" else ".raw").name
        lines.append(f"data file: {dname}")
        atomic_write_bytes(path.parent / dname, blob)
        atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    else:
        atomic_write_bytes(path, ("\n".join(lines) + "\n\n").encode(), blob)
    return path


# ----------------------------------------------------------------------------- name_WxHxD_dtype.raw

def read_raw(path: str | os.PathLike, *, fields=None, dims=None, dtype=None,
             spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0)) -> Timestep:
    """Read a headerless little-endian raw volume.

    ``dims`` (x, y, z) and ``dtype`` come from a ``name_WxHxD_dtype.raw`` file
    name unless given. Spacing is unit unless given.

    Parameters
    ----------
    path : path-like
        The raw file.
    fields : sequence of str, optional
        The one field is named after the file's ``name`` part.
    dims : (nx, ny, nz), optional
        Points per axis (default: from the file name).
    dtype : str, optional
        One of ``RAW_DTYPES`` (default: from the file name).
    spacing, origin : (x, y, z)
        Grid spacing and origin, world units.

    Returns
    -------
    Timestep

    Raises
    ------
    FileNotFoundError, FormatError, KeyError
        Missing file; a name that does not follow the pattern or a size that does not
        match dims × dtype; an unknown field.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from volpipe import Grid, Timestep, Volume
    >>> g = Grid((4, 3, 2))
    >>> p = write_raw(Timestep({"f": Volume(np.zeros(g.shape), g, name="f")}), tempfile.mkdtemp(), "pig")
    >>> p.name, read_raw(p).grid.dims
    ('pig_4x3x2_float32.raw', (4, 3, 2))
    """
    path = Path(path)
    require_file(path)
    if dims is None or dtype is None:
        m = RAW_NAME_RE.match(path.name)
        if not m:
            raise FormatError(f"{path}: name does not follow name_WxHxD_dtype.raw (dtype one of "
                              f"{', '.join(RAW_DTYPES)}), e.g. skull_256x256x256_uint8.raw")
        dims = dims or (int(m["x"]), int(m["y"]), int(m["z"]))
        dtype = dtype or m["dtype"].lower()
    npdt = np.dtype(dtype).newbyteorder("<")
    _check_size(path, path.stat().st_size, dims, 1, npdt, "file")
    arr = np.fromfile(path, dtype=npdt).reshape(dims[2], dims[1], dims[0], 1)
    return _timestep(arr, Grid(tuple(dims), tuple(origin), tuple(spacing)), path, fields, 1)


def write_raw(timestep: Timestep, directory: str | os.PathLike, name: str, *,
              dtype: str = "float32") -> Path:
    """Write the single field of ``timestep`` as ``<directory>/<name>_WxHxD_<dtype>.raw``.

    Parameters
    ----------
    timestep : Timestep
        Exactly one field.
    directory : path-like
        Where the file goes.
    name : str
        The file name's first part.
    dtype : str
        One of ``RAW_DTYPES``;
        integer types round, and values outside their range or not finite are a
        ValueError.

    Returns
    -------
    Path
        The file written (atomically).

    Raises
    ------
    ValueError
        For several fields, an unknown dtype, or values the dtype cannot hold.

    Examples
    --------
    See :func:`read_raw`.
    """
    if len(timestep.names) != 1:
        raise ValueError(f"raw files hold one field, got {timestep.names}")
    if dtype not in RAW_DTYPES:
        raise ValueError(f"dtype={dtype!r}, expected one of {RAW_DTYPES}")
    nx, ny, nz = timestep.grid.dims
    path = Path(directory) / f"{name}_{nx}x{ny}x{nz}_{dtype}.raw"
    vol = timestep[timestep.names[0]]
    atomic_write_bytes(path, _cast(vol.data, np.dtype(dtype), path))
    return path


# ----------------------------------------------------------------------------- .dat

def read_dat(path: str | os.PathLike, *, fields=None) -> Timestep:
    """Read a ``.dat`` volume: uint16 dims (x, y, z), then uint16 voxels, little-endian.

    Parameters
    ----------
    path : path-like
        The file.
    fields : sequence of str, optional
        The one field is ``scalar``.

    Returns
    -------
    Timestep
        One float32 field of shape ``(nz, ny, nx)``, unit spacing.

    Raises
    ------
    FileNotFoundError, FormatError, KeyError
        Missing file; a header or size that does not match; an unknown field.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from volpipe import Grid, Timestep, Volume
    >>> g = Grid((4, 3, 2))
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "v.dat"
    >>> _ = write_dat(Timestep({"f": Volume(np.full(g.shape, 7.0), g, name="f")}), p)
    >>> float(read_dat(p)["scalar"].data.max())
    7.0
    """
    path = Path(path)
    require_file(path)
    size = path.stat().st_size
    if size < 6:
        raise FormatError(f"{path}: {size} bytes, expected at least the 6-byte uint16 dims header")
    dims = [int(v) for v in np.fromfile(path, dtype="<u2", count=3)]
    if any(d < 1 for d in dims):
        raise FormatError(f"{path}: header dims {dims}, expected each >= 1")
    _check_size(path, size - 6, dims, 1, np.dtype("<u2"), "voxel data (after the 6-byte header)")
    arr = np.fromfile(path, dtype="<u2", offset=6).reshape(dims[2], dims[1], dims[0], 1)
    return _timestep(arr, Grid(tuple(dims)), path, fields, 1)


def write_dat(timestep: Timestep, path: str | os.PathLike) -> Path:
    """Write the single field of ``timestep`` as a ``.dat`` (uint16) volume.

    Parameters
    ----------
    timestep : Timestep
        Exactly one field; values are rounded to uint16 (outside [0, 65535] or not
        finite: ValueError).
    path : path-like
        The file (written atomically).

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        For several fields, dims above 65535, or values outside uint16.

    Examples
    --------
    See :func:`read_dat`.
    """
    if len(timestep.names) != 1:
        raise ValueError(f".dat files hold one field, got {timestep.names}")
    dims = timestep.grid.dims
    if max(dims) > 65535:
        raise ValueError(f"{path}: dims {dims} do not fit uint16")
    data = _cast(timestep[timestep.names[0]].data, np.dtype("u2"), path)
    atomic_write_bytes(path, np.array(dims, dtype="<u2"), data)
    return Path(path)
