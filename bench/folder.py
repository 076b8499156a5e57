"""A results folder, held by one toppbench command at a time.

Two runs appending to one ``results.csv`` duplicate keys and lose rows (each rewrites the file
from its own snapshot when it puts the rows in order), and two reference computations double
``reference.csv``. So every command that writes into a results folder (``run``, ``reference``,
``report``, ``plot``) holds an exclusive ``flock`` on ``<folder>/.lock`` for as long as it
works; a second one stops at once, in one line. The kernel drops the lock when its holder
exits, however it exits, so a killed run never leaves the folder locked.
"""

from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path as FilePath

LOCK_NAME = ".lock"


class FolderError(Exception):
    """A results folder cannot be used (held by another command, not writable, a corrupt file).

    The message is one line saying what to do; the command line exits with code 2.
    """


@contextmanager
def locked_folder(directory: FilePath | str) -> Iterator[FilePath]:
    """Create ``directory`` if needed and hold its lock for the ``with`` block.

    Raises
    ------
    FolderError
        The folder cannot be created or written, or another command holds it.
    """
    directory = FilePath(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        descriptor = os.open(directory / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as error:
        raise FolderError(f"--results: cannot write into {directory}: {error.strerror or error}") from None
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(descriptor, 200, 0).decode("utf-8", "replace").strip() or "another process"
            raise FolderError(f"{directory} is in use by another toppbench command ({holder}); wait until it "
                              "ends, or give another --results") from None
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, f"pid {os.getpid()} since {time.strftime('%H:%M:%S')}\n".encode(), 0)
        yield directory
    finally:
        os.close(descriptor)  # releases the lock
