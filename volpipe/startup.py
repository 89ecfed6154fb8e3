"""What a command-line process pays around its work, and what it can skip.

A ``volpipe`` process runs only volpipe's own kernels, from Numba's on-disk cache when it
is warm (``volpipe warmup``). Two things Numba does for every process are not needed for
that, and the command line (:func:`lean_process`, called by ``volpipe.cli.main``) skips
them; library users, who may run their own Numba code beside volpipe's, are untouched:

- **The registry refresh on the first cache load.** ``numba.core.caching.Cache``
  refreshes the CPU target before loading a cached function: it imports and registers
  every typing and lowering implementation Numba has (``numba.np.arraymath``,
  ``linalg``, ``random``, ``typed``, ``npyimpl``, ...), about 0.3–0.55 s on the 2-core
  development machine. Cached machine code needs none of them: it links against
  Numba's runtime (NRT, initialised here) and C helpers (registered when Numba is
  imported), and the environments of the implementations it inlined import their own
  modules when they are rebuilt. A cache hit therefore initialises the runtime only;
  the first *compilation* still refreshes in full (``numba.core.compiler`` does so for
  every compile), so a cache miss compiles exactly as without this.
- **The BLAS probe.** ``numba.np.arraymath``, loaded by that full refresh, probes for
  BLAS by importing ``scipy.linalg.cython_blas``: 0.5–0.8 s of SciPy for a library no
  volpipe kernel calls (they use no ``np.dot``, ``@`` or ``np.linalg``). The refresh runs
  with that import failing, so Numba reports ``np.dot`` inside jitted code as
  unavailable, in this process only; a later real import of SciPy's BLAS works.
- **The scan for Numba extensions.** Before its first compile or cache load Numba reads
  the metadata of every installed distribution for ``numba_extensions`` entry points
  (``numba.core.entrypoints.init_all``): 0.01 s per process measured. volpipe's kernels
  use no extension types, so the scan is marked done.
- **SciPy's version check.** ``import numba`` imports SciPy, when it is installed, only
  to refuse versions before 1.0 (``numba/__init__.py``, ``_ensure_critical_deps``):
  0.015 s per process measured. :func:`numba_import` runs Numba's import with
  ``import scipy`` failing, which that check takes as "no SciPy"; volpipe's install pins
  a SciPy far above 1.0 (``pyproject.toml``), and a later real import of SciPy works.

:func:`lean_process` only marks the process (Numba is not imported by it, so commands that
render nothing do not pay for Numba); :func:`apply` installs both when the renderer's
cache set-up (``volpipe/render/_numba_cache.py``) first imports Numba, or at once when
Numba is loaded already.

At the other end, :func:`end_process` lets the ``volpipe`` program exit without Python's
teardown of its modules: garbage collections over every object Numba and the renderer
made (0.4–0.7 s per process measured), for memory the system frees anyway.

:func:`process_seconds` is what ``--timings`` reports as ``total``. See docs/workflow.md
("Start-up cost and the Numba cache").
"""
from __future__ import annotations

import atexit
import os
import sys
import threading
import time
from contextlib import contextmanager

_IMPORTED = time.perf_counter()

_PROBE = "scipy.linalg.cython_blas"
_requested = False
_applied = False


def lean_process() -> None:
    """Mark this process as running volpipe's kernels only (the command line does): the
    skips of the module docstring apply from the first Numba import on."""
    global _requested
    _requested = True
    if "volpipe.render._numba_cache" in sys.modules:
        apply()


def is_lean() -> bool:
    """Whether the skips are installed in this process.

    Returns
    -------
    bool
        True once :func:`apply` has installed them.
    """
    return _applied


@contextmanager
def _import_fails(name: str):
    """Within the block, importing module ``name`` fails at once (``ImportError``) unless
    it is loaded already; afterwards it imports as usual."""
    if name in sys.modules:
        yield
        return
    sys.modules[name] = None  # import fails with ImportError (Python's import system)
    try:
        yield
    finally:
        if sys.modules.get(name, 0) is None:
            del sys.modules[name]


@contextmanager
def numba_import():
    """Import Numba within this block (``volpipe/render/_numba_cache.py`` does): in a
    process marked by :func:`lean_process`, without the SciPy version check of the module
    docstring; elsewhere, or when Numba is loaded already, as usual.

    Yields
    ------
    None
        While the block runs, ``import scipy`` fails in a lean process (unless SciPy is
        loaded already); afterwards it imports as usual.
    """
    if not _requested or "numba" in sys.modules:
        yield
        return
    with _import_fails("scipy"):
        yield


def apply() -> bool:
    """Install the skips if :func:`lean_process` asked for them (once).

    Returns
    -------
    bool
        True when they are installed; False when they were not asked for, or when
        Numba's cache class lacks the methods used here (Numba is then left as it is).
    """
    global _applied
    if _applied or not _requested:
        return _applied
    from numba.core import caching
    from numba.core.cpu import CPUContext
    from numba.core.runtime import rtsys
    cache_cls = caching.Cache
    if not all(hasattr(cache_cls, m) for m in ("_load_overload",
                                               "_guard_against_spurious_io_errors")):
        return False  # another Numba layout: keep its own behaviour

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)  # what cached machine code links against
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)
        return None  # the guard swallowed a spurious I/O error: compile instead

    full_registries = CPUContext.load_additional_registries

    def load_additional_registries(self):
        if "numba.np.arraymath" in sys.modules:  # probed already (or by a library user)
            return full_registries(self)
        with _import_fails(_PROBE):
            return full_registries(self)

    cache_cls.load_overload = load_overload
    CPUContext.load_additional_registries = load_additional_registries
    try:
        from numba.core import entrypoints
        if hasattr(entrypoints, "_already_initialized"):
            entrypoints._already_initialized = True  # no scan for extensions (docstring)
    except ImportError:
        pass
    _applied = True
    return True


def process_seconds() -> float:
    """Wall time since this process started.

    Returns
    -------
    float
        Seconds: from ``/proc/self/stat`` on Linux (in steps of one clock tick, 10 ms),
        elsewhere since this module was imported (before a command runs).
    """
    try:
        with open("/proc/self/stat", "rb") as f:
            # fields after the command name, which may hold spaces: field 22 is starttime
            start_ticks = int(f.read().rsplit(b")", 1)[1].split()[19])
        return time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return time.perf_counter() - _IMPORTED


def end_process(status: int) -> None:
    """End the ``volpipe`` program as Python would, without its module teardown.

    Parameters
    ----------
    status : int
        The exit status.

    Notes
    -----
    Runs the exit handlers (:mod:`atexit`: logging, temporary directories, process
    pools...) and flushes standard output and error, then ends the process
    (:func:`os._exit`), so the interpreter does not collect and free its objects one by
    one. Files volpipe writes are closed (and renamed into place) before a command
    returns. Returns without doing anything, leaving the usual exit, while a non-daemon
    thread is still running (Python would wait for it) or a profiler or tracer is on
    (``python -m cProfile -o … -m volpipe.cli …`` writes its file after the program
    returns).
    """
    if sys.getprofile() is not None or sys.gettrace() is not None:
        return
    main = threading.main_thread()
    if any(t is not main and t.is_alive() and not t.daemon for t in threading.enumerate()):
        return
    run_exit_steps()
    os._exit(status)


def run_exit_steps() -> None:
    """What an exit does before the process ends: the exit handlers (:mod:`atexit`), then
    flushing standard output and error (a stream that cannot be flushed is skipped)."""
    atexit._run_exitfuncs()  # the interpreter's own exit step (CPython's atexit module)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (`volpipe info x | head`) or stream
            pass
