"""Provenance of a report: versions, machine, date, hashes, the git commit."""
from __future__ import annotations

import datetime as _dt
import hashlib
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["gather", "file_sha256", "PACKAGES"]

# The libraries whose versions decide what a volpipe image or metric looks like.
PACKAGES = ("volpipe", "numpy", "numba", "vtk", "pyvista", "colour-science", "OpenImageIO",
            "scikit-image", "flip-evaluator", "matplotlib", "snakemake")


def file_sha256(path: str | os.PathLike, *, length: int = 16) -> str:
    """The SHA-256 of a file's bytes, shortened.

    Parameters
    ----------
    path : str or os.PathLike
        The file (read in 1 MiB chunks).
    length : int, default 16
        Hex digits kept.

    Returns
    -------
    str
        The first ``length`` hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:length]


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def _git_commit(where: Path) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(where), "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def gather(*, config_path: str | os.PathLike | None = None) -> dict:
    """Where and with what a report was made.

    Parameters
    ----------
    config_path : str or os.PathLike, optional
        The workflow config; its hash is included when it is a file.

    Returns
    -------
    dict of str to str
        UTC date, machine, system, Python, the versions of :data:`PACKAGES`, VTK's render
        window and runtime version, the git commit (when in a checkout) and
        ``config sha256``.
    """
    info = {
        "date (UTC)": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S"),
        "machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} CPUs)",
        "system": platform.platform(),
        "python": platform.python_version(),
    }
    for pkg in PACKAGES:
        info[pkg] = _version(pkg)
    try:
        import vtk
        info["VTK render window"] = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "(default)")
        info["vtk (runtime)"] = vtk.vtkVersion.GetVTKVersion()
    except ImportError:  # pragma: no cover
        pass
    commit = _git_commit(Path(__file__).resolve().parent)
    if commit:
        info["git commit"] = commit
    if config_path is not None and Path(config_path).is_file():
        info["config sha256"] = file_sha256(config_path)
    return info
