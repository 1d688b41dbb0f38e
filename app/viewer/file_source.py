"""A :class:`RunSource` over result JSON files, for running the viewer without the service."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


class FileSource:
    """Runs are the ``*.json`` result files of ``paths`` (files or directories); id = file stem."""

    def __init__(self, paths: list[Path]) -> None:
        self._files: dict[str, Path] = {}
        for path in paths:
            found = sorted(path.glob("*.json")) if path.is_dir() else [path]
            for f in found:
                self._files[f.stem] = f

    def list_runs(self, limit: int) -> list[dict[str, Any]]:
        rows = []
        for run_id, _file in sorted(self._files.items(), key=lambda kv: -kv[1].stat().st_mtime):
            rows.append({"id": run_id, "strategy": "?", "status": "succeeded", "created_at": ""})
        return rows[:limit]

    def load_result(self, run_id: str) -> dict[str, Any] | None:
        f = self._files.get(run_id)
        return None if f is None else json.loads(f.read_text())
