"""The 3D viewer (DESIGN section 7): a viser server fed by stored results and live frames."""

from app.viewer.runs import RunSource
from app.viewer.server import Viewer, create_viewer

__all__ = ["RunSource", "Viewer", "create_viewer"]
