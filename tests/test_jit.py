"""The kernel cache cannot go stale: editing any module that compiled code uses recompiles."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from mrafsc._jit import cache_dir, source_digest


def _package(root: Path, decorator_import: str, decorator: str) -> None:
    pkg = root / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(
        textwrap.dedent(f"""
        {decorator_import}
        from .b import g

        @{decorator}
        def f(x):
            return g(x) + 1.0
        """)
    )
    (pkg / "b.py").write_text(
        textwrap.dedent(f"""
        {decorator_import}

        @{decorator}
        def g(x):
            return x * 2.0
        """)
    )


def _run(root: Path, cache: Path) -> float:
    env = {
        **os.environ,
        "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "MRAFSC_CACHE_DIR": str(cache),
        "NUMBA_CACHE_DIR": str(cache / "numba-own"),
    }
    out = subprocess.run(
        [sys.executable, "-c", "from kpkg.a import f; print(f(1.0))"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.strip())


def _edit(root: Path) -> None:
    b = root / "kpkg" / "b.py"
    b.write_text(b.read_text().replace("x * 2.0", "x * 5.0"))  # same size: only the content differs


def test_editing_a_called_module_recompiles(tmp_path: Path) -> None:
    _package(tmp_path, "from mrafsc._jit import kernel", "kernel")
    cache = tmp_path / "cache"
    assert _run(tmp_path, cache) == 3.0
    assert _run(tmp_path, cache) == 3.0  # loaded from the disk cache
    assert any((cache).glob("numba-*/**/*.nbi")), "nothing was cached"
    _edit(tmp_path)
    assert _run(tmp_path, cache) == 6.0


def test_numbas_own_cache_would_have_run_the_old_code(tmp_path: Path) -> None:
    # The hazard the kernel decorator removes: numba checks only the cached function's own file.
    _package(tmp_path, "import numba", "numba.njit(cache=True)")
    cache = tmp_path / "cache"
    assert _run(tmp_path, cache) == 3.0
    _edit(tmp_path)
    assert _run(tmp_path, cache) == 3.0  # stale


def test_digest_follows_the_sources(tmp_path: Path) -> None:
    _package(tmp_path, "from mrafsc._jit import kernel", "kernel")
    pkg = tmp_path / "kpkg"
    d0 = source_digest(pkg)
    (pkg / "unrelated.py").write_text("x = 1\n")  # no kernels: not part of the digest
    assert source_digest(pkg) == d0
    _edit(tmp_path)
    assert source_digest(pkg) != d0
    assert cache_dir(pkg).name == f"numba-{source_digest(pkg)}"


def test_no_writable_cache_folder_compiles_in_memory_and_says_so(tmp_path: Path) -> None:
    """A cache folder that cannot be created (its parent is a file): the kernels still run,
    compiled without a disk cache, and one line on stderr names the folder and the way out."""
    _package(tmp_path, "from mrafsc._jit import kernel", "kernel")
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    env = {
        **os.environ,
        "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "MRAFSC_CACHE_DIR": str(blocker / "cache"),
    }
    out = subprocess.run(
        [sys.executable, "-c", "from kpkg.a import f; print(f(1.0))"], env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.strip()) == 3.0
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("mrafsc:")]
    assert len(lines) == 1 and "MRAFSC_CACHE_DIR" in lines[0] and str(blocker) in lines[0]
