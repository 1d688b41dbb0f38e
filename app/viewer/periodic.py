"""Named wall-clock periods: what a tab redraws or polls every so often, not every tick."""

from __future__ import annotations


class Periodic:
    """``due(key, now, period_s)`` is true at most once per ``period_s`` for each ``key``."""

    def __init__(self, *keys: str) -> None:
        self._next = dict.fromkeys(keys, 0.0)

    def due(self, key: str, now: float, period_s: float) -> bool:
        if now < self._next[key]:
            return False
        self._next[key] = now + period_s
        return True

    def reset(self) -> None:
        """Every key due at once."""
        self._next = dict.fromkeys(self._next, 0.0)
