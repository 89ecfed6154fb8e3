"""The HTML report: one self-contained page per config.

>>> from volpipe.report import write_report
>>> write_report("reports/tiny/manifest.yaml", "reports/tiny/index.html")  # doctest: +SKIP

The workflow lists what it produced in a manifest (see :mod:`volpipe.report.manifest`
for its shape); :func:`write_report` checks it (every file must exist), gathers the
provenance and writes the page atomically.
"""
from __future__ import annotations

import os
from pathlib import Path

from .manifest import ManifestError, check_manifest, load_manifest
from .provenance import gather

__all__ = ["write_report", "ManifestError", "check_manifest", "load_manifest"]


def write_report(manifest, out: str | os.PathLike, *, base: str | os.PathLike | None = None,
                 embed: bool = False) -> Path:
    """Write the report page.

    Parameters
    ----------
    manifest : dict or path-like
        The manifest itself, or a JSON/YAML file holding it.
    out : path-like
        The HTML file (``reports/<config>/index.html``).
    base : path-like, optional
        Directory relative manifest paths start from; default the manifest
        file's directory (or the current directory for a dict).
    embed : bool
        Embed every image and video as a data URI (one file to mail around)
        instead of linking them relative to the page.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ManifestError
        A bad manifest value or a missing file, naming the key path.
    """
    from ..io._common import atomic_path
    from .html import render_html

    if isinstance(manifest, (str, os.PathLike)):
        checked = load_manifest(manifest, base=base)
    else:
        checked = check_manifest(manifest, base=base if base is not None else ".")
    prov = gather(config_path=checked["config"].get("path"))
    prov.update({str(k): str(v) for k, v in checked["provenance"].items()})
    out = Path(out)
    text = render_html(checked, out, provenance=prov, embed=embed)
    with atomic_path(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return out
