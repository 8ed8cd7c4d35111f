"""Files written whole or not at all: a temporary file beside the target, flushed, then renamed into place."""

from __future__ import annotations

import os
import secrets
from pathlib import Path


def new_temporary_file(directory: Path, name: str) -> Path:
    """
    A new empty file ``.<name>.<random>.tmp`` in ``directory``, with the permissions of a plain ``open`` (0666 less
    the umask, which the kernel applies). Not ``mkstemp``: its 0600 would survive the rename; and not by reading
    the umask, which means setting it, for every thread of the process.

    :param directory: where the target will be (a rename stays within one file system)
    :param name: the target's file name
    :return: the temporary file's path
    """
    while True:
        path = directory / f".{name}.{secrets.token_hex(6)}.tmp"
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except FileExistsError:
            continue
        return path


def sync_directory(directory: Path) -> None:
    """Flush ``directory``'s own entries (a rename into it) to disk."""
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def write_atomic(path: Path, data: bytes) -> None:
    """
    Write ``data`` to ``path`` whole or not at all, also across a power loss: the data and the rename are on disk
    when this returns.

    :param path: the target (its folder is created)
    :param data: its new contents
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = new_temporary_file(path.parent, path.name)
    try:
        with open(tmp, "wb") as file:
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    sync_directory(path.parent)
