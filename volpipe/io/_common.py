"""Helpers shared by the readers and writers: the error type, atomic writes,
timestep/run names taken from file paths, and the units of the contest arrays."""
from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

__all__ = ["FormatError", "atomic_path", "atomic_write_bytes", "timestep_from_name",
           "run_from_path", "CONTEST_UNITS", "NON_FIELD_ARRAYS", "select_names"]


class FormatError(ValueError):
    """A file that does not follow its format (the message names the file,
    what was found and what was expected)."""


# Units of the SciVis 2018 contest arrays (DESIGN.md); fields not listed get "".
CONTEST_UNITS = {
    "rho": "g/cm^3", "prs": "ubar", "tev": "eV", "xdt": "cm/s", "ydt": "cm/s",
    "zdt": "cm/s", "snd": "cm/s", "grd": "", "mat": "", "v02": "", "v03": "",
}

# Point arrays VTK/ParaView add that are bookkeeping, not physical fields.
NON_FIELD_ARRAYS = ("vtkValidPointMask", "vtkGhostType")

_TIMESTEP_RE = re.compile(r"_(\d+)$")
# Contest runs are named like yA31, yB11, yC31 (a letter for the scenario, two digits).
_RUN_RE = re.compile(r"^y[A-Z]\d\d")


def timestep_from_name(path: str | os.PathLike) -> int | None:
    """Timestep id from a name like ``pv_insitu_300x300x300_04566.vti`` (-> 4566)."""
    m = _TIMESTEP_RE.search(Path(path).stem)
    return int(m.group(1)) if m else None


def run_from_path(path: str | os.PathLike) -> str | None:
    """Run name from the parent directory when it looks like a contest run
    (``yA31``, ``yB31_synth``, ...); ``None`` otherwise."""
    parent = Path(path).resolve().parent.name
    return parent if _RUN_RE.match(parent) else None


def select_names(available, wanted, *, path) -> list[str]:
    """The names of ``wanted`` (all of ``available`` when ``None``), checked.

    Raises
    ------
    KeyError
        Naming the file, the missing names and the names that exist.
    """
    available = list(available)
    if wanted is None:
        return available
    if isinstance(wanted, str):
        wanted = [w for w in wanted.split(",") if w]
    wanted = list(dict.fromkeys(wanted))  # keep order, drop repeats
    missing = [w for w in wanted if w not in available]
    if missing:
        raise KeyError(f"{path}: field(s) {missing} not found; the file has {available}")
    return wanted


_UMASK = os.umask(0o022)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    On any exception the temporary file is removed and ``path`` is left as it
    was, so nothing half-written ever carries the final name.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        if tmp.exists():  # mkstemp makes 0600 files: give the result the umask's mode
            os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def atomic_write_bytes(path: str | os.PathLike, *chunks) -> None:
    """Write the byte chunks (bytes or arrays) to ``path`` atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        for chunk in chunks:
            if isinstance(chunk, np.ndarray):
                np.ascontiguousarray(chunk).tofile(fh)
            else:
                fh.write(chunk)
