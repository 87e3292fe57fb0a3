"""Bounded, non-blocking readers of regular files inside a root, and bounded JSON and YAML;
see the package docstring."""


from __future__ import annotations

import errno
import json
import os
import re
import stat
from pathlib import Path

SHOWN = 120  # characters of untrusted text a message quotes
MiB = 2**20


class Unsafe(ValueError):
    """A file or value that is not read; ``str()`` is one line saying why."""

    def __init__(self, message: str, *, key: str | None = None, value=None, limit=None):
        super().__init__(message)
        self.key, self.value, self.limit = key, value, limit


class Missing(Unsafe):
    """A file or folder that is not there (``str()``: its name, then "missing")."""


class TooLarge(Unsafe):
    """A cap exceeded: ``what`` (the file), ``key`` (what was measured), ``value`` and ``limit``."""

    def __init__(self, what: str, key: str, value, limit, hint: str = ""):
        text = f"{what}: {key} {_amount(key, value)}, more than the limit {_amount(key, limit)}"
        super().__init__(text + (f" ({hint})" if hint else ""), key=key, value=value, limit=limit)


def _amount(key: str, n) -> str:
    if isinstance(n, (int, float)) and "bytes" in key:
        return f"{n / MiB:.1f} MiB" if n >= MiB else f"{int(n)} B"
    return f"{n:,}" if isinstance(n, int) else str(n)


def shown(text, limit: int = SHOWN) -> str:
    """``text`` as one printable line of at most ``limit`` characters (escapes, no terminal codes)."""
    text = str(text)
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[: limit * 2])
    return out if len(out) <= limit and len(text) <= limit * 2 else out[: limit - 1] + "…"


# ---------------------------------------------------------------- paths and files

def check_rel(name) -> str:
    """``name`` if it is a relative POSIX path with no empty, ``.`` or ``..`` part; else Unsafe."""
    if not isinstance(name, str):
        raise Unsafe(f"not a path: {shown(repr(name), 60)}")
    parts = name.split("/")
    if (not name or name.startswith("/") or "\\" in name or "\x00" in name
            or any(p in ("", ".", "..") for p in parts)):
        raise Unsafe(f"unsafe path {shown(repr(name), 80)} (absolute, '..', or empty parts)")
    return name


def inside(root: Path, name, kind: str = "any") -> Path:
    """``root / name`` after checking that ``name`` is a safe relative path, that no part of it is
    a symbolic link and that it exists as ``kind`` ("file", "dir" or "any"); else Unsafe.
    (For a path handed to a library; the readers below open through :func:`open_inside`.)"""
    check_rel(name)
    path = Path(root)
    for part in name.split("/"):
        path = path / part
        try:
            st = os.lstat(path)
        except OSError:
            raise Unsafe(f"{shown(name, 80)}: missing") from None
        if stat.S_ISLNK(st.st_mode):
            raise Unsafe(f"{shown(name, 80)}: a symbolic link (not followed)")
    if kind == "file" and not stat.S_ISREG(st.st_mode):
        raise Unsafe(f"{shown(name, 80)}: not a regular file")
    if kind == "dir" and not stat.S_ISDIR(st.st_mode):
        raise Unsafe(f"{shown(name, 80)}: not a folder")
    return path


_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_FILE = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC


def _kind(mode: int) -> str:
    return ("a symbolic link (not followed)" if stat.S_ISLNK(mode) else "a FIFO (not read)" if stat.S_ISFIFO(mode)
            else "a device (not read)" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
            else "a socket (not read)" if stat.S_ISSOCK(mode) else "a folder" if stat.S_ISDIR(mode)
            else "not a regular file")


def open_regular(name: str, dir_fd: int | None, shown_as: str) -> int:
    """An fd of the regular file ``name`` (in the folder ``dir_fd``, or a path when None), never
    following a link nor blocking; ``shown_as`` names it in the Unsafe raised otherwise."""
    try:
        st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except OSError as exc:
        raise (Missing if exc.errno == errno.ENOENT else Unsafe)(
            f"{shown_as}: {'missing' if exc.errno == errno.ENOENT else exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise Unsafe(f"{shown_as}: {_kind(st.st_mode)}")
    try:
        fd = os.open(name, _FILE, dir_fd=dir_fd)
    except OSError as exc:
        raise Unsafe(f"{shown_as}: cannot be read ({exc.strerror})") from None
    now = os.fstat(fd)
    if not stat.S_ISREG(now.st_mode) or (now.st_dev, now.st_ino) != (st.st_dev, st.st_ino):
        os.close(fd)
        raise Unsafe(f"{shown_as}: replaced while being opened (not read)")
    return fd


def open_inside(root: Path, name: str) -> int:
    """An fd of the regular file ``root/name``: ``name`` a safe relative path, each folder on the
    way opened without following a symbolic link (no check-then-open race); Unsafe otherwise."""
    check_rel(name)
    *folders, leaf = name.split("/")
    try:
        fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as exc:
        raise Unsafe(f"{shown(root, 80)}: cannot be opened ({exc.strerror})") from None
    try:
        for i, part in enumerate(folders):
            try:
                nfd = os.open(part, _DIR, dir_fd=fd)
            except OSError as exc:
                try:
                    why = _kind(os.stat(part, dir_fd=fd, follow_symlinks=False).st_mode)
                except OSError:
                    why = "missing" if exc.errno == errno.ENOENT else exc.strerror
                raise (Missing if why == "missing" else Unsafe)(
                    f"{shown('/'.join(folders[: i + 1]), 80)}: {why}") from None
            os.close(fd)
            fd = nfd
        return open_regular(leaf, fd, shown(name, 80))
    finally:
        os.close(fd)


def _read_fd(fd: int, limit: int, what: str) -> bytes:
    with os.fdopen(fd, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > limit:
            raise TooLarge(what, "bytes", size, limit)
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise TooLarge(what, "bytes", len(data), limit)
    return data


def read_bounded(path: Path, limit: int, what: str | None = None) -> bytes:
    """The bytes of the regular file ``path`` (its last part not a symbolic link), at most ``limit``."""
    what = what or shown(Path(path).name, 80)
    return _read_fd(open_regular(str(path), None, what), limit, what)


def read_inside(root: Path, name: str, limit: int) -> bytes:
    """The bytes of the regular file ``root/name`` (:func:`open_inside`), at most ``limit``."""
    return _read_fd(open_inside(root, name), limit, shown(name, 80))


def read_run_file(sweep_dir: Path, run_dir, name: str, cap: int) -> bytes:
    """A run's file, ``sweep_dir/run_dir/name``, where ``run_dir`` (e.g. a ``metrics.parquet``
    cell) must name a folder inside the sweep: relative, no ``..``, no symbolic link on the way;
    the file must be regular (no FIFO: never blocks) and at most ``cap`` bytes. Unsafe otherwise."""
    return read_inside(sweep_dir, f"{check_rel(run_dir)}/{check_rel(name)}", cap)


def read_run_json(sweep_dir: Path, run_dir, name: str, cap: int = MiB, **caps):
    """A run's JSON file (:func:`read_run_file`, then :func:`load_json_bounded`), e.g. provenance.json."""
    return load_json_bounded(read_run_file(sweep_dir, run_dir, name, cap), shown(f"{run_dir}/{name}", 100), **caps)


def read_run_yaml(sweep_dir: Path, run_dir, name: str, cap: int = MiB, **caps):
    """A run's YAML file (:func:`read_run_file`, then :func:`load_yaml_bounded`), e.g. config.yaml."""
    return load_yaml_bounded(read_run_file(sweep_dir, run_dir, name, cap), shown(f"{run_dir}/{name}", 100), **caps)


# ---------------------------------------------------------------- JSON

_JSON_STRING = re.compile(rb'"[^"\\]*+(?:\\.[^"\\]*+)*+"', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")
_OPEN = (ord("["), ord("{"))


def _max_depth(brackets: bytes, chunk: int = 1 << 20) -> int:
    import numpy as np

    depth = peak = 0
    for i in range(0, len(brackets), chunk):
        a = np.frombuffer(brackets, np.uint8, count=min(chunk, len(brackets) - i), offset=i)
        steps = np.where((a == _OPEN[0]) | (a == _OPEN[1]), 1, -1).astype(np.int64)
        run = np.cumsum(steps) + depth
        peak, depth = max(peak, int(run.max())), int(run[-1])
    return peak


def load_json_bounded(data: bytes, what: str, max_depth: int = 64, max_values: int = 1_000_000):
    """``json.loads(data)`` once its nesting depth (at most ``max_depth``) and number of values
    (objects, arrays and items: at most ``max_values``) are known from a scan of its brackets
    and commas outside strings: no RecursionError, no memory beyond what those caps allow.
    NaN and Infinity are read, as Python's json writes them."""
    if isinstance(data, str):
        data = data.encode("utf-8", "surrogatepass")
    bare = _JSON_STRING.sub(b'""', data)
    values = bare.count(b",") + bare.count(b"[") + bare.count(b"{") + 1
    if values > max_values:
        raise TooLarge(what, "JSON values", values, max_values)
    depth = _max_depth(bare.translate(None, _NOT_BRACKETS))
    del bare
    if depth > max_depth:
        raise TooLarge(what, "JSON nesting depth", depth, max_depth)
    try:
        return json.loads(data)
    except (ValueError, RecursionError) as exc:  # RecursionError: cannot happen after the scan
        raise Unsafe(f"{what}: not valid JSON ({shown(exc, 80)})") from None


def read_json(path: Path, limit: int, what: str | None = None, **caps):
    """A regular file's JSON value (:func:`read_bounded`, then :func:`load_json_bounded`)."""
    what = what or shown(Path(path).name, 80)
    return load_json_bounded(read_bounded(path, limit, what), what, **caps)


# ---------------------------------------------------------------- YAML

def _yaml_loader():
    import yaml

    return getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def yaml_shape(data: bytes, what: str, max_depth: int = 64, max_aliases: int = 100,
               max_nodes: int = 100_000) -> int:
    """The number of values ``data`` holds with every alias expanded, from its events alone (no
    object built); Unsafe for an explicit tag, a recursive or unknown alias, or a cap exceeded:
    depth (aliases expanded), aliases used, values."""
    import yaml
    from yaml.events import (
        AliasEvent,
        CollectionEndEvent,
        CollectionStartEvent,
        NodeEvent,
    )

    anchors: dict[str, tuple[int, int]] = {}  # anchor -> (values, depth) of its node, expanded
    stack: list[list] = []  # open collections: [values, deepest below, anchor]
    total = aliases = 0

    def add(n: int, below: int) -> None:
        nonlocal total
        total += n
        if total > max_nodes:
            raise TooLarge(what, "YAML values (aliases expanded)", total, max_nodes)
        if len(stack) + below > max_depth:
            raise TooLarge(what, "YAML nesting depth (aliases expanded)", len(stack) + below, max_depth)
        if stack:
            stack[-1][0] += n
            stack[-1][1] = max(stack[-1][1], below + 1)

    try:
        for ev in yaml.parse(data, Loader=_yaml_loader()):
            if isinstance(ev, AliasEvent):
                aliases += 1
                if aliases > max_aliases:
                    raise TooLarge(what, "YAML aliases", aliases, max_aliases)
                if ev.anchor not in anchors:
                    raise Unsafe(f"{what}: alias *{shown(ev.anchor, 40)} names no finished node (recursive or "
                                 "undefined): not read")
                add(*anchors[ev.anchor])
            elif isinstance(ev, NodeEvent):
                if getattr(ev, "tag", None) not in (None, "!"):
                    raise Unsafe(f"{what}: explicit YAML tag {shown(ev.tag, 60)} at line "
                                 f"{ev.start_mark.line + 1 if ev.start_mark else '?'} (tags are not read)")
                if isinstance(ev, CollectionStartEvent):
                    add(1, 0)
                    stack.append([0, 0, ev.anchor])
                else:
                    add(1, 0)
                    if ev.anchor is not None:
                        anchors[ev.anchor] = (1, 0)
            elif isinstance(ev, CollectionEndEvent):
                n, below, anchor = stack.pop()
                if anchor is not None:
                    anchors[anchor] = (n + 1, below + 1)
    except yaml.YAMLError as exc:
        raise Unsafe(f"{what}: not valid YAML ({shown(' '.join(str(exc).split()), 100)})") from None
    return total


def load_yaml_bounded(data: bytes, what: str, max_depth: int = 64, max_aliases: int = 100,
                      max_nodes: int = 100_000):
    """``yaml.safe_load(data)`` once :func:`yaml_shape` has bounded it (depth, aliases, values,
    no tags); Unsafe otherwise (an integer past Python's digit limit included)."""
    import yaml

    yaml_shape(data, what, max_depth, max_aliases, max_nodes)
    try:
        return yaml.load(data, Loader=_yaml_loader())
    except (yaml.YAMLError, ValueError, RecursionError) as exc:
        raise Unsafe(f"{what}: not valid YAML ({shown(' '.join(str(exc).split()), 100)})") from None
