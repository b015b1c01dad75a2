"""The one decorator of every compiled (numba) function of mrafsc, and a cache that cannot go stale.

numba caches a compiled function on disk and checks only the time stamp of *that function's own
source file* before reusing it. mrafsc's kernels call (and inline) kernels of other modules: the
closed loop composes the reference model, the fuzzy basis, the adaptive law, the drives, the
rigid-body dynamics and the encoder. With numba's own check, editing the drive model would leave the
loop running the old drive model from the cache.

:func:`kernel` therefore puts every mrafsc kernel's cache in a folder named after a digest of the
source of *every* module that holds kernels (the modules that import this one), of this file and of
the numba version: any edit of any of them, or another numba, selects a fresh folder and everything
is compiled again; going back to a previous source finds its folder again. The folder is
``$MRAFSC_CACHE_DIR``, else ``$XDG_CACHE_HOME/mrafsc``, else ``~/.cache/mrafsc``, then
``numba-<digest>``. Where no such folder can be created or written (a read-only home, a
container), the kernels are compiled in memory in every process, which takes about a minute, and
one line on stderr says so and how to choose a writable folder.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, overload

import numba

__all__ = ["kernel", "source_digest", "cache_dir"]

_PACKAGE = Path(__file__).resolve().parent
_USES = re.compile(r"^\s*from\s+[.\w]*_jit\s+import\s", re.MULTILINE)


def source_digest(package: str | Path = _PACKAGE) -> str:
    """SHA-256 (hex, 16 digits) of the sources that compiled code is built from.

    Covers every ``.py`` file under ``package`` that imports this module (``from ..._jit import``),
    this module itself and the numba version.
    """
    root = Path(package)
    h = hashlib.sha256(f"numba {numba.__version__}\n".encode())
    h.update(Path(__file__).read_bytes())
    for path in sorted(root.rglob("*.py")):
        data = path.read_bytes()
        if _USES.search(data.decode("utf-8", errors="replace")):
            h.update(str(path.relative_to(root)).encode() + b"\0" + data + b"\0")
    return h.hexdigest()[:16]


def cache_dir(package: str | Path = _PACKAGE) -> Path:
    """The disk-cache folder of the kernels of ``package`` for their current source."""
    base = os.environ.get("MRAFSC_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = str(Path(xdg) / "mrafsc") if xdg else str(Path.home() / ".cache" / "mrafsc")
    return Path(base) / f"numba-{source_digest(package)}"


_DIRS: dict[Path, str | None] = {}


def _cache_dir_for(fn: Callable[..., Any]) -> str | None:
    src = Path(fn.__code__.co_filename).resolve()
    root = src.parent
    while (root.parent / "__init__.py").is_file():  # the top-level package holding the function
        root = root.parent
    if root not in _DIRS:
        d = cache_dir(root)
        why = ""
        try:
            d.mkdir(parents=True, exist_ok=True)
            if not os.access(d, os.W_OK | os.X_OK):
                why = "it is not writable"
        except OSError as exc:
            why = exc.strerror or type(exc).__name__
        _DIRS[root] = None if why else str(d)
        if why:
            print(
                f"mrafsc: the kernel cache folder {str(d)!r} cannot be used ({why}); kernels are compiled "
                "in every process (about a minute). Set MRAFSC_CACHE_DIR to a writable folder to keep them.",
                file=sys.stderr,
            )
    return _DIRS[root]


@overload
def kernel(fn: Callable[..., Any], /) -> Any: ...


@overload
def kernel(
    fn: None = None,
    *,
    inline: bool = False,
    nrt: bool = False,
    signature: Any = None,
    cache: bool = True,
) -> Callable[[Callable[..., Any]], Any]: ...


def kernel(
    fn: Callable[..., Any] | None = None,
    *,
    inline: bool = False,
    nrt: bool = False,
    signature: Any = None,
    cache: bool = True,
) -> Any:
    """Compile ``fn`` with numba (``nopython``, ``nogil``, NumPy error model, no fast-math), cached.

    Parameters
    ----------
    inline : bool
        Inline the function into its compiled callers (small helpers of a hot loop).
    nrt : bool
        Keep numba's reference counting. Kernels that allocate nothing are compiled without it:
        with it every call between compiled functions pays atomic increments and decrements on
        each array argument.
    signature : numba signature, optional
        Compile for this signature only, now (or load it from the cache). A kernel that takes
        another kernel as an argument needs one whose argument is a ``numba.types.FunctionType``:
        then the loop is compiled once per signature and cached, whichever function it is given
        (a plain dispatcher argument would make numba compile, and cache, the loop anew for every
        function object, in every process).
    cache : bool
        Keep the compiled code in the disk cache (default). Off for code specialized on types that
        are not mrafsc's (a user's controller): numba's cache index would then name the user's
        module, and every process that cannot import it would fail to read the index.
    """

    def wrap(f: Callable[..., Any]) -> Any:
        opts: dict[str, Any] = {"nogil": True, "fastmath": False, "error_model": "numpy"}
        if inline:
            opts["inline"] = "always"
        if not nrt:
            opts["_nrt"] = False
        where = _cache_dir_for(f) if cache else None
        if where is None:
            return numba.njit(signature, cache=False, **opts)(f)
        # numba.config sets its options from the environment at import time; its type hints declare none.
        old = numba.config.CACHE_DIR  # type: ignore[attr-defined]
        numba.config.CACHE_DIR = where  # type: ignore[attr-defined]  # read once, when the dispatcher sets up its cache
        try:
            return numba.njit(signature, cache=True, **opts)(f)
        finally:
            numba.config.CACHE_DIR = old  # type: ignore[attr-defined]

    return wrap if fn is None else wrap(fn)
