"""Reading a user's file without trusting what the name points to: a FIFO would block a reader
forever and ``/dev/zero`` never ends, so only regular files are read, and no more than a limit."""

from __future__ import annotations

import os
import stat
from pathlib import Path


class Unusable(OSError):
    """A path that cannot be read as a file: its ``strerror`` says why, quoting none of its contents."""


def regular(path: str | Path) -> Path:
    """``path`` when it names a regular file (links followed), else :class:`Unusable`."""
    text = str(path)
    if "\0" in text:
        raise Unusable(0, "the name holds a NUL character")
    try:
        mode = os.stat(text).st_mode
    except OSError as exc:
        raise Unusable(exc.errno or 0, exc.strerror or "cannot be read") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a pipe" if stat.S_ISFIFO(mode) else "a device or socket"
        raise Unusable(0, f"not a regular file ({kind})")
    return Path(text)


def read_text(path: str | Path, max_bytes: int) -> str:
    """The text of a regular file of at most ``max_bytes`` bytes (:class:`Unusable` otherwise);
    at most ``max_bytes + 1`` bytes are read whatever the file claims."""
    with open(regular(path), "rb") as f:
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise Unusable(0, f"over the size limit of {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise Unusable(0, "not a UTF-8 text file") from None
