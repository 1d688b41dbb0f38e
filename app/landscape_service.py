"""The potential-energy landscape for GET /api/landscape (planner.landscape, planner.critical).

The k-independent geometry grid is loaded once (from the planner's disk cache) and kept by this
object, which the lifespan owns; a landscape for a new (k1, k2) then costs milliseconds.
"""

from __future__ import annotations

import importlib
import threading
from typing import Any


class LandscapeService:
    def __init__(self) -> None:
        self._grid: Any = None
        self._lock = threading.Lock()

    def geometry_grid(self) -> Any:
        with self._lock:
            if self._grid is None:
                from planner.cache import cached_geometry_grid

                self._grid = cached_geometry_grid()
            return self._grid

    def summary(self, *, k1: float, k2: float, max_points: int, slice_x: float) -> dict[str, Any]:
        from planner.landscape import build_landscape, landscape_summary

        landscape = build_landscape(self.geometry_grid(), k1=k1, k2=k2)
        digest = landscape_summary(landscape, max_points=max_points, slice_x=slice_x)
        return digest.to_dict()  # type: ignore[no-any-return]

    def critical_stiffness(self) -> dict[str, Any]:
        """The paper's closed form k0 (section 2.5) and, if the planner provides it, the stiffness
        at which the planned pitch- and roll-mode costs cross on the numeric landscape."""
        from planner.params import BeamParams, BodyParams, critical_stiffness_closed_form

        body = BodyParams()
        out: dict[str, Any] = {
            "closed_form_n_m_per_rad": critical_stiffness_closed_form(),
            "closed_form_height_m": body.centre_height - body.c,
            "closed_form_height": "H = H_o - c, the level body's bottom",
            "landscape_crossing_n_m_per_rad": None,
            "beam_length_m": BeamParams().length,
        }
        try:
            critical = importlib.import_module("planner.critical")
        except ImportError:
            out["note"] = "planner.critical is not available; only the closed form is reported"
            return out
        crossing = getattr(critical, "landscape_critical_stiffness", None)
        if crossing is None:
            out["note"] = "planner.critical has no landscape_critical_stiffness()"
            return out
        value = crossing(self.geometry_grid())
        out["landscape_crossing_n_m_per_rad"] = float(getattr(value, "k", value))
        return out
