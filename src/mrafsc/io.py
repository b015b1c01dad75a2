"""Files written safely and read within bounds.

Writes are atomic: a run killed while writing leaves the old file or none, never a torn one.
A file is written to a temporary file of an unpredictable name, created exclusively in the
target's folder (``O_CREAT | O_EXCL | O_NOFOLLOW``: never through a link planted there), then
renamed over the target within that folder (a link at the target is replaced, not followed).
Files get the mode ``open()`` would give them (0666 less the process umask), not the 0600 of a
temporary file. Folders the package makes inside an output folder are refused when a link
stands in their place (:func:`make_folder`).

Reads are bounded before they allocate: :func:`read_bounded` reads at most a stated number of
bytes of a regular file, :func:`read_json` parses such a file, and :func:`read_npz` checks the
member count, each member's declared and stored size, its ``.npy`` header (shape and dtype, no
object arrays) against a byte budget before any array is built. Every refusal is one
:class:`~mrafsc.errors.InputError` line naming the file.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import secrets
import stat
import struct
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_write_json",
    "atomic_save_npz",
    "npz_bytes",
    "to_jsonable",
    "check_writable",
    "prepare_out_dir",
    "make_folder",
    "read_bounded",
    "read_json",
    "read_npz",
    "MAX_JSON_BYTES",
    "MAX_NPZ_BYTES",
    "MAX_NPZ_MEMBERS",
]

#: Largest JSON file read (sidecars, manifests, metrics): 64 MiB.
MAX_JSON_BYTES = 64 * 2**20
#: Default budget of an .npz: the sum of its arrays' sizes when loaded (1 GiB).
MAX_NPZ_BYTES = 2**30
#: Default largest number of members of an .npz.
MAX_NPZ_MEMBERS = 1024

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def _umask() -> int:
    """The process umask, read without changing it where the system allows (Linux)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: read it by setting it, and put it back at once
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _folder_fd(folder: Path, target: Path) -> Iterator[int | None]:
    """A descriptor of ``folder`` (None where the system has no ``dir_fd`` operations), so that the
    temporary file and the rename stay in that one folder even if its path is swapped meanwhile."""
    if not folder.is_dir():
        raise FileNotFoundError(f"Cannot write {str(target)!r}: the folder {str(folder)!r} does not exist.")
    if os.open not in os.supports_dir_fd or os.rename not in os.supports_dir_fd:  # pragma: no cover
        yield None
        return
    dfd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _CLOEXEC)
    try:
        yield dfd
    finally:
        os.close(dfd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, without following links.

    A temporary file ``.<name>.<random>.tmp`` is created exclusively (``O_EXCL | O_NOFOLLOW``) in
    the target's folder, written, fsynced and renamed over ``path`` within that folder; a link
    at ``path`` is replaced by the file, the file it points to is left alone. The file gets mode
    ``0o666 & ~umask``, as a file created by ``open()``.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    name = path.name
    with _folder_fd(folder, path) as dfd:
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC
        for _ in range(100):  # a name taken by chance: draw another
            tmp = f".{name}.{secrets.token_hex(8)}.tmp"
            try:
                fd = os.open(tmp if dfd is not None else folder / tmp, flags, 0o600, dir_fd=dfd)
                break
            except FileExistsError:
                continue
        else:  # pragma: no cover - 100 collisions of 64 random bits
            raise FileExistsError(f"Cannot create a temporary file for {str(path)!r}.")
        where: dict[str, Any] = {} if dfd is None else {"dir_fd": dfd}
        try:
            try:
                os.fchmod(fd, 0o666 & ~_umask())
            except BaseException:
                os.close(fd)
                raise
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            if dfd is None:  # pragma: no cover
                os.replace(folder / tmp, path)
            else:
                os.replace(tmp, name, src_dir_fd=dfd, dst_dir_fd=dfd)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                if dfd is None:  # pragma: no cover
                    os.unlink(folder / tmp)
                else:
                    os.unlink(tmp, **where)
            raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a UTF-8 text file atomically (:func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (and nested containers of them) to plain JSON types."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if np.isfinite(f) else None
    return obj


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically (non-finite floats become null)."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")


def npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """The bytes of a compressed ``.npz`` of ``arrays`` (what :func:`atomic_save_npz` writes)."""
    buf = io.BytesIO()
    named: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    np.savez_compressed(buf, **named)
    return buf.getvalue()


def atomic_save_npz(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray]) -> Path:
    """Save arrays to a compressed ``.npz`` atomically (:func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, npz_bytes(arrays))


def check_writable(folder: str | Path) -> None:
    """Raise PermissionError, naming ``folder``, unless a file can be created in it (tried with a
    temporary file, removed at once: permission bits alone do not tell, e.g. for root or under /sys)."""
    folder = Path(folder)
    name = folder / f".mrafsc-write-test-{secrets.token_hex(8)}"
    try:
        fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o600)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise PermissionError(f"The output folder {str(folder)!r} is not writable ({exc.strerror}).") from None


def prepare_out_dir(path: str | Path) -> Path:
    """Create the output folder (and parents) and check that it can be written, before any work."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"The output path {str(out)!r} exists and is not a folder.")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PermissionError(f"The output folder {str(out)!r} cannot be created: {exc.strerror}.") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise PermissionError(f"The output folder {str(out)!r} is not writable.")
    check_writable(out)  # permission bits do not tell everything (root, /sys)
    return out


def make_folder(path: str | os.PathLike[str]) -> Path:
    """Create the folder ``path`` (its parent must exist) or accept an existing one, but never a link.

    For folders the package makes inside an output folder (a sweep's ``chunks``, a reproduction's
    case folders): a symbolic link planted in their place would send every file written there
    elsewhere, so it is refused, naming the link.

    Raises
    ------
    InputError
        If ``path`` is a symbolic link or exists and is not a folder.
    """
    p = Path(path)
    try:
        os.mkdir(p)
    except FileExistsError:
        pass
    st = os.lstat(p)
    if stat.S_ISLNK(st.st_mode):
        raise InputError(
            f"{str(p)!r} is a symbolic link; mrafsc does not write through links in an output folder. "
            "Remove it or use a new --out folder."
        )
    if not stat.S_ISDIR(st.st_mode):
        raise InputError(f"{str(p)!r} exists and is not a folder; remove it or use a new --out folder.")
    return p


# ------------------------------------------------------------------------------ bounded reads
def _mib(n: float) -> str:
    return f"{n / 2**20:.3g} MiB"


def read_bounded(path: str | os.PathLike[str], *, what: str, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, refused when larger than ``max_bytes``.

    The file's size is checked before it is read and the read stops one byte past the bound
    (files whose size the system does not report, such as those under ``/proc``, cannot pass).
    FIFOs, devices and folders are refused without being opened for long.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the message (``"URDF file"``, ``"theta0 file"``).
    max_bytes : int
        Largest size accepted.

    Raises
    ------
    InputError
        If the file is missing, not a regular file, unreadable or too large.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | _CLOEXEC)
    except FileNotFoundError:
        raise InputError(f"The {what} {str(p)!r} does not exist.") from None
    except OSError as exc:
        raise InputError(f"The {what} {str(p)!r} cannot be read ({exc.strerror or exc}).") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise InputError(f"The {what} {str(p)!r} is {kind}.")
        if st.st_size > max_bytes:
            raise InputError(f"The {what} {str(p)!r} is {_mib(st.st_size)}; at most {_mib(max_bytes)} is read.")
        chunks = []
        left = max_bytes + 1
        while left > 0:
            try:
                b = os.read(fd, min(left, 1 << 20))
            except OSError as exc:
                raise InputError(f"The {what} {str(p)!r} cannot be read ({exc.strerror or exc}).") from None
            if not b:
                break
            chunks.append(b)
            left -= len(b)
        data = b"".join(chunks)
        if len(data) > max_bytes:
            raise InputError(f"The {what} {str(p)!r} is larger than {_mib(max_bytes)}; at most that is read.")
        return data
    finally:
        os.close(fd)


def read_json(path: str | os.PathLike[str], *, what: str, max_bytes: int = MAX_JSON_BYTES) -> Any:
    """The parsed JSON of a bounded regular file (:func:`read_bounded`); one line when it is not JSON."""
    data = read_bounded(path, what=what, max_bytes=max_bytes)
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"The {what} {str(path)!r} is not valid JSON ({msg[:120]}).") from None


def _zip_entries(blob: bytes) -> int | None:
    """The member count of the zip in ``blob`` from its end-of-central-directory record, read before
    the directory is parsed (None if there is none; 0xFFFF where a zip64 record holds the count)."""
    tail = blob[-(65535 + 22) :]
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or at + 22 > len(tail):
        return None
    return int(struct.unpack_from("<H", tail, at + 10)[0])


_NPY_KINDS = "biufcUSMm"  # bool, integers, floats, complex, strings, datetimes: no objects, no void


def read_npz(
    path: str | os.PathLike[str],
    *,
    what: str,
    names: Sequence[str] | None = None,
    max_members: int = MAX_NPZ_MEMBERS,
    max_bytes: int = MAX_NPZ_BYTES,
) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file, each bound checked before it is built.

    Checked in turn, every failure one :class:`~mrafsc.errors.InputError` line naming the file:
    the file (regular, at most ``max_bytes`` on disk), the member count (at most ``max_members``,
    read from the zip's directory record before the directory is parsed), each member read (a
    ``.npy`` whose header is valid, whose dtype holds no Python objects and whose declared
    shape times item size fits what is left of the ``max_bytes`` budget and the member's stored
    uncompressed size), then the array itself (the zip's CRC checked).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the messages (``"theta0 file"``, ``"result file"``).
    names : sequence of str, optional
        Read only these members (those present); default every member.
    max_members : int
        Largest member count.
    max_bytes : int
        Largest file size and largest total size of the arrays read, in bytes.

    Returns
    -------
    dict of str to ndarray
        By member name without the ``.npy`` suffix.
    """
    p = Path(path)
    blob = read_bounded(p, what=what, max_bytes=max_bytes)
    if not blob:
        raise InputError(f"The {what} {str(p)!r} is empty; it is not an .npz file.")
    count = _zip_entries(blob)
    if count is None or not zipfile.is_zipfile(io.BytesIO(blob)):
        raise InputError(f"The {what} {str(p)!r} is not an .npz file (no zip directory).")
    if count > max_members:
        many = f"{count}" if count < 0xFFFF else "65535 or more"  # 0xFFFF: the count is in a zip64 record
        raise InputError(f"The {what} {str(p)!r} has {many} members; at most {max_members} are read.")
    try:
        zf = zipfile.ZipFile(io.BytesIO(blob))
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
        raise InputError(f"The {what} {str(p)!r} is not a readable .npz file ({exc}).") from None
    out: dict[str, np.ndarray] = {}
    budget = max_bytes
    with zf:
        infos = zf.infolist()
        if len(infos) > max_members:
            raise InputError(f"The {what} {str(p)!r} has {len(infos)} members; at most {max_members} are read.")
        want = None if names is None else set(names)
        for info in infos:
            key = info.filename.removesuffix(".npy")
            if want is not None and key not in want:
                continue
            if key in out:
                raise InputError(f"The {what} {str(p)!r} holds the array {key!r} twice.")
            if info.file_size > budget:
                raise InputError(
                    f"The {what} {str(p)!r}: the array {key!r} unpacks to {_mib(info.file_size)}; "
                    f"at most {_mib(max_bytes)} is read."
                )
            out[key] = _read_member(zf, info, key, budget, p, what)
            budget -= out[key].nbytes
    return out


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, key: str, budget: int, p: Path, what: str) -> np.ndarray:
    fmt = np.lib.format
    bad = f"The {what} {str(p)!r}: the member {key!r}"
    try:
        with zf.open(info) as fh:
            version = fmt.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(fh, max_header_size=10_000)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = fmt.read_array_header_2_0(fh, max_header_size=10_000)
            else:
                raise ValueError(f"unknown .npy version {version}")
            if dtype.hasobject or dtype.kind not in _NPY_KINDS or dtype.fields is not None:
                raise InputError(f"{bad} has dtype {dtype}; only numbers and strings are read.")
            count = 1
            for d in shape:
                count *= int(d)
            nbytes = count * dtype.itemsize
            if nbytes > budget:
                raise InputError(f"{bad} declares shape {shape} ({_mib(nbytes)}); at most {_mib(budget)} is read.")
            if nbytes > info.file_size:
                raise InputError(f"{bad} declares shape {shape} but holds fewer bytes; the file is truncated.")
            data = fh.read(nbytes + 1)
            if len(data) != nbytes:
                raise InputError(f"{bad} holds {len(data)} bytes of data where its shape {shape} needs {nbytes}.")
            arr = np.frombuffer(data, dtype=dtype, count=count)
            arr = arr.reshape(shape, order="F" if fortran else "C")
            return np.array(arr)  # writable, owns its memory
    except InputError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, NotImplementedError, struct.error) as exc:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{bad} is not a readable array ({text[:160]}).") from None
