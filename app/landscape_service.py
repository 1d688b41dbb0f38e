"""The potential-energy landscape for GET /api/landscape (docs/landscape.md).

The k-independent geometry grid comes from ``planner.cache.cached_geometry_grid``, which keeps it
loaded per process; a landscape for a new (k1, k2) is then a few array operations. The critical
stiffness is computed once per service, in the background.
"""

from __future__ import annotations

import threading
from typing import Any

from planner.cache import cached_critical_stiffness, cached_geometry_grid
from planner.landscape import build_landscape, landscape_summary
from planner.params import critical_stiffness_closed_form


class LandscapeService:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._critical: dict[str, Any] | None = None
        self._critical_error: str | None = None
        self._critical_thread: threading.Thread | None = None

    def summary(self, *, k1: float, k2: float, max_points: int, slice_x: float) -> dict[str, Any]:
        landscape = build_landscape(cached_geometry_grid(), k1=k1, k2=k2)
        return landscape_summary(landscape, max_points=max_points, slice_x=slice_x).to_dict()

    def critical_stiffness(self) -> dict[str, Any]:
        """The paper's closed form k0 (section 2.5) and the stiffness at which the planned pitch-
        and roll-mode costs cross on the numeric landscape (docs/landscape.md).

        The crossing takes many A* searches unless the planner's disk cache has it, so the first
        request starts it in a background thread and reports ``"numeric_status": "computing"``;
        later ones get the value (it depends on the geometry only)."""
        with self._lock:
            if self._critical is not None:
                return {**self._critical, "numeric_status": "done"}
            error = self._critical_error
            if error is None and self._critical_thread is None:
                self._critical_thread = threading.Thread(
                    target=self._compute_critical, name="critical-stiffness", daemon=True
                )
                self._critical_thread.start()
        return {
            "closed_form_n_m_per_rad": critical_stiffness_closed_form(),
            "numeric_n_m_per_rad": None,
            "numeric_status": "computing" if error is None else f"unavailable: {error}",
        }

    def _compute_critical(self) -> None:
        try:
            value = cached_critical_stiffness().to_dict()  # on disk, shared with the workers
        except Exception as err:  # reported in the response, never raised into a request
            with self._lock:
                self._critical_error = f"{type(err).__name__}: {err}"
            return
        with self._lock:
            self._critical = value
