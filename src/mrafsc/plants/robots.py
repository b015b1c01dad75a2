"""Find robot description files of installed packages, so scenario files stay portable.

A scenario's ``[plant] path`` may name a file inside a package instead of a place on disk:

``"example-robot-data:ur_description/urdf/ur5_robot.urdf"``
    A file of the `example-robot-data <https://github.com/Gepetto/example-robot-data>`_
    package (``pip install example-robot-data``), relative to its ``robots`` folder. The pip
    wheel has no Python module; its files live under ``<site-packages>/cmeel.prefix/share/
    example-robot-data/robots/`` and are found through the package's installed-file record.
``"mrafsc:puma560.urdf"``
    A file packaged with mrafsc (``mrafsc/plants/data``).

Anything else is an ordinary path (relative paths are tried as given, then against
``base_dir``, the scenario file's folder).
"""

from __future__ import annotations

import importlib.metadata as _md
import sys
from pathlib import Path, PurePosixPath
from typing import Any

from .._validation import fmt_value, is_file

__all__ = [
    "EXAMPLE_ROBOT_DATA",
    "PACKAGE_SCHEMES",
    "RobotDataNotFoundError",
    "example_robot_data_dir",
    "example_robot_data_path",
    "resolve_urdf_path",
]

#: Distribution name of example-robot-data (also the scheme of a package path).
EXAMPLE_ROBOT_DATA = "example-robot-data"
#: Schemes understood by :func:`resolve_urdf_path`.
PACKAGE_SCHEMES = (EXAMPLE_ROBOT_DATA, "mrafsc")

_ERD_MARKER = ("share", "example-robot-data", "robots")
_MRAFSC_DATA = Path(__file__).with_name("data")


class RobotDataNotFoundError(FileNotFoundError):
    """A package path names a package that is not installed, or a file the package lacks."""


def _erd_from_metadata() -> Path | None:
    try:
        dist = _md.distribution(EXAMPLE_ROBOT_DATA)
    except _md.PackageNotFoundError:
        return None
    for f in dist.files or ():
        parts = PurePosixPath(str(f)).parts
        for i in range(len(parts) - 2):
            if parts[i : i + 3] == _ERD_MARKER:
                root = Path(dist.locate_file(PurePosixPath(*parts[: i + 3])))
                if root.is_dir():
                    return root
    return None


def _erd_from_prefixes() -> Path | None:
    # System installs (robotpkg, conda) put the data under <prefix>/share/example-robot-data.
    prefixes = [Path(sys.prefix), Path(sys.prefix) / "cmeel.prefix", Path("/opt/openrobots")]
    for p in prefixes:
        root = p.joinpath(*_ERD_MARKER)
        if root.is_dir():
            return root
    return None


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data package.

    Raises
    ------
    RobotDataNotFoundError
        If example-robot-data is not installed (the message says how to install it).
    """
    root = _erd_from_metadata() or _erd_from_prefixes()
    if root is None:
        raise RobotDataNotFoundError(
            f"The robot description needs the package {EXAMPLE_ROBOT_DATA!r}, which is not installed; "
            f"install it with 'pip install {EXAMPLE_ROBOT_DATA}' (a dependency of mrafsc)."
        )
    return root


def example_robot_data_path(relative: str) -> Path:
    """Absolute path of ``relative`` (e.g. ``"ur_description/urdf/ur5_robot.urdf"``) in example-robot-data.

    Raises
    ------
    RobotDataNotFoundError
        If the package is not installed or has no such file (the message lists its robots).
    """
    if not isinstance(relative, str) or not relative.strip("/"):
        raise TypeError(
            f"The 'relative' parameter of example_robot_data_path must be a non-empty str. "
            f"Got {fmt_value(relative)} instead."
        )
    root = example_robot_data_dir()
    path = root / relative.strip("/")
    if not is_file(path):
        robots = sorted(p.name for p in root.iterdir() if p.is_dir())
        raise RobotDataNotFoundError(
            f"The package {EXAMPLE_ROBOT_DATA!r} (robots folder {str(root)!r}) has no file {fmt_value(relative)}. "
            f"Its robots: {_some(robots)}."
        )
    return path


def _some(names: list[str], k: int = 8) -> str:
    """The first ``k`` names, and how many more."""
    more = f" and {len(names) - k} more" if len(names) > k else ""
    return ", ".join(names[:k]) + more


def resolve_urdf_path(spec: Any, *, base_dir: str | Path | None = None) -> Path:
    """Turn a scenario's ``path`` value into a file path.

    Parameters
    ----------
    spec : str or Path
        ``"example-robot-data:<file under robots/>"``, ``"mrafsc:<file under plants/data/>"``
        or an ordinary path.
    base_dir : str or Path, optional
        Folder against which a relative ordinary path is tried when it does not exist as given
        (the scenario file's folder).

    Returns
    -------
    Path
        For package paths, an existing file. Ordinary paths are returned without checking
        that they exist (the URDF loader reports a missing file).

    Raises
    ------
    RobotDataNotFoundError
        For a package path whose package is not installed or has no such file.
    TypeError
        If ``spec`` is not a str or Path.
    """
    if isinstance(spec, Path):
        spec = str(spec)
    if not isinstance(spec, str) or not spec:
        raise TypeError(f"A URDF path must be a non-empty str or Path. Got {fmt_value(spec)} instead.")
    scheme, sep, rest = spec.partition(":")
    if sep and scheme in PACKAGE_SCHEMES:
        if scheme == EXAMPLE_ROBOT_DATA:
            return example_robot_data_path(rest)
        path = _MRAFSC_DATA / rest.strip("/")
        if not is_file(path):
            have = sorted(p.name for p in _MRAFSC_DATA.iterdir())
            raise RobotDataNotFoundError(f"mrafsc packages no file {fmt_value(rest)}; it has: {_some(have)}.")
        return path
    path = Path(spec)
    if not path.is_absolute() and base_dir is not None and not path.exists():
        path = Path(base_dir) / path
    return path
