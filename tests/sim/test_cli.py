from __future__ import annotations

import json
import subprocess
import sys


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "sim.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_run_prints_a_summary_and_writes_json(tmp_path):
    out = tmp_path / "r.json"
    proc = _run("run", "--strategy", "push", "--k", "0.01", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "outcome       traversed" in proc.stdout
    data = json.loads(out.read_text())
    assert data["schema_version"] == 1
    assert data["config"]["beams"]["k1"] == 0.01 and data["config"]["beams"]["k2"] == 0.01
    assert data["outcome"] == "traversed"
    assert data["versions"]["mujoco"]
    n = len(data["series"]["t_s"])
    assert n > 100 and len(data["series"]["contact1_force_n"]) == n
    assert abs(data["series"]["t_s"][1] - data["series"]["t_s"][0] - 0.01) < 1e-9  # 100 Hz
    assert data["energy"]["total_mj"] > 0


def test_bad_value_names_the_field_and_bound():
    proc = _run("run", "--k1", "9")
    assert proc.returncode == 2
    assert "beams.k1" in proc.stderr and "5.0" in proc.stderr


def test_help_names_units_and_bounds():
    proc = _run("run", "--help")
    assert "N m/rad in [0.001, 5]" in proc.stdout
    assert "--time-limit" in proc.stdout
