"""Numpydoc sections on every public function, method and class of the package.

Read from the source (``ast``), so kernels, commands and modules with heavy imports are
checked without importing them. A public object is one whose name, and the names of
the classes around it, do not start with ``_``; functions nested in functions are not
public. What each needs:

- a docstring;
- a ``Parameters`` section naming every parameter but ``self``/``cls`` and those
  starting with ``_`` (classes: ``Parameters`` or ``Attributes`` naming the
  ``__init__`` parameters, or the annotated fields of a NamedTuple/dataclass);
- a ``Returns`` section if the function returns a value (``Yields`` for generators);
  properties need only the docstring.

The public API's stricter rules (Raises, Examples) are in ``tests/test_public_api.py``.
Run as a script to list what files or folders lack: ``python tests/test_docstrings.py
volpipe/workflow``.
"""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "volpipe"
_SECTION = re.compile(r"^(\w[\w ]*)\n(-+)\n", re.M)


def sections(doc: str) -> dict[str, str]:
    """``{title: body}`` of the numpydoc sections of ``doc`` (a title underlined by as
    many dashes)."""
    heads = [m for m in _SECTION.finditer(doc) if len(m.group(2)) == len(m.group(1))]
    return {m.group(1): doc[m.end():nxt.start() if nxt else len(doc)]
            for m, nxt in zip(heads, heads[1:] + [None])}


def documented(body: str) -> set[str]:
    """Names that start the entries of a Parameters/Attributes section body
    (``a, b : type`` documents both; ``*args`` documents ``args``)."""
    names = set()
    for line in body.splitlines():
        if line.strip() and not line[0].isspace():
            for n in line.split(" : ")[0].split(","):
                names.add(n.strip().lstrip("*"))
    return names


def _params(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return [n for n in names if n not in ("self", "cls") and not n.startswith("_")]


def _own_nodes(fn):
    """Nodes of a function's body, not descending into nested functions or classes."""
    stack = list(fn.body)
    while stack:
        n = stack.pop()
        yield n
        for c in ast.iter_child_nodes(n):
            if not isinstance(c, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef,
                                  ast.Lambda)):
                stack.append(c)


def _decorators(node) -> set[str]:
    out = set()
    for d in node.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        out.add(d.attr if isinstance(d, ast.Attribute) else getattr(d, "id", ""))
    return out


def _function_problems(fn) -> list[str]:
    doc = ast.get_docstring(fn) or ""
    if not doc:
        return ["no docstring"]
    if {"property", "cached_property", "setter", "overload"} & _decorators(fn):
        return []
    sec = sections(doc)
    out = []
    params = _params(fn)
    if params:
        if "Parameters" not in sec:
            out.append("no Parameters section")
        else:
            missing = [p for p in params if p not in documented(sec["Parameters"])]
            if missing:
                out.append(f"parameters not documented: {missing}")
    nodes = list(_own_nodes(fn))
    if any(isinstance(n, (ast.Yield, ast.YieldFrom)) for n in nodes):
        if "Yields" not in sec and "Returns" not in sec:
            out.append("no Yields section")
    elif any(isinstance(n, ast.Return) and n.value is not None
             and not (isinstance(n.value, ast.Constant) and n.value.value is None)
             for n in nodes):
        if "Returns" not in sec:
            out.append("no Returns section")
    return out


def _class_problems(cls: ast.ClassDef) -> list[str]:
    doc = ast.get_docstring(cls) or ""
    if not doc:
        return ["no docstring"]
    fields = [n.target.id for n in cls.body
              if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
              and not n.target.id.startswith("_")]
    init = next((n for n in cls.body if isinstance(n, ast.FunctionDef)
                 and n.name == "__init__"), None)
    names = _params(init) if init is not None else fields
    if not names:
        return []
    sec = sections(doc)
    body = sec.get("Parameters", "") + "\n" + sec.get("Attributes", "")
    if not body.strip():
        return ["no Parameters or Attributes section"]
    missing = [n for n in names if n not in documented(body)]
    return [f"fields/parameters not documented: {missing}"] if missing else []


def problems_in(path: Path) -> list[str]:
    """``"file:line name: problem"`` for each public object of one source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    rel = path.relative_to(ROOT)
    out = []

    def visit(body, prefix):
        for n in body:
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and not n.name.startswith("_"):
                out.extend(f"{rel}:{n.lineno} {prefix}{n.name}: {p}"
                           for p in _function_problems(n))
            elif isinstance(n, ast.ClassDef) and not n.name.startswith("_"):
                out.extend(f"{rel}:{n.lineno} {prefix}{n.name}: {p}" for p in _class_problems(n))
                visit(n.body, f"{prefix}{n.name}.")
    visit(tree.body, "")
    return out


def problems_under(*paths: Path) -> list[str]:
    """:func:`problems_in` over files and folders (recursively, ``*.py``)."""
    out = []
    for p in paths:
        files = sorted(p.rglob("*.py")) if p.is_dir() else [p]
        for f in files:
            out.extend(problems_in(f))
    return out


def test_the_checker_can_fail(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        'def bare(x, y):\n    """Nothing."""\n    return x\n\n'
        'def half(x, y):\n    """Half.\n\n    Parameters\n    ----------\n    x : int\n'
        '        One.\n    """\n\n'
        'def gen(n):\n    """Gen.\n\n    Parameters\n    ----------\n    n : int\n        N.\n'
        '    """\n    yield n\n\n'
        'class Pt:\n    """A point."""\n    x: float\n\n    def norm(self):\n        return 1\n\n'
        'def _private(q):\n    return q\n\n'
        'def ok(a, *rest, _hidden=0):\n    """Ok.\n\n    Parameters\n    ----------\n'
        '    a, rest : int\n        A.\n\n    Returns\n    -------\n    int\n    """\n'
        '    def inner(z):\n        return z\n    return a\n')
    global ROOT
    old, ROOT = ROOT, tmp_path
    try:
        got = [p.split(" ", 1)[1] for p in problems_in(src)]
    finally:
        ROOT = old
    assert got == ["bare: no Parameters section", "bare: no Returns section",
                   "half: parameters not documented: ['y']", "gen: no Yields section",
                   "Pt: no Parameters or Attributes section", "Pt.norm: no docstring"]


def test_every_public_object_has_numpydoc_sections():
    found = problems_under(PACKAGE)
    assert not found, f"{len(found)} problems:\n" + "\n".join(found)


if __name__ == "__main__":  # pragma: no cover - a listing for whoever writes the docs
    paths = [Path(a).resolve() for a in sys.argv[1:]] or [PACKAGE]
    listing = problems_under(*paths)
    print("\n".join(listing))
    print(f"{len(listing)} problems", file=sys.stderr)
