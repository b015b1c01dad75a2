"""An output folder held by one running command: a second writer is refused, naming the holder.

:func:`hold_folder` takes an exclusive ``flock`` on ``FOLDER/.mrafsc.lock`` (created without
following a link) and writes who holds it (command, process id, host, start time) into the file.
A second command into the same folder finds the lock taken and raises :class:`FolderInUse` with
that line before it writes anything. The kernel drops the lock when its process ends, however it
ends, so a killed command leaves no stale lock; the file is removed when the holder lets go.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from .errors import InputError

__all__ = ["LOCK_NAME", "FolderInUse", "hold_folder", "holder_of"]

#: The lock file's name inside a held folder.
LOCK_NAME = ".mrafsc.lock"

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock
    fcntl = None  # type: ignore[assignment]


class FolderInUse(InputError):
    """The output folder is held by another running mrafsc command."""


def holder_of(folder: str | Path) -> dict[str, object] | None:
    """What the lock file of ``folder`` says of its holder (None if there is none or it is unreadable)."""
    try:
        fd = os.open(Path(folder) / LOCK_NAME, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        data = os.read(fd, 4096)
    finally:
        os.close(fd)
    try:
        info = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return info if isinstance(info, dict) else None


def _describe(info: dict[str, object] | None) -> str:
    if not info:
        return "another mrafsc command (it has not said which yet)"
    return (
        f"{info.get('command', 'an mrafsc command')} (pid {info.get('pid', '?')} on {info.get('host', '?')}, "
        f"since {info.get('started', '?')})"
    )


def _open_lock(path: Path) -> int:
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    try:
        return os.open(path, flags, 0o666)  # less the umask, as open() does
    except OSError as exc:
        if os.path.islink(path):
            raise InputError(
                f"The lock file {str(path)!r} is a symbolic link; mrafsc follows no link it finds in an output "
                "folder. Remove it, or use another --out folder."
            ) from None
        raise PermissionError(f"The lock file {str(path)!r} cannot be created: {exc.strerror}.") from None


@contextlib.contextmanager
def hold_folder(folder: str | Path, command: str) -> Iterator[Path]:
    """Hold ``folder`` (an existing directory) for ``command`` while inside the block.

    Raises
    ------
    FolderInUse
        Another process holds it; the message names that command, its pid, host and start time.
    """
    folder = Path(folder)
    path = folder / LOCK_NAME
    if fcntl is None:  # pragma: no cover - not POSIX
        yield path
        return
    while True:
        fd = _open_lock(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderInUse(
                f"The output folder {str(folder)!r} is in use by {_describe(holder_of(folder))}; wait for it to "
                "end, or use another --out folder."
            ) from None
        except BaseException:
            os.close(fd)
            raise
        try:  # the file may have been removed by a holder that let go after we opened it: take the new one
            same = os.stat(path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        info = {
            "command": command,
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        os.ftruncate(fd, 0)
        os.write(fd, (json.dumps(info) + "\n").encode("utf-8"))
        yield path
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)
