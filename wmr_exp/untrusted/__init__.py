"""Bounded, non-blocking readers for files that may be hostile (an archive, a sweep folder).

Every reader here opens only a regular file (``O_NOFOLLOW | O_NONBLOCK``, then ``fstat``: no
FIFO, device, socket or symbolic link is ever read or waited on), reached by a relative path
inside a given root with no ``..``, no absolute part and no symbolic link on the way (each
folder opened with ``O_NOFOLLOW`` relative to the last), and caps what it reads before it
parses: bytes first, then JSON's nesting depth and number of values (scanned before
``json.loads``), YAML's depth, aliases and alias-expanded size (from its events, before any
object is built; explicit tags refused), parquet's rows, columns and uncompressed sizes from the
footer and from every page's own header, then the decoded size of every string column from its
dictionary before one string is materialised (:mod:`.parquet`). Every refusal is an
:class:`Unsafe` whose ``str()`` is one line; a cap exceeded is a :class:`TooLarge` with ``key``,
``value`` and ``limit``. Nothing of wmr_exp's layers is imported here.
"""

from .files import (  # noqa: F401 - one API
    SHOWN,
    MiB,
    Missing,
    TooLarge,
    Unsafe,
    check_rel,
    inside,
    load_json_bounded,
    load_yaml_bounded,
    open_inside,
    open_regular,
    read_bounded,
    read_inside,
    read_json,
    read_run_file,
    read_run_json,
    read_run_yaml,
    shown,
    yaml_shape,
)
from .parquet import check_pages, check_parquet_metadata, read_parquet_bounded, read_parquet_kv  # noqa: F401 - one API
