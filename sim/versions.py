"""The software versions a result records and ``GET /api/version`` serves: one lookup for both."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

import mujoco
import numpy as np
import scipy

SOURCE_ROOT = Path(__file__).resolve().parent.parent


def package_version(name: str) -> str:
    """The installed version of distribution ``name``, or "unknown" when it is not installed."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.cache
def source_revision() -> str:
    """Where the running code came from: ``git:<commit>`` (``+dirty`` with uncommitted changes)
    when it runs from a git checkout, else ``beamsense <version>`` of the installed package.
    Asked once per process: git is a subprocess."""
    if (SOURCE_ROOT / ".git").exists():
        try:
            commit = _git("rev-parse", "HEAD")
            dirty = _git("status", "--porcelain", "--untracked-files=no")
            return f"git:{commit}" + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            pass  # no git on PATH, or not a repository after all: the package's version says it
    return f"beamsense {package_version('beamsense')}"


def _git(*args: str) -> str:
    out = subprocess.run(
        ["git", "-C", str(SOURCE_ROOT), *args],
        capture_output=True,
        text=True,
        timeout=10,
        check=True,
    )
    return out.stdout.strip()


def versions() -> dict[str, str]:
    """What produced a result: the source revision, beamsense, MuJoCo, NumPy, SciPy and Python
    versions, and the platform; a fresh dict each call (a result keeps its own)."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    return {
        "source": source_revision(),
        "beamsense": package_version("beamsense"),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
