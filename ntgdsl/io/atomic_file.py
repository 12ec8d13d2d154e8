"""Files that appear whole or not at all: written under a temporary name next to the target, then renamed.

Used for every file ntg writes for later reading (MCAP logs, the comparison report and its figures),
so an interrupted run never leaves a truncated file under the final name, and a failed rewrite
leaves the previous file as it was.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


@contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A new binary file that becomes ``path`` when the ``with`` block ends without an exception.

    The data goes to a fresh hidden file in the same directory, ``.<name>.<pid>.<random>.tmp``, created
    with the usual permissions (0666 less the umask, like any new file). At the end of the block it is
    flushed, synced to disk and renamed over ``path`` (replacing it); on any exception, Ctrl-C
    included, it is removed and ``path`` is left untouched. Missing parent directories are created.

    Raises
    ------
    OSError
        The file cannot be created, written or renamed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    f = tmp.open("xb")  # "x": a name nobody else uses; created with the umask's permissions
    done = False
    try:
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        done = True
    finally:
        if not done:
            tmp.unlink(missing_ok=True)
