"""The potential-energy landscape for GET /api/landscape (planner.landscape, planner.critical).

The k-independent geometry grid is loaded once (from the planner's disk cache) and kept by this
object, which the lifespan owns; a landscape for a new (k1, k2) then costs milliseconds.
"""

from __future__ import annotations

import threading
from typing import Any


class LandscapeService:
    def __init__(self) -> None:
        self._grid: Any = None
        self._lock = threading.Lock()
        self._grid_lock = threading.Lock()
        self._critical: dict[str, Any] | None = None
        self._critical_error: str | None = None
        self._critical_thread: threading.Thread | None = None

    def geometry_grid(self) -> Any:
        with self._grid_lock:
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
        """The paper's closed form k0 (section 2.5) and the stiffness at which the planned pitch-
        and roll-mode costs cross on the numeric landscape (planner.critical).

        The crossing takes several seconds of A* searches (unless the planner's disk cache has
        it), so the first request starts it in a background thread and reports
        ``"numeric_status": "computing"``; later ones get the value (it depends on the geometry
        only)."""
        from planner.params import critical_stiffness_closed_form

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
            from planner.cache import cached_critical_stiffness  # on disk, shared with workers

            value = cached_critical_stiffness().to_dict()
        except Exception as err:  # reported in the response, never raised into a request
            with self._lock:
                self._critical_error = f"{type(err).__name__}: {err}"
            return
        with self._lock:
            self._critical = value
