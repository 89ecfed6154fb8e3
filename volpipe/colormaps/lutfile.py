"""Colour lookup-table files: rows of r, g, b (CSV or whitespace-separated text).

Rows are spaced evenly over the transfer function's range, first row at the bottom.
Blank lines and ``#`` comments are skipped, and a first line that is not numbers is a
header. Values are display (sRGB-encoded) colours either in 0–1 or in 0–255: with
``values="auto"`` a table whose largest value exceeds 1 is read as 0–255, otherwise as
0–1, and :attr:`LutFile.note` says which was chosen and why.
"""
from __future__ import annotations

import functools
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["LutFile", "LutFileError", "read_lut_file", "VALUE_RANGES", "LUT_SUFFIXES"]

VALUE_RANGES = ("auto", "0-1", "0-255")
LUT_SUFFIXES = (".csv", ".txt")


class LutFileError(ValueError):
    """A LUT file that cannot be read as rows of r, g, b (names the file and line)."""


@dataclass(frozen=True)
class LutFile:
    """A read LUT file.

    Attributes
    ----------
    srgb : numpy.ndarray, shape (n, 3), float64
        The rows as sRGB-encoded values in [0, 1], read-only; n >= 2.
    values : {"0-1", "0-255"}
        The range the file's numbers were read in.
    note : str
        Which range was chosen and why (for logs and the CLI).
    file : str
        The path read.
    """

    srgb: np.ndarray
    values: str          # "0-1" or "0-255"
    note: str
    file: str


@functools.lru_cache(maxsize=64)
def _read(path: str, values: str, mtime_ns: int, size: int) -> LutFile:
    rows, header = [], None
    for lineno, line in enumerate(Path(path).read_text(encoding="utf-8-sig").splitlines(), 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = [p for p in re.split(r"[,;\s]+", text) if p]
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            if not rows and header is None:
                header = text
                continue
            raise LutFileError(f"{path}: line {lineno}: not numbers (after the first line, which may be "
                               "a header); expected r, g, b") from None
        if len(nums) != 3:
            raise LutFileError(f"{path}: line {lineno}: {len(nums)} values; expected 3 (r, g, b)")
        if not all(np.isfinite(nums)):
            raise LutFileError(f"{path}: line {lineno}: NaN or infinity; expected finite r, g, b")
        rows.append(nums)
    if len(rows) < 2:
        raise LutFileError(f"{path}: {len(rows)} colour row(s); expected at least 2 rows of r, g, b")
    a = np.asarray(rows, dtype=np.float64)
    top = float(a.max())
    if a.min() < 0:
        i = int(np.argmax((a < 0).any(axis=1)))
        raise LutFileError(f"{path}: row {i + 1} = {rows[i]}: negative value; expected 0-1 or 0-255")
    if values == "auto":
        values = "0-255" if top > 1.0 else "0-1"
        why = (f"largest value {top:g} > 1" if values == "0-255" else f"largest value {top:g} <= 1")
    else:
        why = "as requested"
    scale = 255.0 if values == "0-255" else 1.0
    if top > scale:
        raise LutFileError(f"{path}: largest value {top:g} exceeds {values}; expected values in {values}")
    note = f"{path}: {len(a)} rows of r, g, b read as {values} ({why})"
    srgb = a / scale
    srgb.setflags(write=False)
    return LutFile(srgb=srgb, values=values, note=note, file=path)


def read_lut_file(path, *, values: str = "auto") -> LutFile:
    """Read a LUT file (cached on its mtime and size).

    Parameters
    ----------
    path : path-like
        A ``.csv`` or ``.txt`` file of r, g, b rows.
    values : {"auto", "0-1", "0-255"}
        The range the numbers are in; "auto" detects it (see the module docstring).

    Returns
    -------
    LutFile

    Raises
    ------
    FileNotFoundError
        No such file.
    LutFileError
        A bad ``values`` or a file that is not rows of r, g, b (names the file and line).
    """
    if values not in VALUE_RANGES:
        raise LutFileError(f"values: got {values!r}, expected one of {list(VALUE_RANGES)}")
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise FileNotFoundError(f"LUT file {p!r} not found") from None
    return _read(p, values, st.st_mtime_ns, st.st_size)
