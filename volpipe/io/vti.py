"""VTK XML ImageData (``.vti``): the format of the SciVis 2018 contest timesteps.

The reader parses the XML header itself and decodes only the point-data arrays
asked for: a contest file is ~0.25 GB with eleven arrays and a scene usually
needs two. With appended raw data (what VTK and the contest write) it seeks to
each requested array, so the others are never read from disk.

Supported: ``format`` appended (raw or base64 encoding), inline ``binary``
(base64) and ``ascii``; ``compressor`` none, ``vtkZLibDataCompressor`` and
``vtkLZMADataCompressor``; ``header_type`` UInt32 or UInt64; either byte order;
one ``Piece``.

The writer writes what VTK's ``vtkXMLImageDataWriter`` writes by default:
appended raw data, UInt64 headers, zlib in 32 KiB blocks.
"""
from __future__ import annotations

import base64
import binascii
import lzma
import os
import re
import warnings
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Mapping

import numpy as np

from ..volume import Grid, Timestep, Volume
from ._common import (CONTEST_UNITS, NON_FIELD_ARRAYS, FormatError, atomic_path,
                      require_file, run_from_path, select_names, timestep_from_name)

__all__ = ["read_vti", "write_vti", "scan_vti", "VtiHeader", "VtiArray"]

_VTK_TYPES = {
    "Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "Int32": "i4",
    "UInt32": "u4", "Int64": "i8", "UInt64": "u8", "Float32": "f4", "Float64": "f8",
    "Char": "i1",
}
_NP_TO_VTK = {np.dtype(v).newbyteorder("<").str: k for k, v in _VTK_TYPES.items() if k != "Char"}
_BLOCK = 1 << 15  # VTK's default compression block size (32 KiB)
_WORKERS = min(8, os.cpu_count() or 1)
_HEAD_CHUNK = 1 << 20  # read size while looking for the end of the XML header
# Most bytes one compressed byte can stand for (deflate's limit is 1032:1; LZMA reaches
# ~6300:1 on constant data): a header claiming more is refused before allocating.
_MAX_RATIO = {"vtkZLibDataCompressor": 1032, "vtkLZMADataCompressor": 10_000}


@dataclass(frozen=True)
class VtiArray:
    """Where one point-data array lives in a ``.vti`` file.

    Attributes
    ----------
    name : str
        The ``DataArray`` name.
    dtype : numpy.dtype
        Element type, in the file's byte order.
    components : int
        ``NumberOfComponents`` (1 for a scalar field).
    format : str
        ``"appended"``, ``"binary"`` (base64 inline) or ``"ascii"``.
    offset : int or None
        Byte (raw) or character (base64) offset into the appended block.
    text : str or None
        Inline content for ``"binary"`` / ``"ascii"``.
    """

    name: str
    dtype: np.dtype
    components: int
    format: str          # "appended", "binary" or "ascii"
    offset: int | None   # byte (raw) or character (base64) offset into the appended block
    text: str | None     # inline content for "binary"/"ascii"


@dataclass(frozen=True)
class VtiHeader:
    """The parsed XML header of a ``.vti`` file (no array data).

    Attributes
    ----------
    path : Path
        The file.
    grid : Grid
        Dims, origin and spacing (x, y, z; world units).
    byte_order : str
        ``"<"`` or ``">"``.
    header_dtype : numpy.dtype
        Integer type of the block-size headers (``UInt32`` or ``UInt64``).
    compressor : str or None
        ``vtkZLibDataCompressor``, ``vtkLZMADataCompressor``, ... or ``None``.
    arrays : dict of str to VtiArray
        The point-data arrays by name, in file order.
    appended_encoding : str or None
        ``"raw"`` or ``"base64"`` for an ``AppendedData`` block.
    appended_start : int or None
        File byte offset of the first byte after the block's ``_``.
    time : float or None
        FieldData ``TimeValue`` (ascii), where the file has one.
    """

    path: Path
    grid: Grid
    byte_order: str                 # "<" or ">"
    header_dtype: np.dtype
    compressor: str | None
    arrays: dict[str, VtiArray] = field(default_factory=dict)
    appended_encoding: str | None = None
    appended_start: int | None = None   # file byte offset of the first byte after "_"
    time: float | None = None           # FieldData TimeValue (ascii), where the file has one

    @property
    def scalar_names(self) -> list[str]:
        """Scalar point arrays that are fields (not VTK's mask/ghost bookkeeping)."""
        return [n for n, a in self.arrays.items() if n not in NON_FIELD_ARRAYS and a.components == 1]

    @property
    def field_names(self) -> list[str]:
        """The fields a reader may ask for: scalar arrays, and for each array of ``k`` > 1
        components ``name[0]`` ... ``name[k-1]`` and its magnitude ``name[mag]``."""
        out = []
        for n, a in self.arrays.items():
            if n in NON_FIELD_ARRAYS:
                continue
            out += [n] if a.components == 1 else _component_names(n, a.components)
        return out


# ----------------------------------------------------------------------------- reading

_COMPONENT = re.compile(r"^(?P<base>.+)\[(?P<which>\d+|mag)\]$")


def _component_names(name: str, k: int) -> list[str]:
    """Field names of a ``k``-component array: ``name[0]`` ... ``name[k-1]``, ``name[mag]``."""
    return [f"{name}[{i}]" for i in range(k)] + [f"{name}[mag]"]


def _split_component(field: str) -> tuple[str, int | str | None]:
    """``"vel[1]"`` → ``("vel", 1)``, ``"vel[mag]"`` → ``("vel", "mag")``, ``"v02"`` → ``("v02", None)``."""
    m = _COMPONENT.match(field)
    if not m:
        return field, None
    w = m["which"]
    return m["base"], (w if w == "mag" else int(w))

def _read_head(path: Path) -> tuple[bytes, int | None]:
    """The XML text before the appended data, and the file offset just after '_'.

    Without appended data (inline arrays) this is the whole file.
    """
    with open(path, "rb") as fh:
        start = fh.read(256)
        if not start.lstrip().startswith(b"<"):
            raise FormatError(f"{path}: not a VTK XML file (file starts with {start[:40]!r}, "
                              f"expected '<?xml' or '<VTKFile')")
        head = bytearray(start)
        searched = 0
        while True:
            chunk = fh.read(_HEAD_CHUNK)
            head += chunk
            # Search only the new bytes (with an overlap for a tag split across reads).
            i = head.find(b"<AppendedData", max(0, searched - 16))
            if i >= 0:
                j = head.find(b">", i)
                k = head.find(b"_", j) if j >= 0 else -1
                if k >= 0:
                    return bytes(head[:k + 1]), k + 1
            else:
                searched = len(head)
            if not chunk:
                return bytes(head), None


def scan_vti(path: str | os.PathLike) -> VtiHeader:
    """Parse the header of a ``.vti`` file: grid, arrays and their location.

    Parameters
    ----------
    path : path-like
        The file; only the XML before the appended data is read.

    Returns
    -------
    VtiHeader

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    FormatError
        When the file is not VTK XML ImageData or its header is malformed.
    """
    path = Path(path)
    require_file(path)
    head, appended_start = _read_head(path)
    if appended_start is not None:
        k = head.rfind(b"<AppendedData")
        xml_text = head[:k] + b"</VTKFile>"
        app_tag = head[k:head.find(b">", k) + 1]
    else:
        xml_text, app_tag = head, None
    try:
        root = ET.fromstring(xml_text)
    except ET.ParseError as exc:
        start = head[:40]
        raise FormatError(f"{path}: not a VTK XML file (XML parse error: {exc}; "
                          f"file starts with {start!r})") from None
    if root.tag != "VTKFile":
        raise FormatError(f"{path}: root element is <{root.tag}>, expected <VTKFile>")
    vtype = root.get("type")
    if vtype != "ImageData":
        raise FormatError(f"{path}: VTKFile type is {vtype!r}, expected 'ImageData'")
    order = root.get("byte_order", "LittleEndian")
    if order not in ("LittleEndian", "BigEndian"):
        raise FormatError(f"{path}: byte_order {order!r}, expected LittleEndian or BigEndian")
    bo = "<" if order == "LittleEndian" else ">"
    htype = root.get("header_type", "UInt32")
    if htype not in ("UInt32", "UInt64"):
        raise FormatError(f"{path}: header_type {htype!r}, expected UInt32 or UInt64")
    hdt = np.dtype(_VTK_TYPES[htype]).newbyteorder(bo)
    compressor = root.get("compressor") or None
    if compressor not in (None, "vtkZLibDataCompressor", "vtkLZMADataCompressor"):
        raise FormatError(f"{path}: compressor {compressor!r} is not supported "
                          f"(supported: none, vtkZLibDataCompressor, vtkLZMADataCompressor)")

    img = root.find("ImageData")
    if img is None:
        raise FormatError(f"{path}: no <ImageData> element")
    pieces = img.findall("Piece")
    if len(pieces) != 1:
        raise FormatError(f"{path}: {len(pieces)} <Piece> elements, expected exactly 1")
    piece = pieces[0]

    def numbers(elem, key, n, conv, default=None):
        text = elem.get(key)
        if text is None:
            if default is not None:
                return default
            raise FormatError(f"{path}: <{elem.tag}> has no {key} attribute")
        try:
            vals = [conv(v) for v in text.split()]
        except ValueError:
            vals = []
        if len(vals) != n or not all(np.isfinite(vals)):
            raise FormatError(f"{path}: <{elem.tag}> {key}={text!r}, expected {n} finite numbers")
        return vals

    ext = numbers(piece, "Extent", 6, int, default=numbers(img, "WholeExtent", 6, int))
    origin = numbers(img, "Origin", 3, float, default=[0.0, 0.0, 0.0])
    spacing = numbers(img, "Spacing", 3, float, default=[1.0, 1.0, 1.0])
    direction = numbers(img, "Direction", 9, float, default=[1, 0, 0, 0, 1, 0, 0, 0, 1])
    if not np.allclose(direction, [1, 0, 0, 0, 1, 0, 0, 0, 1]):
        raise FormatError(f"{path}: Direction={direction} is not the identity; only "
                          f"axis-aligned grids are supported")
    if any(s <= 0 for s in spacing):
        raise FormatError(f"{path}: <ImageData> Spacing={img.get('Spacing')!r}, expected three "
                          "finite numbers > 0")
    dims = tuple(ext[2 * i + 1] - ext[2 * i] + 1 for i in range(3))
    if any(d < 1 for d in dims):
        raise FormatError(f"{path}: Extent {ext} gives dims {dims}, expected each >= 1")
    org = tuple(origin[i] + ext[2 * i] * spacing[i] for i in range(3))
    try:
        grid = Grid(dims, org, spacing)
    except ValueError as exc:
        raise FormatError(f"{path}: {exc}") from None

    arrays: dict[str, VtiArray] = {}
    pd = piece.find("PointData")
    for da in (pd.findall("DataArray") if pd is not None else []):
        name = da.get("Name")
        tname = da.get("type")
        if name is None or tname not in _VTK_TYPES:
            raise FormatError(f"{path}: DataArray Name={name!r} type={tname!r}; expected a name "
                              f"and one of {sorted(_VTK_TYPES)}")
        fmt = da.get("format", "ascii")
        if fmt not in ("appended", "binary", "ascii"):
            raise FormatError(f"{path}: DataArray {name!r} format={fmt!r}, expected appended, "
                              f"binary or ascii")
        try:
            ncomp = int(da.get("NumberOfComponents", "1"))
            offset = int(da.get("offset")) if fmt == "appended" else None
        except (TypeError, ValueError):
            raise FormatError(f"{path}: DataArray {name!r} has a bad NumberOfComponents or "
                              f"offset ({da.attrib})") from None
        if fmt == "appended" and appended_start is None:
            raise FormatError(f"{path}: DataArray {name!r} is appended but the file has no "
                              f"<AppendedData> section (truncated?)")
        arrays[name] = VtiArray(name, np.dtype(_VTK_TYPES[tname]).newbyteorder(bo), ncomp, fmt,
                                offset, None if fmt == "appended" else (da.text or ""))
    enc = None
    if app_tag is not None:
        m = re.search(rb'encoding="(\w+)"', app_tag)
        enc = m.group(1).decode() if m else "raw"
        if enc not in ("raw", "base64"):
            raise FormatError(f"{path}: AppendedData encoding={enc!r}, expected raw or base64")
    return VtiHeader(path, grid, bo, hdt, compressor, arrays, enc, appended_start,
                     _time_value(img))


def _time_value(img) -> float | None:
    """The simulation time of ``<ImageData><FieldData>``'s ``TimeValue`` (or ``TIME``)
    array when stored as ascii (what ParaView writes for a time series); else None."""
    fd = img.find("FieldData")
    for da in (fd.findall("DataArray") if fd is not None else []):
        if da.get("Name") in ("TimeValue", "TIME") and da.get("format", "ascii") == "ascii":
            try:
                return float((da.text or "").split()[0])
            except (IndexError, ValueError):
                return None
    return None


def _decompress(hdr: VtiHeader, block, name: str, size: int) -> bytes:
    try:  # never more than one byte past the block's size (a bomb stops there)
        if hdr.compressor == "vtkZLibDataCompressor":
            return zlib.decompressobj().decompress(block, size + 1)
        return lzma.LZMADecompressor().decompress(block, max_length=size + 1)
    except (zlib.error, lzma.LZMAError) as exc:
        raise FormatError(f"{hdr.path}: array {name!r}: corrupt {hdr.compressor} data ({exc})") from None


class _Source:
    """Byte access to one array's encoded stream (raw file bytes or base64 text)."""

    def __init__(self, hdr: VtiHeader, arr: VtiArray, fh):
        self.hdr, self.arr, self.fh = hdr, arr, fh
        self.b64 = arr.format == "binary" or hdr.appended_encoding == "base64"
        if arr.format == "binary":
            self.text = "".join(arr.text.split()).encode()
            self.pos = 0
        else:
            self.text = None
            self.pos = hdr.appended_start + arr.offset
        self.size = len(self.text) if self.text is not None else os.fstat(fh.fileno()).st_size

    def _text(self, n: int) -> bytes:
        left = max(0, self.size - self.pos)
        if n > left:  # check before reading: a crafted header may claim petabytes
            where = "inline text" if self.text is not None else "file"
            raise FormatError(f"{self.hdr.path}: array {self.arr.name!r}: {where} ends after "
                              f"{left} of {n} bytes the header claims (at offset {self.pos}); "
                              "expected a whole file whose header matches its data (truncated "
                              "or crafted file)")
        if self.text is not None:
            out = self.text[self.pos:self.pos + n]
        else:
            self.fh.seek(self.pos)
            out = self.fh.read(n)
        if len(out) < n:
            raise FormatError(f"{self.hdr.path}: array {self.arr.name!r}: file ends after "
                              f"{len(out)} of {n} bytes (truncated file)")
        self.pos += n
        return out

    def take(self, nbytes: int) -> bytes:
        """The next ``nbytes`` decoded bytes; base64 groups are decoded separately
        because VTK encodes the header and the data as separate base64 runs."""
        if not self.b64:
            return self._text(nbytes)
        nchars = 4 * ((nbytes + 2) // 3)
        start = self.pos
        try:
            out = base64.b64decode(self._text(nchars), validate=True)[:nbytes]
        except binascii.Error as exc:
            out, why = b"", str(exc)
        else:
            why = f"decodes to {len(out)} bytes"
        if len(out) != nbytes:
            raise FormatError(f"{self.hdr.path}: array {self.arr.name!r}: bad base64 data at "
                              f"character {start} ({why}); expected {nchars} base64 characters "
                              f"(A-Z, a-z, 0-9, +, /, =) holding {nbytes} bytes")
        return out

    def peek_back(self, n: int) -> bytes:
        """The last ``n`` encoded bytes consumed."""
        if self.text is not None:
            return self.text[self.pos - n:self.pos]
        self.fh.seek(self.pos - n)
        return self.fh.read(n)


def _size_msg(hdr: VtiHeader, arr: VtiArray, found: int) -> str:
    g = hdr.grid
    return (f"{hdr.path}: array {arr.name!r} holds {found} bytes, expected "
            f"{g.n_points * arr.components * arr.dtype.itemsize} = {g.n_points} points (dims "
            f"{g.dims}) x {arr.components} component(s) x {arr.dtype.itemsize} bytes "
            f"({arr.dtype.name})")


def _decode_array(hdr: VtiHeader, arr: VtiArray, fh) -> np.ndarray:
    n_expected = hdr.grid.n_points * arr.components
    nbytes_expected = n_expected * arr.dtype.itemsize
    if arr.format == "ascii":
        try:
            vals = np.array(arr.text.split(), dtype=arr.dtype.newbyteorder("="))
        except ValueError as exc:
            raise FormatError(f"{hdr.path}: array {arr.name!r}: bad ascii data ({exc})") from None
        if vals.size != n_expected:
            raise FormatError(f"{hdr.path}: array {arr.name!r} has {vals.size} values, expected "
                              f"{n_expected} for dims {hdr.grid.dims} x {arr.components} components")
        return vals
    src = _Source(hdr, arr, fh)
    hs = hdr.header_dtype.itemsize
    if hdr.compressor is None:
        # Uncompressed: one header word (the byte count), then the data. With
        # base64, VTK encodes header and data either as two runs or as one.
        start = src.pos
        head = src.take(hs)
        count = int(np.frombuffer(head, hdr.header_dtype)[0])
        joint = src.b64 and src.pos > start and not src.peek_back(1) == b"="
        if count != nbytes_expected:
            raise FormatError(_size_msg(hdr, arr, count))
        if joint:
            src.pos = start
            data = src.take(hs + count)[hs:]
        else:
            data = src.take(count)
        return np.frombuffer(data, arr.dtype).copy()

    # Compressed: [nblocks, block size, last block size, compressed sizes...], then blocks.
    first = np.frombuffer(src.take(3 * hs), hdr.header_dtype).astype(np.int64)
    nblocks, bsize, last = (int(v) for v in first)
    # Check the sizes before trusting nblocks (a corrupt header could claim 2**60 blocks).
    usize = bsize * nblocks - (bsize - last if (last and nblocks) else 0)
    if usize != nbytes_expected or bsize <= 0 or not 0 <= last <= bsize:
        raise FormatError(_size_msg(hdr, arr, usize))
    if src.b64:
        # The whole header is one base64 run: re-read it with its true length.
        src.pos -= 4 * ((3 * hs + 2) // 3)
        words = np.frombuffer(src.take((3 + nblocks) * hs), hdr.header_dtype).astype(np.int64)
    else:
        words = np.concatenate([first, np.frombuffer(src.take(nblocks * hs), hdr.header_dtype)
                                .astype(np.int64)])
    csizes = words[3:]
    if (csizes < 0).any() or csizes.sum() > (1 << 40):
        raise FormatError(f"{hdr.path}: array {arr.name!r}: bad compressed block sizes")
    comp = memoryview(src.take(int(csizes.sum())))
    ratio = _MAX_RATIO[hdr.compressor]
    if usize > ratio * len(comp) + 1024 * nblocks:  # before allocating the output
        raise FormatError(f"{hdr.path}: array {arr.name!r}: the header claims {usize} bytes from "
                          f"{len(comp)} compressed bytes, more than {hdr.compressor} data can "
                          f"hold (at most {ratio}:1); expected a whole, uncrafted file")
    out = bytearray(usize)
    outv = memoryview(out)
    starts_c = np.concatenate([[0], np.cumsum(csizes)]).tolist()

    def inflate(i: int) -> None:
        want = last if (i == nblocks - 1 and last) else bsize
        block = _decompress(hdr, comp[starts_c[i]:starts_c[i + 1]], arr.name, want)
        if len(block) != want:
            raise FormatError(f"{hdr.path}: array {arr.name!r}: block {i} decompresses to "
                              f"{len(block)} bytes, expected {want}")
        outv[i * bsize:i * bsize + want] = block

    _parallel(inflate, nblocks)
    return np.frombuffer(out, arr.dtype)


def _parallel(fn, n: int) -> None:
    """Run ``fn(0) ... fn(n-1)`` on a few threads (zlib and lzma release the GIL)."""
    workers = min(_WORKERS, n // 4)
    if workers < 2:
        for i in range(n):
            fn(i)
        return
    from concurrent.futures import ThreadPoolExecutor

    def run(chunk: range) -> None:
        for i in chunk:
            fn(i)
    step = -(-n // workers)
    with ThreadPoolExecutor(workers) as pool:
        for fut in [pool.submit(run, range(k, min(k + step, n))) for k in range(0, n, step)]:
            fut.result()  # re-raises the first error


def read_vti(path: str | os.PathLike, *, fields=None,
             mask: Literal["ignore", "nan"] = "ignore") -> Timestep:
    """Read point-data fields of a VTK XML ImageData file.

    Parameters
    ----------
    path : path-like
        A ``.vti`` file. The timestep id is taken from a ``..._NNNNN.vti`` name
        and the run from a parent directory named like a contest run (``yA31``).
    fields : sequence of str or str, optional
        Names of the point arrays to read (a comma-separated string is accepted).
        Only these are decoded. Default: every scalar array except
        ``vtkValidPointMask`` and ``vtkGhostType``.
    mask : {"ignore", "nan"}
        ``"nan"``: points where ``vtkValidPointMask`` is 0 become NaN in every
        field read (an error if the file has no mask). ``"ignore"``: the mask
        is not read.

    Returns
    -------
    Timestep
        Fields as float32 arrays of shape ``(nz, ny, nx)``.

    Raises
    ------
    FormatError
        Malformed, truncated or corrupt file, or data size not matching the dims.
    KeyError
        A requested array is missing (the message lists the arrays present).
    """
    if mask not in ("ignore", "nan"):
        raise ValueError(f"mask={mask!r}, expected 'ignore' or 'nan'")
    hdr = scan_vti(path)
    if fields is None:
        names = hdr.scalar_names
        skipped = [n for n, a in hdr.arrays.items() if a.components != 1 and n not in NON_FIELD_ARRAYS]
        if skipped:
            warnings.warn(f"{hdr.path}: skipping multi-component arrays {skipped} (ask for "
                          f"{skipped[0]}[0] ... or {skipped[0]}[mag] to read one)", stacklevel=2)
        if not names:
            raise FormatError(f"{hdr.path}: no scalar point-data fields (arrays: {list(hdr.arrays)})")
    else:
        names = select_names(hdr.field_names + [n for n in NON_FIELD_ARRAYS if n in hdr.arrays],
                             fields, path=hdr.path)
    shape = hdr.grid.shape
    vols: dict[str, Volume] = {}
    with open(hdr.path, "rb") as fh:
        valid = None
        if mask == "nan":
            if "vtkValidPointMask" not in hdr.arrays:
                raise KeyError(f"{hdr.path}: mask='nan' needs a vtkValidPointMask array; the file "
                               f"has {list(hdr.arrays)}")
            valid = _decode_array(hdr, hdr.arrays["vtkValidPointMask"], fh).reshape(shape) != 0
        decoded: dict[str, np.ndarray] = {}  # a vector array is decoded once for its parts
        for name in names:
            base, which = _split_component(name) if name not in hdr.arrays else (name, None)
            arr = hdr.arrays[base]
            if base not in decoded:
                decoded[base] = _decode_array(hdr, arr, fh).reshape(-1, arr.components)
            raw = decoded[base]
            if which is None:
                data = raw[:, 0]
            elif which == "mag":
                data = np.sqrt(np.einsum("ij,ij->i", raw, raw, dtype=np.float64))
            else:
                data = raw[:, which]
            data = np.ascontiguousarray(data.reshape(shape), dtype=np.float32)
            if valid is not None:
                data[~valid] = np.nan
            vols[name] = Volume(data, hdr.grid, name=name, units=CONTEST_UNITS.get(name, ""),
                                source=str(hdr.path))
    return Timestep(vols, timestep=timestep_from_name(hdr.path), run=run_from_path(hdr.path),
                    source=str(hdr.path), time=hdr.time)


# ----------------------------------------------------------------------------- writing

def _encode(data: np.ndarray, compress: bool, level: int) -> bytes:
    raw = memoryview(np.ascontiguousarray(data).reshape(-1).view(np.uint8))
    n = len(raw)
    if not compress:
        return np.uint64(n).tobytes() + bytes(raw)
    nblocks = (n + _BLOCK - 1) // _BLOCK
    blocks: list[bytes] = [b""] * nblocks

    def deflate(i: int) -> None:
        blocks[i] = zlib.compress(raw[i * _BLOCK:(i + 1) * _BLOCK], level)

    _parallel(deflate, nblocks)
    header = np.array([nblocks, _BLOCK, n % _BLOCK] + [len(b) for b in blocks], dtype="<u8")
    return header.tobytes() + b"".join(blocks)


def write_vti(timestep: Timestep, path: str | os.PathLike, *, compress: bool = True,
              level: int = 6, extra: Mapping[str, np.ndarray] | None = None) -> Path:
    """Write a timestep as VTK XML ImageData with point-data arrays.

    Parameters
    ----------
    timestep : Timestep
        Fields to write (float32, ``[z, y, x]``), in their order.
    path : path-like
        Output ``.vti`` file, written to a temporary name and renamed when complete.
    compress : bool
        zlib-compress the arrays in 32 KiB blocks, as VTK and the contest do.
    level : int
        zlib level (1 fastest ... 9 smallest).
    extra : mapping of str to ndarray, optional
        Additional point arrays written with their own dtype, e.g.
        ``{"vtkValidPointMask": mask.astype(np.uint8)}``; each shape ``(nz, ny, nx)``.

    Returns
    -------
    Path
        The written file.
    """
    path = Path(path)
    grid = timestep.grid
    arrays: list[tuple[str, np.ndarray]] = [(n, v.data) for n, v in timestep.fields.items()]
    for name, arr in (extra or {}).items():
        arr = np.asarray(arr)
        if arr.shape != grid.shape:
            raise ValueError(f"extra array {name!r} has shape {arr.shape}, expected {grid.shape}")
        arrays.append((name, arr))
    nx, ny, nz = grid.dims
    ext = f"0 {nx - 1} 0 {ny - 1} 0 {nz - 1}"
    fmt = " ".join(repr(float(v)) for v in grid.origin), " ".join(repr(float(v)) for v in grid.spacing)
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64"'
             + (' compressor="vtkZLibDataCompressor"' if compress else "") + ">",
             f'  <ImageData WholeExtent="{ext}" Origin="{fmt[0]}" Spacing="{fmt[1]}" '
             f'Direction="1 0 0 0 1 0 0 0 1">']
    if timestep.time is not None:  # ParaView's time series convention
        lines += ["  <FieldData>",
                  f'    <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" '
                  f'format="ascii">{float(timestep.time)!r}</DataArray>', "  </FieldData>"]
    lines += [f'  <Piece Extent="{ext}">',
             f'    <PointData Scalars="{arrays[0][0]}">']
    blobs, offset = [], 0
    for name, arr in arrays:
        le = arr.dtype.newbyteorder("<")
        tname = _NP_TO_VTK.get(le.str)
        if tname is None:
            raise ValueError(f"array {name!r}: dtype {arr.dtype} has no VTK type")
        arr = arr.astype(le, copy=False)
        fin = arr[np.isfinite(arr)] if arr.dtype.kind == "f" else arr
        rng = (f' RangeMin="{float(fin.min())!r}" RangeMax="{float(fin.max())!r}"'
               if fin.size else "")
        lines.append(f'      <DataArray type="{tname}" Name="{name}" format="appended"{rng} '
                     f'offset="{offset}"/>')
        blob = _encode(arr, compress, level)
        blobs.append(blob)
        offset += len(blob)
    lines += ["    </PointData>", "    <CellData>", "    </CellData>", "  </Piece>",
              "  </ImageData>", '  <AppendedData encoding="raw">', "   _"]
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write("\n".join(lines).encode())
        for blob in blobs:
            fh.write(blob)
        fh.write(b"\n  </AppendedData>\n</VTKFile>\n")
    return path
