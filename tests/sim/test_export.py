"""A result's exports and its way back in: CSV, NPZ and the MJCF bundle against the series they
came from, the result file's round trip, notebook-style config changes."""

from __future__ import annotations

import csv
import gzip
import io
import json
import zipfile

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim import export
from sim.config import BeamsConfig, ConfigError, ControlConfig, RunConfig
from sim.result import (
    SERIES_SCALARS,
    SERIES_VECTORS,
    RunResult,
    load_result,
    series_unit,
    vector_column,
)
from sim.run import simulate
from sim.world import JOINTS


@pytest.fixture(scope="module")
def result() -> RunResult:
    """A stiff-beam push run, read back from its JSON as a downloaded file would be."""
    run = simulate(RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.1)))
    return RunResult.from_json(json.loads(json.dumps(run.to_json())))


def _rotation(roll: float, pitch: float) -> np.ndarray:
    """R = Rx(roll) Ry(pitch) (docs/model.md#conventions): intrinsic X then Y."""
    return Rotation.from_euler("XY", [roll, pitch]).as_matrix()


def test_the_json_round_trip_keeps_every_series_and_figure(tmp_path) -> None:
    run = simulate(RunConfig(strategy="push", time_limit_s=2.0))
    data = run.to_json()
    back = RunResult.from_json(json.loads(json.dumps(data)))
    again, stored = back.to_json(), json.loads(json.dumps(data))
    # the summary is recomputed from the series, which the file keeps to 7 decimals
    summary, stored_summary = again.pop("summary"), stored.pop("summary")
    assert summary.keys() == stored_summary.keys()
    for key, value in stored_summary.items():
        same = value == summary[key] or summary[key] == pytest.approx(value, abs=1e-5)
        assert same, (key, summary[key], value)
    assert again == stored
    assert set(back.series) == set(SERIES_SCALARS) | set(SERIES_VECTORS)
    # NaN (no contact) survives as null and comes back as NaN
    assert np.isnan(back.series["contact1_point_m"][0]).all()
    np.testing.assert_allclose(back.series["x_m"], run.series["x_m"], atol=1e-7)
    assert back.energy.total_mj == pytest.approx(run.energy.total_mj)
    plain, packed = tmp_path / "r.json", tmp_path / "r.json.gz"
    plain.write_text(json.dumps(data))
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    for path in (plain, packed):
        assert load_result(path).to_json() == back.to_json()
    with pytest.raises(ValueError, match="schema_version = 99"):
        RunResult.from_json({**data, "schema_version": 99})


def test_csv_columns_and_values_are_the_series(result: RunResult) -> None:
    rows = list(csv.reader(io.StringIO(export.series_csv(result))))
    header, body = rows[0], rows[1:]
    expected = list(SERIES_SCALARS) + [
        vector_column(name, axis) for name in SERIES_VECTORS for axis in "xyz"
    ]
    assert header == expected and len(body) == len(result.series["t_s"])
    table = np.array([[float(v) if v else np.nan for v in row] for row in body])
    for j, name in enumerate(SERIES_SCALARS):
        np.testing.assert_allclose(table[:, j], result.series[name], rtol=1e-8, atol=1e-12)
    for i, axis in enumerate("xyz"):
        j = header.index(vector_column("contact1_force_n", axis))
        np.testing.assert_allclose(table[:, j], result.series["contact1_force_n"][:, i], rtol=1e-8)
    assert header.index("force_total_x_n") > 0 and series_unit("pitch_rate_rad_s") == "rad/s"


def test_npz_holds_the_series_under_their_names_with_units(result: RunResult) -> None:
    npz = np.load(io.BytesIO(export.series_npz(result)))  # no pickle needed
    meta = json.loads(str(npz["meta"]))
    assert set(npz.files) - {"meta"} == set(result.series)
    for name, values in result.series.items():
        np.testing.assert_array_equal(npz[name], values)
        assert meta["units"][name] == series_unit(name)
    assert npz["contact2_force_n"].shape == (len(result.series["t_s"]), 3)
    assert meta["config"] == result.config


def test_the_mjcf_bundle_replays_the_stored_poses(result: RunResult) -> None:
    bundle = zipfile.ZipFile(io.BytesIO(export.mjcf_bundle(result)))
    assert set(bundle.namelist()) == {"model.xml", "trajectory.npz", "replay.py", "README.txt"}
    model = mujoco.MjModel.from_xml_string(bundle.read("model.xml").decode())
    data = mujoco.MjData(model)
    traj = np.load(io.BytesIO(bundle.read("trajectory.npz")))
    assert tuple(traj["joints"]) == JOINTS
    s = result.series
    np.testing.assert_array_equal(traj["t_s"], s["t_s"])
    assert model.nkey == min(len(s["t_s"]), export.MAX_KEYFRAMES)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "body")
    beams = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"beam{i}") for i in (1, 2)]
    rows = range(0, len(s["t_s"]), 7)
    for i in rows:
        data.qpos[:] = traj["qpos"][i]
        mujoco.mj_forward(model, data)
        centre = (s["x_m"][i], s["y_m"][i], s["z_m"][i])
        np.testing.assert_allclose(data.geom_xpos[body], centre, atol=1e-9)
        rotation = _rotation(s["roll_rad"][i], s["pitch_rad"][i])
        np.testing.assert_allclose(data.geom_xmat[body].reshape(3, 3), rotation, atol=1e-9)
        for b, theta in zip(beams, (s["theta1_rad"][i], s["theta2_rad"][i]), strict=True):
            np.testing.assert_allclose(data.xmat[b].reshape(3, 3), _rotation(0, theta), atol=1e-9)
    pushed = int(np.argmax(s["theta1_rad"]))
    assert s["theta1_rad"][pushed] > 0.5  # the rows checked include the beams pushed over
    # the keyframes are the same trajectory
    mujoco.mj_resetDataKeyframe(model, data, model.nkey - 1)
    np.testing.assert_allclose(data.qpos, traj["qpos"][-1], atol=1e-8)
    assert data.time == pytest.approx(s["t_s"][-1])


def test_to_dataframe_has_one_column_per_flat_series(result: RunResult) -> None:
    pd = pytest.importorskip("pandas")
    frame = result.to_dataframe()
    assert isinstance(frame, pd.DataFrame)
    assert list(frame.columns) == list(result.columns()) and len(frame) == len(result.series["t_s"])
    assert frame["force_total_x_n"].min() == pytest.approx(
        result.series["force_total_n"][:, 0].min()
    )


def test_config_changes_without_dotted_strings() -> None:
    base = RunConfig()
    changed = base.replace(strategy="push", beams={"k1": 0.5}, control=ControlConfig(kp=0.3))
    assert (changed.strategy, changed.beams.k1, changed.beams.k2) == ("push", 0.5, base.beams.k2)
    assert changed.control == ControlConfig(kp=0.3)
    assert base.replace(**{"beams.k2": 0.3}).beams.k2 == 0.3  # dotted paths still work
    with pytest.raises(ConfigError, match="beams.stiffness: unknown field"):
        base.replace(beams={"stiffness": 1.0})
    with pytest.raises(ConfigError, match=r"beams.k1: must be in \[0.001, 5.0\]"):
        base.replace(beams={"k1": 9.0})
    with pytest.raises(ConfigError, match="beams: expected an object"):
        RunConfig.from_dict({"beams": 3})


def test_the_package_top_has_the_notebook_entry_points() -> None:
    import beamsense

    result = beamsense.simulate(beamsense.RunConfig(strategy="push", time_limit_s=1.0))
    assert isinstance(result, beamsense.RunResult) and result.outcome == "stuck"
    assert {"simulate", "RunConfig", "RunResult", "load_result", "Client"} <= set(beamsense.__all__)
    assert result.versions["source"] and result.versions["scipy"] and result.versions["platform"]
