"""Files rltops writes and reads back: atomic writes (a crash or Ctrl-C never leaves a
half-written file behind), bounded reads of regular files only, and the folder lock that keeps
a second writer out of a results folder."""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import os
import re
import shutil
import stat
import sys
import tempfile
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    """The process's umask, read without changing it where Linux tells it (``/proc``); else
    set and restored under a lock, so the threads that write results never see it at 0."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        umask = os.umask(0o077)
        os.umask(umask)
    return umask


def file_mode(target: Path, new: int = 0o666) -> int:
    """The mode ``target`` has, or what a new one gets (``new & ~umask``); public: a writer
    outside this module (the video's ffmpeg output) gives its file the same mode."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        return new & ~_umask()


@functools.cache
def _libc() -> ctypes.CDLL | None:
    """Linux's C library, found once per process (``find_library`` runs ``ldconfig``)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None


def libc_function(name: str) -> Any:
    """A function of Linux's C library (``syncfs``, ``renameat2``, ``prctl``), or None where
    the platform or the library has none: the one place that looks for libc."""
    return getattr(_libc(), name, None)


def _write_temporary(target: Path, data: bytes, *, sync: bool) -> str:
    """``data`` in a new temporary file beside ``target`` (flushed to disk with ``sync``)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, file_mode(target))
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            if sync:
                os.fsync(handle.fileno())
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return tmp


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to a temporary file in the same folder, then rename it over ``path``.

    The file keeps the permissions it had; a new file gets the usual ``0o666 & ~umask``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _write_temporary(target, data, sync=True)
    try:
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


_SYNCFS = libc_function("syncfs")
"""Linux's ``syncfs(fd)``: flush one file system."""
_RENAMEAT2 = libc_function("renameat2")
"""Linux's ``renameat2``, for ``RENAME_EXCHANGE``: two folders swapped in one step."""
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def atomic_write_folder(folder: Path, files: Mapping[str, bytes]) -> None:
    """Write ``files`` (names relative to ``folder``) as a whole new ``folder``.

    They are written into a hidden sibling folder (with the mode of the folder they replace,
    or a new folder's ``0o777 & ~umask``) and flushed to disk, then the sibling is swapped
    with ``folder`` in one step where Linux offers ``renameat2`` (elsewhere two renames), so
    ``folder`` always holds the complete old files or the complete new ones, never a mix.
    """
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        _write_flushed([(staging / name, data) for name, data in files.items()])
        os.chmod(staging, file_mode(folder, 0o777))
        _swap_in(staging, folder)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _write_flushed(files: list[tuple[Path, bytes]]) -> None:
    """New files, written straight into a folder nobody sees yet, then on disk: one ``syncfs``
    where Linux offers it (one flush for all), else an ``fsync`` each."""
    for path, data in files:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "xb") as handle:
            handle.write(data)
            if _SYNCFS is None:
                handle.flush()
                os.fsync(handle.fileno())
    if _SYNCFS is None or not files:
        return
    fd = os.open(files[0][0], os.O_RDONLY)
    try:
        if _SYNCFS(fd) == 0:
            return
    finally:
        os.close(fd)
    for path, _data in files:  # syncfs refused: one file at a time
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _swap_in(staging: Path, folder: Path) -> None:
    """Put the complete folder ``staging`` at ``folder``; an old one there goes, in one step."""
    if not folder.exists():
        os.rename(staging, folder)
        return
    if _RENAMEAT2 is not None:
        done = _RENAMEAT2(
            _AT_FDCWD, os.fsencode(staging), _AT_FDCWD, os.fsencode(folder), _RENAME_EXCHANGE
        )
        if done == 0:  # staging now holds the old folder
            shutil.rmtree(staging, ignore_errors=True)
            return
    old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.old.", dir=folder.parent))
    try:
        os.rename(folder, old / folder.name)
        os.rename(staging, folder)
    except BaseException:  # between the two renames: the old folder goes back, whole
        if not folder.exists() and (old / folder.name).exists():
            os.rename(old / folder.name, folder)
        raise
    finally:
        if folder.exists():
            shutil.rmtree(old, ignore_errors=True)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def writable_folder(path: str | os.PathLike[str], what: str = "--out") -> Path:
    """Make the folder ``path`` and check a file can be written in it, before any work starts.

    A path that is a file, an unwritable or read-only place: a one-line
    :class:`~rltops.errors.UsageError` naming ``what`` (the option), never a traceback later.
    """
    from rltops.errors import UsageError

    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{what} {folder}: it is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".rltops-check.", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise UsageError(f"{what} {folder}: cannot write there ({exc.strerror or exc})") from None
    return folder


def writable_file(path: str | os.PathLike[str], what: str) -> Path:
    """Check the file ``path`` can be written (its folder made and writable; not a folder)."""
    from rltops.errors import UsageError

    target = Path(path)
    if target.is_dir():
        raise UsageError(f"{what} {target}: it is a folder, not a file")
    try:
        writable_folder(target.parent, what)
    except UsageError as exc:
        reason = str(exc).split(": ", 1)[-1]
        raise UsageError(f"{what} {target}: its folder {target.parent}: {reason}") from None
    return target


MAX_RECORD_BYTES = 256 * 1024 * 1024
"""The largest record rltops reads back (a run file, a manifest): 256 MiB; larger is refused."""

MAX_SMALL_RECORD_BYTES = 4 * 1024 * 1024
"""The largest small record read back (``fingerprint.json``, ``timing.json``, a marker)."""


class FileRefused(OSError):
    """A file that is not read: not a regular file (a FIFO, a device, a folder) or too large.

    Its text is one line naming the file, so callers show it as it is."""


def _refuse(path: str | os.PathLike[str], mode: int) -> FileRefused:
    kind = (
        "a folder"
        if stat.S_ISDIR(mode)
        else "a FIFO"
        if stat.S_ISFIFO(mode)
        else "a device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "not a regular file"
    )
    return FileRefused(f"{os.fspath(path)}: {kind}, not a regular file: it is not read")


def read_regular(path: str | os.PathLike[str], limit: int = MAX_RECORD_BYTES) -> bytes:
    """The bytes of ``path`` if it is a regular file (a link to one is followed) of at most
    ``limit`` bytes; else :class:`FileRefused`, before a byte is read: a FIFO never blocks
    and ``/dev/zero`` never fills the memory.  The one reader of rltops's records."""
    mode = os.stat(path).st_mode
    if not stat.S_ISREG(mode):  # checked before opening: opening a FIFO would block
        raise _refuse(path, mode)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(handle.fileno())  # it may have been swapped since the stat
        if not stat.S_ISREG(info.st_mode):
            raise _refuse(path, info.st_mode)
        if info.st_size > limit:
            raise FileRefused(
                f"{os.fspath(path)}: {info.st_size:,} bytes, more than the {limit:,} it may have"
            )
        data = handle.read(limit + 1)
    if len(data) > limit:  # it grew while it was read
        raise FileRefused(f"{os.fspath(path)}: more than the {limit:,} bytes it may have")
    return data


def read_regular_text(path: str | os.PathLike[str], limit: int = MAX_RECORD_BYTES) -> str:
    """:func:`read_regular`, decoded as UTF-8 (a :class:`UnicodeDecodeError` if it is not)."""
    return read_regular(path, limit).decode("utf-8")


def is_regular(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a regular file (after links), without opening it."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False


LOCK_NAME = ".rltops-lock"
"""The lock file a writer holds in a results or library folder (never removed: see
:func:`folder_lock`); every check of what a folder holds passes it over."""

_HELD: dict[str, tuple[int, int]] = {}
"""Locks this process holds: real path of the folder → (file descriptor, holders)."""
_HELD_LOCK = threading.Lock()


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike[str], what: str = "--out") -> Iterator[Path]:
    """Hold an exclusive ``flock`` on ``folder``'s :data:`LOCK_NAME` for the block: a second
    writer (another process) is refused with a :class:`~rltops.errors.UsageError` naming the
    holder's pid.  The kernel drops the lock when the holder exits, however it ends (a crash,
    SIGKILL), so a stale lock file never blocks anyone.  Re-entrant within one process."""
    import fcntl

    from rltops.errors import UsageError

    key = os.path.realpath(folder)
    with _HELD_LOCK:
        held = _HELD.get(key)
        if held is not None:
            _HELD[key] = (held[0], held[1] + 1)
    if held is None:
        path = Path(folder) / LOCK_NAME
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        except OSError as exc:
            raise UsageError(f"{what} {folder}: cannot lock it ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise UsageError(
                f"{what} {folder} is in use by another rltops (pid {holder}), which is writing "
                f"there; wait for it to finish or use another {what}"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        with _HELD_LOCK:
            _HELD[key] = (fd, 1)
    try:
        yield Path(folder)
    finally:
        with _HELD_LOCK:
            fd, count = _HELD[key]
            if count > 1:
                _HELD[key] = (fd, count - 1)
            else:
                del _HELD[key]
                fcntl.flock(fd, fcntl.LOCK_UN)  # also for forked workers holding a copy
                os.close(fd)


_LEFTOVER = re.compile(
    r"\.(?:run-\d{3,}|[\w.-]+\.(?:csv|json|md|png|svg|gif|mp4|toml|tops|txt))"
    r"\.(?:old\.)?[a-z0-9_]{8}(?:\.tmp)?|\.rltops-check\.[a-z0-9_]{8}"
)
"""Names of the temporary entries :func:`atomic_write_bytes`, :func:`atomic_write_folder` and
:func:`writable_folder` make beside what rltops writes (``.trials.csv.XXXXXXXX.tmp``, a
library's ``.run-000.XXXXXXXX`` and ``.run-000.old.XXXXXXXX``, ``.rltops-check.XXXXXXXX``):
only such names, so nothing else of a folder is ever taken."""


def remove_leftovers(folder: str | os.PathLike[str], depth: int = 2) -> list[Path]:
    """Remove the temporary files and folders an atomic write left in ``folder`` (and in its
    subfolders down to ``depth`` levels, hidden ones never entered) when its process was
    killed (SIGKILL) mid-write; the removed paths.  Call it only while holding
    :func:`folder_lock`, so no live writer's temporary is taken."""
    removed: list[Path] = []
    top = os.path.normpath(folder)
    for root, dirs, files in os.walk(top):
        here = Path(root)
        level = 0 if root == top else len(Path(root).relative_to(top).parts)
        for name in [*files, *dirs]:
            if not _LEFTOVER.fullmatch(name):
                continue
            path = here / name
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
            removed.append(path)
        dirs[:] = [d for d in dirs if level < depth and not d.startswith(".")]
    return removed
