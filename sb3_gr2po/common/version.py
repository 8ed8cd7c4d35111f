"""The package's version, read in one place (the root's ``__version__`` and the ONNX metadata use it)."""

from __future__ import annotations

import functools
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

DISTRIBUTION = "sb3-gr2po"


@functools.cache
def package_version() -> str:
    """
    :return: the installed distribution's version (``importlib.metadata``), or, when the package runs
        without distribution metadata (a source tree on ``PYTHONPATH``), ``sb3_gr2po/version.txt``: the
        file the metadata's version is built from (``pyproject.toml``'s dynamic version)
    """
    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:
        return (Path(__file__).parents[1] / "version.txt").read_text().strip()
