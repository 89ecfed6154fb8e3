"""The one YAML loader of volpipe: plain data only, bounded, no silent surprises.

Scenes, workflow configs, sweep configs, ``--set`` values and the explorer's
*Load scene* all parse through :func:`load_yaml`. On top of PyYAML's ``SafeLoader``
it

* reads YAML 1.2 floats (``1e-3`` and ``3.4e4`` are numbers, not strings) and
  leaves dates as strings (``2018-06-01`` is text: scenes hold no timestamps);
* composes the node graph first and checks it *before* anything is constructed:
  - a mapping with the same key twice is an error (PyYAML keeps the last silently);
  - aliases may not expand the document beyond :data:`MAX_NODES` nodes (an
    "alias bomb" of a few hundred bytes would otherwise grow to gigabytes), and
    an alias inside its own anchor (a recursive structure) is an error;
  - only the plain tags (null, bool, int, float, str, seq, map, merge ``<<``) are
    allowed: ``!!binary``, ``!!set``, ``!!timestamp`` or an application tag
    (``!foo``) are errors.

Every error is a :class:`YAMLInputError` naming the source (file), the line and
column, what was found and what is expected. See ``docs/hostile.md``.
"""
from __future__ import annotations

import re

import yaml

from .errors import YAMLInputError

__all__ = ["load_yaml", "read_yaml", "YAMLInputError", "MAX_NODES", "ALLOWED_TAGS"]

#: Most nodes a document may hold with its aliases expanded (a long scene has a few thousand).
MAX_NODES = 100_000
_T = "tag:yaml.org,2002:"
ALLOWED_TAGS = tuple(_T + t for t in ("null", "bool", "int", "float", "str", "seq", "map", "merge"))
_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X)


class _Loader(yaml.SafeLoader):
    """SafeLoader + YAML 1.2 floats, no implicit timestamps, alias lines recorded."""

    yaml_implicit_resolvers = {k: [r for r in v if r[0] != _T + "timestamp"]
                               for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def __init__(self, stream) -> None:
        super().__init__(stream)
        self.alias_marks: dict[int, list] = {}   # id(node) → marks of the aliases naming it

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            node = super().compose_node(parent, index)
            self.alias_marks.setdefault(id(node), []).append((event.anchor, event.start_mark))
            return node
        return super().compose_node(parent, index)


_Loader.add_implicit_resolver(_T + "float", _FLOAT, list("-+0123456789."))


def _where(source: str, mark) -> str:
    return f"{source}: line {mark.line + 1}, column {mark.column + 1}"


def _check(root, loader: _Loader, source: str) -> None:
    """Duplicate keys, tags, recursion and the expanded size, on the composed graph."""
    size: dict[int, int] = {}
    open_: set[int] = set()

    def visit(node) -> int:
        key = id(node)
        if key in size:
            return size[key]
        if key in open_:
            anchor, mark = loader.alias_marks.get(key, [("?", node.start_mark)])[-1]
            raise YAMLInputError(f"{_where(source, mark)}: alias *{anchor} refers to a node that "
                                 "contains it (a recursive structure); expected plain data")
        if node.tag not in ALLOWED_TAGS:
            raise YAMLInputError(f"{_where(source, node.start_mark)}: tag {node.tag!r} is not "
                                 "allowed; expected plain YAML values (numbers, strings, booleans, "
                                 "null, lists, mappings), e.g. no !!binary or application tags")
        open_.add(key)
        n = 1
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for k, v in node.value:
                if isinstance(k, yaml.ScalarNode) and k.tag != _T + "merge":
                    ident = (k.tag, k.value)
                    if ident in seen:
                        raise YAMLInputError(
                            f"{_where(source, k.start_mark)}: duplicate key {k.value!r} (first at "
                            f"line {seen[ident].line + 1}); expected each key once per mapping")
                    seen[ident] = k.start_mark
                n += visit(k) + visit(v)
        elif isinstance(node, yaml.SequenceNode):
            for v in node.value:
                n += visit(v)
        open_.discard(key)
        size[key] = n
        if n > MAX_NODES:
            marks = loader.alias_marks.get(key)
            at = (f"{_where(source, marks[0][1])}: alias *{marks[0][0]}" if marks
                  else f"{_where(source, node.start_mark)}: this node")
            raise YAMLInputError(f"{at} expands to {n} nodes or more with its aliases, more than "
                                 f"the {MAX_NODES} allowed (an alias bomb?); expected plain data "
                                 "with few aliases")
        return n

    visit(root)


def load_yaml(text: str | bytes, *, source: str = "<yaml>"):
    """Parse one YAML document into plain Python data (dict, list, str, int, float, bool, None).

    Parameters
    ----------
    text : str or bytes
        The document (bytes must be UTF-8).
    source : str
        What to call it in errors (a file name, ``--set render.step``, ``uploaded scene``).

    Returns
    -------
    object
        The document's value; ``None`` for an empty document.

    Raises
    ------
    YAMLInputError
        Syntax error, duplicate key, an alias expansion beyond :data:`MAX_NODES` nodes or a
        recursive alias, a tag outside :data:`ALLOWED_TAGS`, nesting too deep for the
        parser, or bytes that are not UTF-8; the message gives the line.
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise YAMLInputError(f"{source}: byte {exc.start} is not UTF-8; expected UTF-8 text") from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check(node, loader, source)
        return loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = _where(source, mark) if mark is not None else source
        what = " ".join(s for s in (exc.context, exc.problem) if s)
        raise YAMLInputError(f"{at}: not valid YAML ({what})") from None
    except yaml.YAMLError as exc:
        raise YAMLInputError(f"{source}: not valid YAML ({exc})") from None
    except RecursionError:
        raise YAMLInputError(f"{source}: nested deeper than the parser can follow (line "
                             f"{loader.line + 1}); expected plain data a few levels deep") from None
    finally:
        loader.dispose()


def read_yaml(path, *, what: str = "file"):
    """:func:`load_yaml` of a file.

    Parameters
    ----------
    path : path-like
        The YAML file.
    what : str
        What the file is (``'scene file'``), for messages.

    Returns
    -------
    object
        The document's value; ``None`` for an empty file.

    Raises
    ------
    FileNotFoundError
        Naming ``what`` and the path, for a missing file, a directory or a symlink loop.
    YAMLInputError
        As :func:`load_yaml`, naming the file.
    """
    from .io._common import require_file
    p = require_file(path, what=what)
    return load_yaml(p.read_bytes(), source=str(p))
