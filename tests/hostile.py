"""Helpers of the hostile-input tests (docs/hostile.md): run the CLI in-process and check
that a refusal is one clear line, with no traceback and nothing half-written."""
from __future__ import annotations

import os
from pathlib import Path

from volpipe.cli import main


def run_cli(capsys, *argv) -> tuple[int, str]:
    """``(exit code, stderr)`` of ``volpipe ARGV``; asserts no traceback escaped."""
    capsys.readouterr()
    try:
        rc = main([os.fsdecode(a) if isinstance(a, bytes) else os.fspath(a) for a in argv])
    except SystemExit as exc:  # argparse's own refusals
        rc = exc.code
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return rc, err


def assert_refused(rc: int, err: str, *words: str) -> None:
    """Exit status 2 and a one-line ``volpipe CMD: error:`` message holding ``words``
    (file or key, the value, what was expected)."""
    assert rc == 2, (rc, err)
    assert ": error: " in err, err
    line = err[err.rindex("volpipe ", 0, err.rindex(": error: ")):].strip()  # after any progress bar
    assert "\n" not in line, err
    for w in words:
        assert w in line, (w, line)


def leftovers(directory: Path) -> list[str]:
    """Hidden temporaries (``.*tmp*``) under ``directory``."""
    return sorted(p.name for p in Path(directory).rglob(".*tmp*"))
