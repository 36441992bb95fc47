"""Reading a source file (``.tops`` or PDDL): regular files only, bounded, UTF-8."""

from __future__ import annotations

import os
import stat

__all__ = ["MAX_SOURCE_BYTES", "normalise_newlines", "read_source"]

MAX_SOURCE_BYTES = 64 * 1024 * 1024
"""The largest source file read (64 MiB: a 10,000-TOP domain is 0.5 MB); larger ones are refused."""


def normalise_newlines(text: str) -> str:
    """``text`` with every line end as ``\\n``: a Windows ``\\r\\n`` and a lone ``\\r`` (old Mac
    OS, some editors) both end a line, so a comment never runs on into the next line."""
    if "\r" not in text:
        return text
    return text.replace("\r\n", "\n").replace("\r", "\n")


def read_source(path: str, *, keep_newlines: bool = False) -> str:
    """The text of a source file: a regular file, at most :data:`MAX_SOURCE_BYTES`, UTF-8 (a
    byte-order mark is dropped), line ends made ``\\n`` (:func:`normalise_newlines`; kept as
    they are with ``keep_newlines``, for ``fmt`` to see what it rewrites); anything else raises
    :class:`OSError` with the reason, so a FIFO, a device or ``/dev/zero`` is refused before a
    byte is read."""
    mode = os.stat(path).st_mode
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(21, "Is a directory")
    if not stat.S_ISREG(mode):  # before opening: a FIFO would block there
        raise OSError("not a regular file")
    with open(path, "rb") as handle:
        info = os.fstat(handle.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise OSError("not a regular file")
        if info.st_size > MAX_SOURCE_BYTES:
            raise OSError(
                f"{info.st_size:,} bytes, more than the {MAX_SOURCE_BYTES:,} a source may have"
            )
        data = handle.read(MAX_SOURCE_BYTES + 1)
    if len(data) > MAX_SOURCE_BYTES:
        raise OSError(f"more than the {MAX_SOURCE_BYTES:,} bytes a source may have")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise OSError(f"not UTF-8 text ({exc.reason})") from None
    return text if keep_newlines else normalise_newlines(text)
