"""Helpers shared by the readers and writers: the error type, atomic writes,
timestep/run names taken from file paths, and the units of the contest arrays."""
from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from ..configkit import json_default
from ..errors import FormatError

__all__ = ["FormatError", "atomic_path", "atomic_paths", "atomic_write_bytes", "atomic_write_text",
           "write_json",
           "timestep_from_name", "run_from_path", "CONTEST_UNITS", "NON_FIELD_ARRAYS",
           "select_names", "require_file", "header_numbers"]


# Units of the SciVis 2018 contest arrays (docs/formats.md); fields not listed get "".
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
    """Timestep id from a name like ``pv_insitu_300x300x300_04566.vti`` (-> 4566).

    Parameters
    ----------
    path : path-like
        A file name or path; the digits after the stem's last ``_`` are the id.

    Returns
    -------
    int or None
        The id, or ``None`` when the stem does not end in ``_<digits>``.

    Examples
    --------
    >>> timestep_from_name("data/pv_insitu_300x300x300_04566.vti"), timestep_from_name("a.vti")
    (4566, None)
    """
    m = _TIMESTEP_RE.search(Path(path).stem)
    return int(m.group(1)) if m else None


def run_from_path(path: str | os.PathLike) -> str | None:
    """Run name from the parent directory when it looks like a contest run.

    Parameters
    ----------
    path : path-like
        A timestep file.

    Returns
    -------
    str or None
        The parent directory's name when it starts like ``yA31`` (``yA31``, ``yB31_synth``,
        ...); ``None`` otherwise.
    """
    parent = Path(path).resolve().parent.name
    return parent if _RUN_RE.match(parent) else None


def select_names(available, wanted, *, path) -> list[str]:
    """The names of ``wanted`` (all of ``available`` when ``None``), checked.

    Parameters
    ----------
    available : iterable of str
        The fields the file has, in file order.
    wanted : str, sequence of str or None
        Requested fields (a str is split at commas); repeats are dropped, order kept.
    path : path-like
        The file, for the message.

    Returns
    -------
    list of str
        The selected names.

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


def header_numbers(path, key: str, text: str | None, n: int, *, kind: type = float,
                   note: str = "") -> list:
    """The ``n`` numbers of one ``key = text`` line of a text header (``.fld``, ``.mhd``).

    Parameters
    ----------
    path : str or os.PathLike
        The file, for the error message.
    key : str
        The key as the file spells it, for the error message.
    text : str or None
        The value; None (a missing key) is an error like a bad value.
    n : int
        How many numbers the value must hold.
    kind : {float, int}
        The numbers' type.
    note : str
        Appended to the error message (why ``n``).

    Returns
    -------
    list of float or list of int
        The ``n`` numbers in the file's order.

    Raises
    ------
    FormatError
        Naming the file, the key, the value and how many numbers were expected.
    """
    try:
        vals = [kind(v) for v in text.split()]
    except (AttributeError, ValueError):
        vals = []
    if len(vals) != n:
        what = "integers" if kind is int else "numbers"
        raise FormatError(f"{path}: {key}={text!r}, expected {n} {what}{note}")
    return vals


def require_file(path: str | os.PathLike, *, what: str | None = None) -> Path:
    """``path`` as a Path when it is a regular file, else an error that says why.

    Parameters
    ----------
    path : path-like
        The file to check (symlinks are followed).
    what : str, optional
        What the file is; messages start with ``what 'path'`` (``scene file '/a/s.yaml' not
        found``), or with the path alone.

    Returns
    -------
    Path

    Raises
    ------
    FileNotFoundError
        For a missing file, a directory, a dangling symlink or a symlink loop.
    """
    p = Path(path)
    name = f"{what} {str(p)!r}" if what else str(p)
    try:
        st = os.stat(p)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise FileNotFoundError(f"{name}: too many levels of symbolic links (a symlink "
                                    "loop); expected a path to a file") from None
        if os.path.islink(p):
            raise FileNotFoundError(f"{name}: a symlink to {os.readlink(p)!r}, which does not "
                                    "exist; expected a path to a file") from None
        if exc.errno == errno.ENOENT:
            raise FileNotFoundError(f"{name} not found" if what else f"{name}: no such file") \
                from None
        raise FileNotFoundError(f"{name}: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise FileNotFoundError(f"{name} is a directory; expected a file")
    return p


_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def _clean_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove the temporaries a killed writer of ``path`` left (``.<name>.<pid>.*.tmp*``
    whose process no longer runs); returns what was removed. Live writers' files stay."""
    path = Path(path)
    gone = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return gone
    prefix = f".{path.name}."
    for e in entries:
        if not e.name.startswith(prefix):
            continue
        m = re.fullmatch(r"(\d+)\.[^.]+\.tmp(\.\w+)?", e.name[len(prefix):])
        if m and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(e.path)
                gone.append(Path(e.path))
    return gone


def _temporary(path: Path, keep_suffix: bool) -> Path:
    """A new empty temporary beside ``path``, named ``.<name>.<pid>.<random>.tmp`` (with
    ``keep_suffix``, ``...tmp<suffix>``: writers that choose the format by extension)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    _clean_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.",
                               suffix=".tmp" + (path.suffix if keep_suffix else ""),
                               dir=path.parent)
    os.close(fd)
    return Path(tmp)


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike, keep_suffix: bool = False) -> Iterator[list[Path]]:
    """Yield temporaries for several outputs that belong together (an image, its EXR,
    its JSON sidecar); on success they all get their final names, else none does.

    The old outputs are removed first and the new ones renamed in the order given
    (put the sidecar last), so a process killed in between leaves no mix of old and
    new files: at worst some new ones without the last (the sidecar), which marks the
    set as incomplete. Temporaries a killed writer left are removed on the next run.

    Parameters
    ----------
    *paths : path-like
        The final files, in renaming order (the sidecar last).
    keep_suffix : bool
        As in :func:`atomic_path`.

    Yields
    ------
    list of Path
        One temporary per final path.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_paths(d / "a.png", d / "a.json") as (png, side):
    ...     _ = png.write_bytes(b"x"), side.write_text("{}")
    >>> sorted(p.name for p in d.iterdir())
    ['a.json', 'a.png']
    """
    finals = [Path(p) for p in paths]
    tmps: list[Path] = []
    try:
        for p in finals:
            tmps.append(_temporary(p, keep_suffix))
        yield tmps
        for t in tmps:
            if t.exists():  # mkstemp makes 0600 files: give the result the umask's mode
                os.chmod(t, 0o666 & ~_UMASK)
        for p in finals:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(p)
        for t, p in zip(tmps, finals):
            os.replace(t, p)
    except BaseException:
        for t in tmps:
            with contextlib.suppress(FileNotFoundError):
                t.unlink()
        raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    On any exception the temporary file is removed and ``path`` is left as it
    was, so nothing half-written ever carries the final name. The temporary keeps
    ``path``'s suffix with ``keep_suffix``; leftovers of a killed earlier writer are
    removed first.

    Parameters
    ----------
    path : path-like
        The final file; its directory is created.
    keep_suffix : bool
        End the temporary's name with ``path``'s suffix (for writers that choose the format
        by extension).

    Yields
    ------
    Path
        The temporary to write (it exists, empty; the result gets the umask's mode).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
    >>> with atomic_path(p) as tmp:
    ...     _ = tmp.write_text("whole")
    >>> p.read_text()
    'whole'
    """
    path = Path(path)
    tmp = _temporary(path, keep_suffix)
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
    """Write the byte chunks (bytes or arrays) to ``path`` atomically.

    Parameters
    ----------
    path : path-like
        The file.
    *chunks : bytes or ndarray
        Written in order (arrays as their C-order bytes).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "b.bin"
    >>> atomic_write_bytes(p, b"hd", np.arange(2, dtype="<u2"))
    >>> p.read_bytes()
    b'hd\\x00\\x00\\x01\\x00'
    """
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        for chunk in chunks:
            if isinstance(chunk, np.ndarray):
                np.ascontiguousarray(chunk).tofile(fh)
            else:
                fh.write(chunk)


def atomic_write_text(path: str | os.PathLike, text: str, *, newline: bool = True) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_path`).

    Parameters
    ----------
    path : path-like
        The file; its directory is created.
    text : str
        The contents.
    newline : bool
        End the file with a newline when ``text`` does not.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.md"
    >>> atomic_write_text(p, "# title")
    >>> p.read_text()
    '# title\\n'
    """
    if newline and not text.endswith("\n"):
        text += "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _nan_to_null(x):
    if isinstance(x, float) and not np.isfinite(x):
        return None
    if isinstance(x, np.floating) and not np.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _nan_to_null(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_nan_to_null(v) for v in x]
    return x


def write_json(path: str | os.PathLike, obj, *, nonfinite: str = "error", indent: int = 1) -> None:
    """Write ``obj`` as JSON to ``path`` atomically: volpipe's one JSON writer.

    Parameters
    ----------
    path : path-like
        The file; its directory is created.
    obj : JSON value
        Mappings, lists, numbers, strings; NumPy scalars and arrays are converted.
    nonfinite : {'error', 'null', 'allow'}
        NaN and infinite floats: refused (``ValueError``; strict JSON has no NaN), written
        as ``null``, or written as Python's ``NaN`` / ``Infinity`` tokens (read back by
        :func:`json.loads`, not by strict parsers).
    indent : int
        Indentation of the output.

    Raises
    ------
    ValueError
        With ``nonfinite='error'``, for a NaN or infinite number; for an unknown choice.
    TypeError
        For a value JSON cannot hold.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.json"
    >>> write_json(p, {"x": float("nan")}, nonfinite="null")
    >>> p.read_text()
    '{\\n "x": null\\n}\\n'
    """
    if nonfinite not in ("error", "null", "allow"):
        raise ValueError(f"nonfinite: got {nonfinite!r}, expected one of ['error', 'null', 'allow']")
    if nonfinite == "null":
        obj = _nan_to_null(json.loads(json.dumps(obj, default=json_default)))
    text = json.dumps(obj, indent=indent, default=json_default, allow_nan=nonfinite != "error")
    atomic_write_text(path, text)
