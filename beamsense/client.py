"""A Python client of the beamsense REST API (docs/api.md): submit runs and sweeps, wait for them
with a progress bar, fetch results as :class:`~sim.result.RunResult` and export their series.

Every call is one HTTP request through ``httpx``; an answer other than 2xx raises
:class:`ApiError` with the API's own message (the ``detail`` list names the field and bound).
"""

from __future__ import annotations

import dataclasses
import shutil
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal, TextIO, TypeVar

import httpx

from sim.config import RunConfig
from sim.result import RunResult

EXPORTS = {"csv": "series.csv", "npz": "series.npz", "mjcf": "mjcf.zip", "json": "result"}
Export = Literal["csv", "npz", "mjcf", "json"]
TERMINAL = ("succeeded", "failed", "cancelled")


class ApiError(Exception):
    """The API answered ``status`` with ``message`` (its ``detail``, joined)."""

    def __init__(self, status: int, message: str, detail: Any = None):
        super().__init__(f"HTTP {status}: {message}")
        self.status, self.message, self.detail = status, message, detail


class WaitTimeout(TimeoutError):
    """A run or sweep did not end within the wait's timeout."""


@dataclasses.dataclass(frozen=True)
class Run:
    """A run as ``GET /api/runs/{id}`` describes it; ``data`` is the whole answer."""

    id: str
    status: str
    fraction: float  # progress along the traversal, 0..1
    error: str | None
    summary: dict[str, Any] | None
    data: dict[str, Any]

    @property
    def done(self) -> bool:
        return self.status in TERMINAL

    @property
    def message(self) -> str | None:
        """Why a running run stands still (it waits for or builds the planner cache), else
        None: ``progress.message``."""
        return self.data["progress"].get("message")

    @classmethod
    def from_api(cls, data: dict[str, Any]) -> Run:
        return cls(
            id=data["id"],
            status=data["status"],
            fraction=data["progress"]["fraction"],
            error=data.get("error"),
            summary=data.get("summary"),
            data=data,
        )


class ProgressBar:
    """One line on ``stream``, redrawn in place on a terminal, else a line per 10% and, with
    ``note_lines``, per change of the note (a run's note is its status, or why it stands still:
    a wait for the planner cache is written while it lasts, not after)."""

    WIDTH = 30

    def __init__(self, label: str, stream: TextIO | None = None, *, note_lines: bool = False):
        self.label, self.stream, self.note_lines = label, stream or sys.stderr, note_lines
        self.tty = self.stream.isatty()
        self.last_decile = -1
        self.last_note: str | None = None

    def update(self, fraction: float, note: str = "") -> None:
        fraction = min(max(fraction, 0.0), 1.0)
        filled = round(self.WIDTH * fraction)
        line = f"{self.label} [{'#' * filled}{'.' * (self.WIDTH - filled)}] {fraction:4.0%} {note}"
        decile = int(10 * fraction)
        if self.tty:
            width = shutil.get_terminal_size((101, 24)).columns - 1  # \r redraws one row only
            self.stream.write("\r" + line[:width].ljust(width))
        elif decile != self.last_decile or (self.note_lines and note != self.last_note):
            self.stream.write(line + "\n")
        self.last_decile, self.last_note = decile, note
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def config_body(config: RunConfig | Mapping[str, Any] | None, changes: Mapping[str, Any]) -> dict:
    """The JSON body of a run: ``config`` (a RunConfig, its JSON shape, or None for the defaults)
    with ``changes`` (nested, as :meth:`RunConfig.replace` takes them) applied and validated
    here, so a bad field fails before any request."""
    base = config if isinstance(config, RunConfig) else RunConfig.from_dict(dict(config or {}))
    return (base.replace(**changes) if changes else base).to_dict()


class Client:
    """``Client("http://127.0.0.1:8000", token=...)``; use as a context manager or ``close()``.

    ``token``: the server's BEAMSENSE_API_TOKEN, sent as a bearer token (writes need it when the
    server has one). ``transport``: an httpx transport, e.g. to talk to an app in-process."""

    def __init__(
        self,
        url: str = "http://127.0.0.1:8000",
        *,
        token: str | None = None,
        timeout_s: float = 30.0,
        transport: httpx.BaseTransport | None = None,
    ):
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(
            base_url=url.rstrip("/"), headers=headers, timeout=timeout_s, transport=transport
        )

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        response = self.http.request(method, path, **kwargs)
        if response.is_success:
            return response
        try:
            detail = response.json().get("detail")
        except (ValueError, AttributeError):
            detail = response.text
        if isinstance(detail, list):
            message = "; ".join(
                f"{d.get('field')}: {d.get('message')}" if d.get("field") else str(d.get("message"))
                for d in detail
            )
        else:
            message = str(detail)
        raise ApiError(response.status_code, message, detail)

    def _json(self, method: str, path: str, **kwargs: Any) -> Any:
        return self._request(method, path, **kwargs).json()

    @staticmethod
    def _idempotent(key: str | None) -> dict[str, str]:
        return {"Idempotency-Key": key} if key else {}

    # -- runs --------------------------------------------------------------------------------

    def submit(
        self,
        config: RunConfig | Mapping[str, Any] | None = None,
        *,
        idempotency_key: str | None = None,
        **changes: Any,
    ) -> str:
        """Queue one run and return its id: ``submit(strategy="push", beams={"k1": 0.5})``."""
        body = config_body(config, changes)
        answer = self._json(
            "POST", "/api/runs", json=body, headers=self._idempotent(idempotency_key)
        )
        return answer["id"]

    def get(self, run_id: str) -> Run:
        return Run.from_api(self._json("GET", f"/api/runs/{run_id}"))

    def runs(self, *, limit: int = 50, offset: int = 0, **filters: str) -> list[Run]:
        """One page of runs, newest first; ``filters``: status, strategy, outcome, sweep_id."""
        params = {"limit": limit, "offset": offset, **filters}
        return [Run.from_api(r) for r in self._json("GET", "/api/runs", params=params)["data"]]

    def wait(
        self,
        run_id: str,
        *,
        timeout_s: float | None = None,
        poll_s: float = 0.5,
        progress: bool | TextIO = True,
    ) -> Run:
        """Poll until the run ends (any terminal status) and return it; ``progress`` draws a
        bar on stderr (or the stream given), with the run's status or, while it stands still,
        why (``Run.message``). Raises :class:`WaitTimeout` after ``timeout_s``."""

        def state(run: Run) -> tuple[float, str, bool]:
            return run.fraction, run.message or run.status, run.done

        return _poll(
            lambda: self.get(run_id),
            state,
            label=f"run {run_id[:8]}",
            timeout_s=timeout_s,
            poll_s=poll_s,
            progress=progress,
            note_lines=True,
        )

    def result(self, run_id: str) -> RunResult:
        """The run's result (409 ApiError if it has none yet)."""
        return RunResult.from_json(self._json("GET", f"/api/runs/{run_id}/result"))

    def run(
        self,
        config: RunConfig | Mapping[str, Any] | None = None,
        *,
        timeout_s: float | None = None,
        progress: bool | TextIO = True,
        **changes: Any,
    ) -> RunResult:
        """Submit, wait and fetch the result. A run that ended without a result (cancelled, or
        failed before simulating) raises ApiError with the run's error."""
        run = self.wait(self.submit(config, **changes), timeout_s=timeout_s, progress=progress)
        return self.result(run.id)

    def export(self, run_id: str, path: str | Path, *, format: Export = "csv") -> Path:
        """Write the run's export to ``path``: ``csv`` or ``npz`` (the series), ``mjcf`` (the
        model and trajectory, a zip), ``json`` (the result file)."""
        if format not in EXPORTS:
            raise ValueError(f"format must be one of {sorted(EXPORTS)}, got {format!r}")
        content = self._request("GET", f"/api/runs/{run_id}/{EXPORTS[format]}").content
        path = Path(path)
        path.write_bytes(content)
        return path

    def cancel(self, run_id: str) -> Run:
        return Run.from_api(self._json("POST", f"/api/runs/{run_id}/cancel"))

    def delete(self, run_id: str) -> None:
        """Delete the run and its result (a running one stops first)."""
        self._request("DELETE", f"/api/runs/{run_id}")

    # -- sweeps ------------------------------------------------------------------------------

    def submit_sweep(
        self,
        *,
        grid: Mapping[str, list[Any]] | None = None,
        base: RunConfig | Mapping[str, Any] | None = None,
        configs: list[RunConfig | Mapping[str, Any]] | None = None,
        study: str | None = None,
        name: str | None = None,
        idempotency_key: str | None = None,
    ) -> str:
        """Queue a sweep (exactly one of ``grid`` over ``base``, ``configs``, ``study``); its id."""
        body: dict[str, Any] = {"name": name} if name else {}
        if grid is not None:
            body["grid"] = dict(grid)
            if base is not None:
                body["base"] = config_body(base, {})
        if configs is not None:
            body["configs"] = [config_body(c, {}) for c in configs]
        if study is not None:
            body["study"] = study
        answer = self._json(
            "POST", "/api/sweeps", json=body, headers=self._idempotent(idempotency_key)
        )
        return answer["id"]

    def sweep(self, sweep_id: str) -> dict[str, Any]:
        """Progress and the table of the sweep (``GET /api/sweeps/{id}``)."""
        return self._json("GET", f"/api/sweeps/{sweep_id}")

    def sweep_progress(self, sweep_id: str) -> dict[str, Any]:
        """The sweep without its table: ``progress`` (``done``, ``total``, ``fraction``,
        ``counts``) and what it is (``GET /api/sweeps/{id}/progress``)."""
        return self._json("GET", f"/api/sweeps/{sweep_id}/progress")

    def sweeps(self, *, limit: int = 50, offset: int = 0) -> dict[str, Any]:
        """One page of sweeps, newest first (``data``, ``count``, ``links``)."""
        return self._json("GET", "/api/sweeps", params={"limit": limit, "offset": offset})

    def wait_sweep(
        self,
        sweep_id: str,
        *,
        timeout_s: float | None = None,
        poll_s: float = 1.0,
        progress: bool | TextIO = True,
    ) -> dict[str, Any]:
        """Poll until every run of the sweep has ended; the sweep as :meth:`sweep` gives it.

        Polls :meth:`sweep_progress`, and asks for the table once, at the end."""

        def state(sweep: dict[str, Any]) -> tuple[float, str, bool]:
            p = sweep["progress"]
            eta = p.get("eta_s")
            note = f"{p['done']}/{p['total']} runs" + ("" if eta is None else f", ETA {eta:.0f} s")
            return p["fraction"], note, p["done"] >= p["total"]

        _poll(
            lambda: self.sweep_progress(sweep_id),
            state,
            label=f"sweep {sweep_id[:8]}",
            timeout_s=timeout_s,
            poll_s=poll_s,
            progress=progress,
        )
        return self.sweep(sweep_id)

    def cancel_sweep(self, sweep_id: str) -> dict[str, Any]:
        return self._json("POST", f"/api/sweeps/{sweep_id}/cancel")

    def delete_sweep(self, sweep_id: str) -> None:
        """Delete the sweep and all its runs."""
        self._request("DELETE", f"/api/sweeps/{sweep_id}")

    # -- the server --------------------------------------------------------------------------

    def version(self) -> dict[str, Any]:
        return self._json("GET", "/api/version")

    def health(self) -> dict[str, Any]:
        return self._json("GET", "/api/health")


T = TypeVar("T")


def _poll(
    fetch: Callable[[], T],
    state: Callable[[T], tuple[float, str, bool]],
    *,
    label: str,
    timeout_s: float | None,
    poll_s: float,
    progress: bool | TextIO,
    note_lines: bool = False,
) -> T:
    """``fetch()`` every ``poll_s`` until ``state`` says done (fraction, note, done), drawing a
    :class:`ProgressBar` unless ``progress`` is False; :class:`WaitTimeout` after ``timeout_s``."""
    stream = None if progress is True or progress is False else progress
    bar = None if progress is False else ProgressBar(label, stream, note_lines=note_lines)
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    try:
        while True:
            current = fetch()
            fraction, note, done = state(current)
            if bar is not None:
                bar.update(fraction, note)
            if done:
                return current
            if deadline is not None and time.monotonic() > deadline:
                raise WaitTimeout(f"{label}: still {note} after {timeout_s} s")
            time.sleep(poll_s)
    finally:
        if bar is not None:
            bar.close()
