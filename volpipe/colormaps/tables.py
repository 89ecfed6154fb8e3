"""volpipe's designed colormaps as shipped tables (``volpipe/data/colormaps/<map>.csv``).

Designing a map (:func:`volpipe.colormaps.designer.design`: CAM16-UCS conversions and a
gamut-mapping bisection per entry) takes seconds; reading its table takes about a
millisecond. So the maps of :data:`volpipe.colormaps.maps.MAPS` are designed once, by
``volpipe colormap design --write`` (:func:`write_tables`), and every process after that
reads the CSV. Each table records the design it came from (control points and designer
options); a table whose design differs from the map's current one (an edited
``maps.py``) or a map without a table is designed on the fly, with a warning naming the
command that refreshes the tables.

Format: ``#`` comment lines (the second is ``# design: <JSON>``), a header ``r,g,b`` and
:data:`SAMPLES` rows of sRGB-encoded values in [0, 1] written with 17 significant digits,
so the table reads back as exactly the design's float64 numbers (on another platform a
fresh design may differ by round-off; :data:`TOLERANCE` bounds what the tests accept).
"""
from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np

#: Entries a volpipe map is designed at; other sizes interpolate this table.
SAMPLES = 256
#: Largest difference (encoded sRGB, 0–1) allowed between a shipped table and a fresh
#: design of the same map: 1e-6 is 1/4000 of an 8-bit code value, yet far above the
#: float64 round-off by which colour-science or NumPy builds may change a design.
TOLERANCE = 1e-6
#: Where the shipped tables live (package data).
TABLE_DIR = Path(__file__).resolve().parents[1] / "data" / "colormaps"
_HEADER = "r,g,b"

__all__ = ["SAMPLES", "TOLERANCE", "TABLE_DIR", "design_record", "design_table", "load_table",
           "read_table", "write_table", "write_tables"]


def design_record(spec) -> dict:
    """The design a table is made from: control points and designer options (JSON data).

    Parameters
    ----------
    spec : volpipe.colormaps.maps.MapSpec
        The map.

    Returns
    -------
    dict
        ``{"points": [[J', C', h], ...], "options": {...}, "n": SAMPLES}``, exactly as
        it round-trips through JSON (the form compared with a table's ``# design:`` line).
    """
    return json.loads(json.dumps({"points": [list(p) for p in spec.points],
                                  "options": spec.design_kwargs, "n": SAMPLES}))


def design_table(spec) -> np.ndarray:
    """Design a map's table now (takes seconds).

    Parameters
    ----------
    spec : volpipe.colormaps.maps.MapSpec
        The map; what is designed is its :func:`design_record`.

    Returns
    -------
    numpy.ndarray, shape (SAMPLES, 3), float64
        sRGB-encoded entries in [0, 1].
    """
    from .designer import design
    return design(spec.points, n=SAMPLES, **spec.design_kwargs).srgb


def read_table(path: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """Read one table file.

    Parameters
    ----------
    path : str or os.PathLike
        A CSV as :func:`write_table` writes it.

    Returns
    -------
    srgb : numpy.ndarray, shape (n, 3), float64
        sRGB-encoded entries in [0, 1].
    record : dict
        The design record of its ``# design:`` line (see :func:`design_record`).

    Raises
    ------
    ValueError
        Naming the file, when it is not a table as :func:`write_table` writes it.
    """
    path = Path(path)
    lines = path.read_text().splitlines()
    record, rows = None, []
    for i, line in enumerate(lines, 1):
        if line.startswith("# design:"):
            try:
                record = json.loads(line[len("# design:"):])
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}:{i}: the design record is not valid JSON ({exc})") from None
        elif line.startswith("#") or line.strip() == _HEADER or not line.strip():
            continue
        else:
            try:
                row = [float(v) for v in line.split(",")]
            except ValueError:
                row = []
            if len(row) != 3:
                raise ValueError(f"{path}:{i}: expected three comma-separated numbers, "
                                 f"got {line!r}")
            rows.append(row)
    table = np.asarray(rows, dtype=np.float64)
    if record is None or table.ndim != 2 or table.shape[1:] != (3,) or len(table) < 2 \
            or not np.all((table >= 0) & (table <= 1)):
        raise ValueError(f"{path}: not a volpipe colormap table (a '# design:' line and rows of "
                         "r,g,b in [0, 1]); rewrite it with 'volpipe colormap design --write'")
    return table, record


def write_table(name: str, spec, directory: str | os.PathLike = TABLE_DIR) -> Path:
    """Design a map and write its table (atomically) to ``directory/<name>.csv``.

    Parameters
    ----------
    name : str
        The map's name (the file's stem).
    spec : volpipe.colormaps.maps.MapSpec
        The map.
    directory : str or os.PathLike, default TABLE_DIR
        Created if missing.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..io._common import atomic_path
    srgb = design_table(spec)
    out = Path(directory) / f"{name}.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    body = [f"# volpipe colormap {name!r} ({spec.kind}): {len(srgb)} sRGB-encoded entries, "
            "written by 'volpipe colormap design --write'; do not edit (edit maps.py)",
            "# design: " + json.dumps(design_record(spec), sort_keys=True), _HEADER]
    body += [",".join(f"{v:.17g}" for v in row) for row in srgb]
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(body) + "\n")
        os.chmod(tmp, 0o644)
    return out


def write_tables(names=None, directory: str | os.PathLike = TABLE_DIR) -> list[Path]:
    """Write the tables of volpipe's maps (:data:`volpipe.colormaps.maps.MAPS`).

    Parameters
    ----------
    names : iterable of str, optional
        The maps to write; all when empty or None.
    directory : str or os.PathLike, default TABLE_DIR

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of ``names``.

    Raises
    ------
    ValueError
        A name that is not a volpipe map (the message lists them).
    """
    from .maps import MAPS
    names = list(MAPS) if not names else list(names)
    unknown = [n for n in names if n not in MAPS]
    if unknown:
        raise ValueError(f"unknown volpipe colormap(s) {unknown}; expected some of {list(MAPS)}")
    return [write_table(n, MAPS[n], directory) for n in names]


def load_table(name: str, spec, directory: str | os.PathLike = TABLE_DIR) -> np.ndarray:
    """The table of map ``name``: the shipped one when it records the map's current design,
    else designed now (with a warning naming the command that refreshes it).

    Parameters
    ----------
    name : str
        The map's name.
    spec : volpipe.colormaps.maps.MapSpec
        Its current design.
    directory : str or os.PathLike, default TABLE_DIR
        Where the tables are looked for.

    Returns
    -------
    numpy.ndarray, shape (SAMPLES, 3), float64
        sRGB-encoded entries in [0, 1], read-only.

    Raises
    ------
    ValueError
        The file exists but is not a table (see :func:`read_table`).
    """
    path = Path(directory) / f"{name}.csv"
    why = None
    if path.is_file():
        table, record = read_table(path)
        if record == design_record(spec):
            table.setflags(write=False)
            return table
        why = f"{path} records another design than volpipe.colormaps.maps.MAPS[{name!r}]"
    else:
        why = f"no shipped table {path}"
    warnings.warn(f"colormap volpipe:{name}: {why}; designing it now (seconds per process). "
                  f"Run 'volpipe colormap design --write {name}' to refresh the table.",
                  stacklevel=3)
    table = design_table(spec)
    table.setflags(write=False)
    return table
