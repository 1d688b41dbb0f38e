from __future__ import annotations

import json
import subprocess
import sys

import pytest

from sim.cli import build_parser, config_from_args
from sim.config import RowConfig, RunConfig, config_fields
from sim.result import SCHEMA_VERSION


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
    assert data["schema_version"] == SCHEMA_VERSION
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


def test_force_feedback_flags_reach_the_config_and_the_summary(tmp_path):
    """--quasi-static-plan and --fixed-window are plain switches: each must land in the run's
    config (a flag missing from the CLI's path list was once silently dropped)."""
    out = tmp_path / "ff.json"
    proc = _run(
        "run",
        "--strategy",
        "force_feedback",
        "--k",
        "0.2",
        "--quasi-static-plan",
        "--fixed-window",
        "--json",
        str(out),
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert data["config"]["control"]["plan_damping"] is False
    assert data["config"]["sensing"]["adaptive"] is False
    assert data["plan"]["predicted_dissipation_mj"] == 0.0
    assert "by phase    approach" in proc.stdout and "sensing and delay" in proc.stdout
    assert "mode          roll  (planned" in proc.stdout


def _other_value(field):
    """A valid value of ``field`` other than its default, as a command-line word (None for a
    switch)."""
    if isinstance(field.default, bool):
        return None
    if isinstance(field.default, tuple):
        return '[{"k1": 0.5, "spacing": 0.6}, {}]'
    if field.choices is not None:
        return next(c for c in field.choices if c != field.default)
    low, high = field.bounds
    value = low if field.default != low else high
    return str(int(value) if isinstance(field.default, int) else value)


@pytest.mark.parametrize("field", config_fields(), ids=lambda f: f.path)
def test_every_config_field_has_a_flag_that_reaches_the_config(field):
    # the delay must stay >= the sensing time
    extra = {
        "control.sensorimotor_delay_s": ["--sensing-time", "0.025"],
        "field.k_max": ["--field-k-min", "0.001"],  # k_min <= k_max
    }.get(field.path, [])
    word = _other_value(field)
    argv = ["run", f"--{field.flag}", *([] if word is None else [word]), *extra]
    config = config_from_args(build_parser().parse_args(argv))
    node = config
    for part in field.path.split("."):
        node = getattr(node, part)
    assert node != field.default
    if isinstance(field.default, tuple):
        assert node == (RowConfig(k1=0.5, spacing=0.6), RowConfig())
        return
    assert node == (not field.default if word is None else type(field.default)(word))


def _leaves(tree, prefix=""):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _leaves(value, f"{prefix}{key}.")
        else:
            yield prefix + key


def test_flags_are_unique_and_cover_every_field():
    flags = [f.flag for f in config_fields()]
    assert len(flags) == len(set(flags))
    assert [f.path for f in config_fields()] == list(_leaves(RunConfig().to_dict()))


def test_version_names_the_package_and_the_source() -> None:
    proc = _run("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("beamsense ")
    assert "git:" in proc.stdout or "beamsense" in proc.stdout.split("(")[1]


def test_json_to_stdout_and_the_exports(tmp_path) -> None:
    csv_path, npz_path, mjcf_path = tmp_path / "s.csv", tmp_path / "s.npz", tmp_path / "m.zip"
    proc = _run(
        "run", "--strategy", "push", "--time-limit", "1", "--json", "-",
        "--csv", str(csv_path), "--npz", str(npz_path), "--mjcf", str(mjcf_path),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)  # stdout is the result alone; the summary went to stderr
    assert data["outcome"] == "stuck" and "outcome       stuck" in proc.stderr
    n = len(data["series"]["t_s"])
    assert len(csv_path.read_text().splitlines()) == n + 1
    assert npz_path.stat().st_size > 0 and mjcf_path.stat().st_size > 0


def test_help_gives_each_fields_default() -> None:
    help_text = " ".join(
        build_parser()._subparsers._group_actions[0].choices["run"].format_help().split()
    )
    for f in config_fields():
        if not isinstance(f.default, bool):
            shown = f"{f.default:g}" if isinstance(f.default, float) else str(f.default)
            shown = "[]" if f.default == () else shown
            assert f"default {shown}" in help_text, f.path


def test_an_unknown_study_is_one_line_and_exit_2() -> None:
    proc = _run("reproduce", "tabel4")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "unknown study 'tabel4'" in proc.stderr and "table4" in proc.stderr
