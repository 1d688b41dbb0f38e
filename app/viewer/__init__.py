"""The 3D viewer (docs/viewer.md): a viser server fed by stored results and live frames."""

from app.viewer.runs import RunSource
from app.viewer.server import Viewer

__all__ = ["RunSource", "Viewer"]
