"""The software versions a result records and ``GET /api/version`` serves: one lookup for both."""

from __future__ import annotations

import platform
from importlib import metadata

import mujoco
import numpy as np


def package_version(name: str) -> str:
    """The installed version of distribution ``name``, or "unknown" when it is not installed."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


def versions() -> dict[str, str]:
    """beamsense, MuJoCo, NumPy and Python versions, as every result records them."""
    return {
        "beamsense": package_version("beamsense"),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
