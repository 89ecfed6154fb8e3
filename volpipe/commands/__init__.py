"""Subcommands of the ``volpipe`` CLI, one module each (see :mod:`volpipe.cli`)."""
