"""The package's arrows (docs/architecture.md, "Arrows"): no module imports another
module's private (underscore) names, and only the command line imports the commands.

The check reads the sources (AST), so it costs no imports; it is itself tested on small
synthetic sources, so it can fail.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "volpipe"


def _module_name(path: Path, root: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    is_pkg = parts[-1] == "__init__"
    return ".".join(parts[:-1] if is_pkg else parts), is_pkg


def _target(node: ast.ImportFrom, module: str, is_pkg: bool) -> str:
    """The absolute module an ``from X import ...`` reads from."""
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _is_command_layer(module: str) -> bool:
    return module == "volpipe.cli" or module == "volpipe.commands" or \
        module.startswith("volpipe.commands.")


def violations(source: str, module: str, *, is_pkg: bool = False) -> list[str]:
    """Import rule violations of one module's source: private names taken from another
    volpipe module, and imports of ``volpipe.commands`` / ``volpipe.cli`` from outside them."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            target = _target(node, module, is_pkg)
            if not (target == "volpipe" or target.startswith("volpipe.")):
                continue
            names = [a.name for a in node.names]
            for n in names:
                if _private(n) and target != module:
                    out.append(f"{module}:{node.lineno} imports private {target}.{n}")
            reached = [target] + [f"{target}.{n}" for n in names]
            if not _is_command_layer(module) and any(_is_command_layer(t) for t in reached):
                out.append(f"{module}:{node.lineno} imports the command layer ({target})")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if not a.name.startswith("volpipe."):
                    continue
                if not _is_command_layer(module) and _is_command_layer(a.name):
                    out.append(f"{module}:{node.lineno} imports the command layer ({a.name})")
    return out


# -- the checker can fail ------------------------------------------------------------------
@pytest.mark.parametrize("source, module, bad", [
    ("from .camera import _rotate", "volpipe.render.slices", "private volpipe.render.camera._rotate"),
    ("from ..io.images import _x", "volpipe.render.slices", "private volpipe.io.images._x"),
    ("def f():\n    from volpipe.sweep import _w\n", "volpipe.commands.converge", "private volpipe.sweep._w"),
    ("from . import _frames", "volpipe.render", "private volpipe._frames"),
    ("from ._common import atomic_path", "volpipe.io.vti", None),  # public names of a private module
    ("from .camera import rotate, __version__", "volpipe.render.slices", None),
    ("from ..commands.tf2d import plot", "volpipe.workflow.stages", "command layer"),
    ("from .. import cli", "volpipe.workflow.stages", "command layer"),
    ("import volpipe.cli", "volpipe.report.html", "command layer"),
    ("from ..cli import UserError", "volpipe.commands.colormap", None),
    ("from numpy import _private", "volpipe.metrics", None),
])
def test_checker_on_synthetic_sources(source, module, bad):
    found = violations(source, module)
    if bad is None:
        assert found == []
    else:
        assert len(found) == 1 and bad in found[0], found


def test_package_init_relative_imports_resolve_to_the_package():
    assert violations("from .store import _load", "volpipe.io", is_pkg=True) == \
        ["volpipe.io:1 imports private volpipe.io.store._load"]


# -- the package follows the rules ---------------------------------------------------------
def test_no_private_names_across_modules_and_commands_only_from_the_cli():
    found = []
    for path in sorted(PKG.rglob("*.py")):
        module, is_pkg = _module_name(path, PKG)
        found += violations(path.read_text(encoding="utf-8"), module, is_pkg=is_pkg)
    assert found == [], "\n".join(found)
