"""The tuner's study file: Optuna's journal storage in one file that mrafsc opens itself.

``DIR/study.jsonl`` is the log of :class:`optuna.storages.JournalStorage` (one JSON record per
operation: study created, trial asked, parameter set, trial told, ...), written by
:class:`StudyFile`, a :class:`~optuna.storages.journal.BaseJournalBackend`. Only the ``mrafsc
tune`` process that holds the output folder (:func:`mrafsc.locks.hold_folder`) writes it; the
workers that run the trials (local processes or a Dask cluster) never touch it, so it needs no
lock of its own and no folder shared with the workers.

The file is opened once, without following a link (``O_NOFOLLOW``), and every record is
appended with one ``write`` and an ``fsync``: a process killed while writing leaves at most
one incomplete last line, which the next open drops (that operation never happened) and
reports. Anything else that is not such a log (random bytes, a record that is not an Optuna
operation, a folder, a file that cannot be written) is refused in one line naming the file.
"""

from __future__ import annotations

import errno
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from optuna.storages.journal import BaseJournalBackend

from ..errors import InputError

__all__ = ["StudyFile", "MAX_STUDY_BYTES"]

#: The largest study file read (a 40-trial study is about 0.1 MB).
MAX_STUDY_BYTES = 512 * 2**20


class StudyFile(BaseJournalBackend):
    """The journal of one study in ``path``, read at open and appended to by this process only.

    Parameters
    ----------
    path : Path
        The study file; created (mode 0666 less the umask) if missing.

    Attributes
    ----------
    dropped_tail : int
        Bytes of an incomplete last record dropped at open (0 if the file ended cleanly).

    Raises
    ------
    InputError
        The path is a link, a folder, larger than :data:`MAX_STUDY_BYTES` or not an Optuna
        journal (the message names the file and the first bad line).
    PermissionError
        The file cannot be opened for writing (read-only file or file system).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        flags = os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC
        name = str(self.path)
        try:
            self._fd = os.open(self.path, flags, 0o666)
        except OSError as exc:
            if exc.errno == errno.ELOOP or self.path.is_symlink():
                raise InputError(
                    f"The study file {name!r} is a symbolic link; mrafsc tune follows no link in its --out folder. "
                    "Remove it, or use another --out folder."
                ) from None
            if exc.errno == errno.EISDIR or self.path.is_dir():
                raise InputError(
                    f"The study file {name!r} is a folder, not a study; remove it, or use another --out folder."
                ) from None
            if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
                raise PermissionError(
                    f"The study file {name!r} cannot be written ({exc.strerror}); mrafsc tune appends every "
                    "trial to it. Make it writable, or use another --out folder."
                ) from None
            raise
        try:
            self._logs, self.dropped_tail = self._read()
        except BaseException:
            os.close(self._fd)
            raise

    def _read(self) -> tuple[list[dict[str, Any]], int]:
        size = os.fstat(self._fd).st_size
        name = str(self.path)
        if size > MAX_STUDY_BYTES:
            raise InputError(f"The study file {name!r} has {size} bytes; at most {MAX_STUDY_BYTES} are read.")
        chunks = []
        while True:
            block = os.pread(self._fd, 1 << 20, sum(len(c) for c in chunks))
            if not block:
                break
            chunks.append(block)
        raw = b"".join(chunks)
        end = raw.rfind(b"\n") + 1  # an incomplete last line: a write that was cut short
        tail = len(raw) - end
        if tail:
            os.ftruncate(self._fd, end)
        logs: list[dict[str, Any]] = []
        for i, line in enumerate(raw[:end].splitlines(), start=1):
            try:
                rec = json.loads(line.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError):
                rec = None
            ok = isinstance(rec, dict) and type(rec.get("op_code")) is int and isinstance(rec.get("worker_id"), str)
            if not ok:
                raise InputError(
                    f"The study file {name!r} is not an mrafsc tune study: line {i} is not an Optuna journal "
                    "record. Use another --out folder (or move the file away to start a new study)."
                )
            logs.append(rec)
        return logs, tail

    def read_logs(self, log_number_from: int) -> Iterable[dict[str, Any]]:
        """The records from number ``log_number_from`` on (0: all)."""
        return list(self._logs[log_number_from:])

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        """Append ``logs`` (one line each) with one write and an fsync."""
        data = "".join(json.dumps(log, separators=(",", ":")) + "\n" for log in logs).encode("utf-8")
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        os.fsync(self._fd)
        self._logs.extend(json.loads(json.dumps(log)) for log in logs)

    def close(self) -> None:
        """Close the file (the storage cannot be used afterwards)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
