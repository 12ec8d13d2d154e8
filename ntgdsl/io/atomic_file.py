"""Files that appear whole or not at all: written under a temporary name next to the target, then renamed.

Used for every file ntg writes for later reading (MCAP logs, the comparison report and its figures, exports) and
every folder (:func:`atomic_dir`: a rosbag2 bag, QGroundControl plans), so an interrupted run never leaves a
truncated file under the final name, and a failed rewrite leaves the previous file as it was.
"""

from __future__ import annotations

import os
import secrets
import shutil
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


@contextmanager
def atomic_dir(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A new folder that becomes ``path`` when the ``with`` block ends without an exception.

    The block is given a path of the same name inside a hidden temporary folder next to ``path``, which does not
    exist yet (tools such as rosbag2 writers create their own folder, and name their files after it). A folder of
    that name already there is replaced whole (moved aside, then removed once the new one is in place); on any
    exception the partial folder is removed and ``path`` is left as it was.

    Raises
    ------
    OSError
        The folder cannot be made or renamed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    work = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    work.mkdir()
    try:
        yield work / path.name
        old = work / ".old"
        if path.exists():
            os.replace(path, old)
        try:
            os.replace(work / path.name, path)
        except OSError:
            if old.exists():
                os.replace(old, path)  # the folder as it was
            raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
