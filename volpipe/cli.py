"""The ``volpipe`` command line.

Each subcommand lives in its own module under :mod:`volpipe.commands` and
exposes ``register(subparsers)``, which adds its parser and sets ``func`` (a
callable taking the parsed ``argparse.Namespace`` and returning an exit code).
Only the module of the command being run is imported; the others appear in
``volpipe --help`` from the table :data:`volpipe.commands.COMMANDS`.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import __version__
from .errors import UserError  # noqa: F401 (re-exported: the type commands raise)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``volpipe`` argument parser.

    Parameters
    ----------
    argv : list of str, optional
        The command line (without the program name). With it, only the command it names gets
        its full parser (and its module imported); the others are listed by name and help.
        Without, all are built.

    Returns
    -------
    argparse.ArgumentParser
    """
    from .commands import COMMANDS
    parser = argparse.ArgumentParser(prog="volpipe", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"volpipe {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = None if argv is None else next((a for a in argv if not a.startswith("-")), "")
    for name, (module, help_) in sorted(COMMANDS.items()):
        if chosen is None or name == chosen:
            importlib.import_module(f"volpipe.commands.{module}").register(sub)
        else:
            sub.add_parser(name, help=help_)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``volpipe`` command line.

    User errors (:class:`~volpipe.errors.UserError`, ValueError, KeyError, FileNotFoundError,
    OSError) are printed as one line, ``volpipe <command>: error: <message>``, without a
    traceback.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: the command's (0 on success), 2 for a user error or no command.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from .startup import lean_process
    lean_process()  # a command line process runs volpipe's kernels only (volpipe/startup.py)
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError, KeyError, FileNotFoundError, OSError) as exc:
        # User-facing errors (bad files, bad config values) are one clear line.
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"volpipe {args.command}: error: {msg}", file=sys.stderr)
        return 2


_FORWARD_ENV = "VOLPIPE_JOB_SERVER"  # volpipe.jobserver.ENV_SOCKET, without importing it


def program() -> None:
    """The ``volpipe`` program (console script and ``python -m volpipe.cli``).

    :func:`main` on ``sys.argv`` (in a workflow job whose environment names a job server,
    run by that server: ``volpipe/jobserver.py``), then the exit without Python's module teardown
    (``volpipe.startup.end_process``: 0.4–0.7 s less per rendering process measured).

    Raises
    ------
    SystemExit
        With main's status, where ``end_process`` leaves the usual exit.
    """
    argv = sys.argv[1:]
    status = None
    if _FORWARD_ENV in os.environ and argv[:2] not in (["workflow", "serve"], ["workflow", "run"]):
        from .jobserver import forward
        status = forward(argv)  # a workflow job, run by the job server (volpipe/jobserver.py)
    if status is None:
        status = main(argv)
    from .startup import end_process
    end_process(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    program()
