"""Which config trees have passed their JSON schema before: a memo on disk, by content.

Importing ``jsonschema`` and building a draft 2020-12 validator costs a command-line process
0.07–0.09 s (measured on the 2-core development machine), as much as everything else it
does before its first sample apart from NumPy and Numba. A batch job validates the same
scene and config in every process, so :func:`volpipe.configkit.validate` asks this memo
first:

- The key is a SHA-256 over the schema and the tree, each written as canonical JSON
  (sorted keys). It is computed only for plain JSON trees: ``dict`` with ``str`` keys,
  ``list``, ``str``, ``int``, ``float``, ``bool`` and ``None``, exactly those types
  (a tuple, a subclass or a non-string key gives no key, and the tree is validated as
  usual), so two trees with one key are the same JSON document, which the same schema
  judges the same way.
- Only trees that passed are remembered (an empty file named by the key). A tree that fails
  is validated, and its error reported, every time.
- The memo lives in ``$VOLPIPE_CACHE_DIR/validated`` (default
  ``${XDG_CACHE_HOME:-~/.cache}/volpipe/validated``). ``VOLPIPE_CACHE_DIR`` set to the
  empty string turns it off. It is used only when that directory belongs to this user and
  nobody else may write to it (it is created with mode 0700), so another user cannot make
  a tree pass. It holds at most :data:`MAX_ENTRIES` keys; the older half goes when it is
  full.
- Any error reading or writing it only means validating as usual.

See docs/workflow.md ("Start-up cost and the Numba cache").
"""
from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Any, Mapping

__all__ = ["key", "known", "remember", "memo_dir", "MAX_ENTRIES", "ENV_DIR"]

ENV_DIR = "VOLPIPE_CACHE_DIR"
MAX_ENTRIES = 4096
_TAG = b"volpipe validated v1\n"
_SCHEMA_KEYS: dict[int, tuple[Mapping, bytes]] = {}  # id(schema) -> (schema, its digest)


class _NotPlainJSON(Exception):
    pass


def _plain(node: Any) -> None:
    """Raise :class:`_NotPlainJSON` unless ``node`` is made of the exact JSON types."""
    t = type(node)
    if t is dict:
        for k, v in node.items():
            if type(k) is not str:
                raise _NotPlainJSON
            _plain(v)
    elif t is list:
        for v in node:
            _plain(v)
    elif not (node is None or t in (str, int, float, bool)):
        raise _NotPlainJSON


def _canonical(node: Any) -> bytes:
    return json.dumps(node, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=True).encode()


def key(tree: Any, schema: Mapping) -> str | None:
    """The memo key of ``tree`` under ``schema``.

    Parameters
    ----------
    tree : JSON value
        The parsed config.
    schema : mapping
        Its JSON schema (a shared schema of :func:`volpipe.configkit.load_schema`, or any
        mapping of JSON values).

    Returns
    -------
    str or None
        64 hexadecimal digits; None when ``tree`` or ``schema`` is not plain JSON (see the
        module docstring).
    """
    try:
        _plain(tree)
        hit = _SCHEMA_KEYS.get(id(schema))
        if hit is None or hit[0] is not schema:
            _plain(schema)
            hit = (schema, hashlib.sha256(_canonical(schema)).digest())
            if len(_SCHEMA_KEYS) > 64:
                _SCHEMA_KEYS.clear()
            _SCHEMA_KEYS[id(schema)] = hit
        h = hashlib.sha256(_TAG)
        h.update(hit[1])
        h.update(_canonical(tree))
    except (_NotPlainJSON, RecursionError, ValueError, TypeError):
        return None
    return h.hexdigest()


def memo_dir(*, create: bool = False) -> Path | None:
    """The memo's directory, when it may be used.

    Parameters
    ----------
    create : bool
        Create it (mode 0700) when it does not exist.

    Returns
    -------
    Path or None
        None when turned off (``VOLPIPE_CACHE_DIR=``), absent (and ``create`` false),
        not creatable, not this user's, or writable by others.
    """
    root = os.environ.get(ENV_DIR)
    if root is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                                 ".cache")
        root = os.path.join(base, "volpipe")
    elif not root:
        return None
    d = Path(root) / "validated"
    try:
        if create:
            d.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = d.lstat()
    except OSError:
        return None
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
        return None
    return d


def known(k: str | None) -> bool:
    """Whether key ``k`` (:func:`key`) passed before.

    Parameters
    ----------
    k : str or None
        The key; None is never known.

    Returns
    -------
    bool
    """
    if k is None:
        return False
    d = memo_dir()
    return d is not None and (d / k).is_file()


def remember(k: str | None) -> None:
    """Record that key ``k`` passed (nothing for None, or when the memo cannot be used).

    Parameters
    ----------
    k : str or None
        The key (:func:`key`).
    """
    if k is None:
        return
    d = memo_dir(create=True)
    if d is None:
        return
    try:
        names = os.listdir(d)
        if len(names) >= MAX_ENTRIES:
            _drop_older_half(d, names)
        os.close(os.open(d / k, os.O_CREAT | os.O_WRONLY | os.O_NOFOLLOW, 0o600))
    except OSError:
        pass


def _drop_older_half(d: Path, names: list[str]) -> None:
    aged = []
    for n in names:
        try:
            aged.append((os.lstat(d / n).st_mtime, n))
        except OSError:
            pass
    for _, n in sorted(aged)[: len(aged) // 2 + 1]:
        try:
            os.unlink(d / n)
        except OSError:
            pass
