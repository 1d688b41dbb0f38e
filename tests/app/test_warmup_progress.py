"""No silent cold start: a force-feedback run submitted as the service starts on an empty planner
cache says in its progress (the API's, and the Python client's progress line) that it waits for
the start-up warm-up's build, then completes.

A real server (uvicorn, one worker process, the warm-up's child processes) on a cache directory
of its own, empty (``BEAMSENSE_CACHE_DIR``, which the service's processes inherit). The run
tracks with eq 7 (no refinement); before its first tick it reads the geometry grid and the
critical stiffness, and whichever of them the warm-up still builds then, it waits for.
"""

from __future__ import annotations

import io
import threading
import time

from live_server import ServerProcess, free_port

from beamsense import Client

RUN = {"strategy": "force_feedback", "control": {"tracker": "eq7"}}
TERMINAL = ("succeeded", "failed", "cancelled")


def test_a_run_on_a_cold_cache_says_it_waits_for_the_warm_up(tmp_path):
    server = ServerProcess(
        database_url=f"sqlite:///{tmp_path / 'beamsense.db'}",
        port=free_port(),
        workers=1,
        cache_dir=tmp_path / "cache",  # BEAMSENSE_CACHE_DIR
    )
    server.start()
    seen: list[tuple[str, str | None, str | None]] = []  # (status, phase, message) as polled
    try:
        with server.client() as client:
            assert client.get("/api/health").json()["planner_cache"]["status"] == "warming"
            run_id = client.post("/api/runs", json=RUN).json()["id"]
            line = io.StringIO()  # not a terminal: a line per decile and per change of note

            def wait() -> None:
                with Client(server.url) as waiting:
                    waiting.wait(run_id, poll_s=0.1, progress=line)

            waiter = threading.Thread(target=wait)
            waiter.start()
            deadline = time.monotonic() + 180
            while time.monotonic() < deadline and (not seen or seen[-1][0] not in TERMINAL):
                run = client.get(f"/api/runs/{run_id}").json()
                seen.append((run["status"], run["progress"]["phase"], run["progress"]["message"]))
                time.sleep(0.05)
            waiter.join(timeout=30)
    finally:
        server.stop()
    assert run["status"] == "succeeded" and run["summary"]["outcome"] == "traversed", run
    # the warm-up's promise of its files ended with it
    assert not list((tmp_path / "cache" / "locks").glob("promise-*.json"))
    running = [s[1:] for s in seen if s[0] == "running"]
    waits = [message for phase, message in running if phase == "waiting_for_cache"]
    assert waits, seen
    for message in waits:
        assert message in (
            "waiting for the planner cache (geometry grid, built by the start-up warm-up)",
            "waiting for the planner cache (critical stiffness, built by the start-up warm-up)",
        )
    assert {phase for phase, _ in running} <= {"simulating", "waiting_for_cache"}, seen
    assert all(message is None for phase, message in running if phase == "simulating")
    assert {s[1:] for s in seen if s[0] != "running"} == {(None, None)}  # queued, then ended
    notes = [row.split("%", 1)[1].strip() for row in line.getvalue().splitlines()]
    assert notes[0] in ("queued", "running") and notes[-1] == "succeeded", notes
    assert set(notes) & set(waits), notes
