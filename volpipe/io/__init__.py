"""Readers and writers of volume data, and the volume store.

:func:`read` and :func:`write` dispatch on the path:

==========================  ===========================  ==========================
path                        format                       fields
==========================  ===========================  ==========================
``*.vti``                   VTK XML ImageData            its point arrays
``*.fld``                   AVS field                    ``scalar`` (or labels)
``*.mhd`` / ``*.mha``       MetaImage                    ``scalar`` (or ``c0``...)
``*.nhdr`` / ``*.nrrd``     NRRD                         ``scalar`` (or ``c0``...)
``name_WxHxD_dtype.raw``    headerless raw               ``scalar``
``*.dat``                   uint16 dims + uint16 voxels  ``scalar``
a directory                 volume store entry           as stored
==========================  ===========================  ==========================

Image files (PNG/EXR) live in :mod:`volpipe.io.images`.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..volume import Timestep
from ._common import FormatError, require_file
from .fld import read_fld, write_fld
from .raw import (RAW_NAME_RE, read_dat, read_mhd, read_nrrd, read_raw, write_dat, write_mhd,
                  write_nrrd, write_raw)
from .store import field_stats, is_store_entry, read_store, store_entry_path, write_store
from .vti import read_vti, scan_vti, write_vti

__all__ = ["read", "write", "read_vti", "write_vti", "scan_vti", "read_fld", "write_fld",
           "read_mhd", "write_mhd", "read_nrrd", "write_nrrd", "read_raw", "write_raw",
           "read_dat", "write_dat", "read_store", "write_store", "field_stats",
           "is_store_entry", "store_entry_path", "detect_format", "field_names", "FormatError",
           "SUPPORTED"]

SUPPORTED = (".vti (VTK XML ImageData)", ".fld (AVS field)", ".mhd/.mha (MetaImage)",
             ".nhdr/.nrrd (NRRD)", "name_WxHxD_dtype.raw (raw by name)",
             ".dat (uint16 dims + voxels)", "a volume store entry directory")

_READERS = {".vti": read_vti, ".fld": read_fld, ".mhd": read_mhd, ".mha": read_mhd,
            ".nhdr": read_nrrd, ".nrrd": read_nrrd, ".dat": read_dat}


_FORMATS = {".vti": "vti", ".fld": "fld", ".mhd": "mhd", ".mha": "mha", ".nhdr": "nhdr",
            ".nrrd": "nrrd", ".dat": "dat"}


def detect_format(path: str | os.PathLike) -> str:
    """The format :func:`read` would use: ``"vti"``, ``"fld"``, ``"mhd"``, ``"mha"``,
    ``"nhdr"``, ``"nrrd"``, ``"raw"``, ``"dat"`` or ``"store"``; raises for others.

    Parameters
    ----------
    path : path-like
        A volume file or store entry directory (only its name is looked at for files).

    Returns
    -------
    str

    Raises
    ------
    FormatError
        For a suffix no reader handles (the message lists the supported ones).

    Examples
    --------
    >>> detect_format("run/pv_insitu_300x300x300_04566.vti"), detect_format("pig8.fld")
    ('vti', 'fld')
    """
    path = Path(path)
    if path.is_dir():
        return "store"
    suffix = path.suffix.lower()
    if suffix in _FORMATS:
        return _FORMATS[suffix]
    if suffix == ".raw" and RAW_NAME_RE.match(path.name):
        return "raw"
    raise FormatError(f"{path}: unknown format {suffix or '(no suffix)'!r}; supported: "
                      f"{', '.join(SUPPORTED)}")


def field_names(path: str | os.PathLike) -> list[str] | None:
    """The fields of a ``.vti`` file or store entry, read from the header only.

    Parameters
    ----------
    path : path-like
        A ``.vti`` file, a store entry directory, or another volume file.

    Returns
    -------
    list of str or None
        Field names in file order (for a ``k``-component ``.vti`` array ``name[0]`` ...
        ``name[k-1]`` and ``name[mag]``); ``None`` for the other formats (read them to find
        out).

    Raises
    ------
    FormatError
        For a malformed ``.vti`` header or store index.
    """
    path = Path(path)
    if path.is_dir():
        from .store import load_index
        return load_index(path)["fields"]
    if path.suffix.lower() == ".vti":
        return scan_vti(path).field_names
    return None


def read(path: str | os.PathLike, *, fields=None) -> Timestep:
    """Read a volume file or store entry, choosing the reader by the path.

    Parameters
    ----------
    path : path-like
        A file in one of :data:`SUPPORTED` formats, or a store entry directory.
    fields : sequence of str or comma-separated str, optional
        Only these fields are read (for ``.vti`` and the store the others are
        never decoded). Single-field formats name their field ``"scalar"``.

    Returns
    -------
    Timestep
        The fields as :class:`~volpipe.volume.Volume` arrays of shape ``(nz, ny, nx)`` on
        one :class:`~volpipe.volume.Grid` (origin and spacing in the file's world units).

    Raises
    ------
    FileNotFoundError, FormatError, KeyError
        Missing file, malformed file or unknown format (the message lists the
        supported ones), missing field (the message lists those present).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from volpipe import Grid, Timestep, Volume, read, write
    >>> g = Grid((4, 3, 2), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.vti"
    >>> _ = write(Timestep({"f": Volume(np.zeros(g.shape, np.float32), g, name="f")}), p)
    >>> read(p)["f"].data.shape
    (2, 3, 4)
    """
    path = Path(path)
    if path.is_dir():
        return read_store(path, fields=fields)
    if not path.exists():
        require_file(path)  # says why: missing, dangling link, symlink loop
    suffix = path.suffix.lower()
    if suffix in _READERS:
        return _READERS[suffix](path, fields=fields)
    if suffix == ".raw":
        if RAW_NAME_RE.match(path.name):
            return read_raw(path, fields=fields)
        for hdr in (path.with_suffix(".mhd"), path.with_suffix(".nhdr")):
            if hdr.is_file():
                raise FormatError(f"{path}: headerless raw data; read its header {hdr.name} instead")
        raise FormatError(f"{path}: a .raw file needs a header (.mhd, .nhdr) or a name like "
                          f"name_WxHxD_dtype.raw; supported formats: {', '.join(SUPPORTED)}")
    raise FormatError(f"{path}: unknown format {suffix or '(no suffix)'!r}; supported: "
                      f"{', '.join(SUPPORTED)}")


def write(timestep: Timestep, path: str | os.PathLike, **options) -> Path:
    """Write a timestep, choosing the writer by the path's suffix; atomically (a reader
    never sees a half-written file).

    Parameters
    ----------
    timestep : Timestep
        The fields to write (arrays of shape ``(nz, ny, nx)`` on one grid).
    path : path-like
        ``.vti``, ``.fld``, ``.mhd``/``.mha``, ``.nhdr``/``.nrrd``, ``.dat``,
        ``name_WxHxD_dtype.raw`` (dims must match), or a path without a suffix for a
        store entry.
    **options
        Passed to the writer (e.g. ``compress=False``).

    Returns
    -------
    Path
        The file (or store directory) written.

    Raises
    ------
    FormatError
        For a suffix no writer handles (the message lists the supported ones), a raw
        name that does not match the grid, or data the format cannot hold.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from volpipe import Grid, Timestep, Volume, write
    >>> g = Grid((2, 2, 2), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    >>> ts = Timestep({"f": Volume(np.ones(g.shape, np.float32), g, name="f")})
    >>> write(ts, pathlib.Path(tempfile.mkdtemp()) / "t.nrrd").suffix
    '.nrrd'
    """
    path = Path(path)
    suffix = path.suffix.lower()
    writers = {".vti": write_vti, ".fld": write_fld, ".mhd": write_mhd, ".mha": write_mhd,
               ".nhdr": write_nrrd, ".nrrd": write_nrrd, ".dat": write_dat}
    if suffix in writers:
        return Path(writers[suffix](timestep, path, **options))
    if suffix == ".raw":
        m = RAW_NAME_RE.match(path.name)
        dims = timestep.grid.dims
        if not m or (int(m["x"]), int(m["y"]), int(m["z"])) != dims:
            raise FormatError(f"{path}: a raw file must be named name_{dims[0]}x{dims[1]}x{dims[2]}"
                              f"_dtype.raw for this grid (dims {dims})")
        return write_raw(timestep, path.parent, m["name"], dtype=m["dtype"].lower(), **options)
    if suffix == "" or path.is_dir():
        return write_store(timestep, path, **options)
    raise FormatError(f"{path}: no writer for {suffix!r}; supported: .vti, .fld, .mhd, .mha, "
                      f".nhdr, .nrrd, .dat, name_WxHxD_dtype.raw, a store directory")
