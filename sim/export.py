"""A run's result in the formats other tools read (docs/api.md#exports).

- ``series_csv``: the time series as CSV, one row per sample, one column per
  :func:`sim.result.flat_series` entry (units in the names, NaN as an empty cell): pandas, a
  spreadsheet, any plotting tool.
- ``series_npz``: the same series as NumPy arrays under the result's own names (vectors (N, 3)),
  with a ``meta`` JSON string (run id, units, config): ``numpy.load`` without pickle.
- ``mjcf_bundle``: a zip of the run's MJCF model, rebuilt from its config by the same
  :func:`sim.world.build_mjcf` the run used, with the recorded trajectory as keyframes (MuJoCo's
  viewer loads them with its *Key* slider), the trajectory as ``trajectory.npz`` and a replay
  script. The joints' positions are the recorded series (``sim.world.JOINTS``), so
  ``mj_forward`` on a row gives the run's poses.
"""

from __future__ import annotations

import io
import json
import zipfile
from typing import Any

import numpy as np

from sim.config import RunConfig
from sim.result import RunResult, n_beams_of, series_unit
from sim.world import JOINTS, build_mjcf

# The series holding each joint's position, in the order of sim.world.JOINTS (a one-row world;
# a field's later beams follow as theta3_rad, ...: joint_names).
JOINT_SERIES = ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "theta1_rad", "theta2_rad")


def joint_names(result: RunResult) -> tuple[str, ...]:
    """The run's world's joints in qpos order: JOINTS, then a field's later beams."""
    return JOINTS + tuple(f"theta{i}" for i in range(3, n_beams_of(result.series) + 1))


MAX_KEYFRAMES = 1000  # keyframes in the bundled model; trajectory.npz keeps every sample


def series_csv(result: RunResult) -> str:
    """The series as CSV text (module doc)."""
    columns = result.columns()
    out = io.StringIO()
    out.write(",".join(columns) + "\n")
    if columns:
        table = np.column_stack(list(columns.values()))
        np.savetxt(out, table, fmt="%.9g", delimiter=",")
    # NaN (a beam not in contact) is an empty cell; "%g" writes it as the token "nan"
    return out.getvalue().replace("nan", "")


def series_npz(result: RunResult) -> bytes:
    """The series as an ``.npz`` archive (module doc)."""
    meta = {
        "run_id": result.run_id,
        "units": {name: series_unit(name) for name in result.series},
        "config": result.config,
        "versions": result.versions,
    }
    buf = io.BytesIO()
    arrays: dict[str, Any] = {"meta": np.array(json.dumps(meta)), **result.series}
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def trajectory(result: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,), qpos (N, 5 + beams)): the recorded joint positions in the model's qpos order."""
    names = JOINT_SERIES + tuple(f"theta{i}_rad" for i in range(3, n_beams_of(result.series) + 1))
    return result.series["t_s"], np.column_stack([result.series[s] for s in names])


def replay_mjcf(result: RunResult, *, max_keyframes: int = MAX_KEYFRAMES) -> str:
    """The run's MJCF with up to ``max_keyframes`` evenly spaced samples as keyframes."""
    xml = build_mjcf(RunConfig.from_dict(result.config))
    t, qpos = trajectory(result)
    if len(t) == 0:
        return xml
    rows = np.unique(np.linspace(0, len(t) - 1, min(len(t), max_keyframes)).round().astype(int))
    keys = "\n".join(
        f'    <key time="{t[i]:.6g}" qpos="{" ".join(f"{q:.9g}" for q in qpos[i])}"/>' for i in rows
    )
    return xml.replace("</mujoco>", f"  <keyframe>\n{keys}\n  </keyframe>\n</mujoco>")


REPLAY_SCRIPT = '''"""Replay a beamsense run in MuJoCo's viewer: python replay.py (needs mujoco)."""

import time
from pathlib import Path

import mujoco
import mujoco.viewer
import numpy as np

here = Path(__file__).parent
model = mujoco.MjModel.from_xml_path(str(here / "model.xml"))
data = mujoco.MjData(model)
traj = np.load(here / "trajectory.npz")
t, qpos = traj["t_s"], traj["qpos"]
with mujoco.viewer.launch_passive(model, data) as viewer:
    while viewer.is_running():
        start = time.perf_counter()
        for i in range(len(t)):
            if not viewer.is_running():
                break
            data.qpos[:] = qpos[i]
            data.time = t[i]
            mujoco.mj_forward(model, data)
            viewer.sync()
            time.sleep(max(0.0, t[i] - t[0] - (time.perf_counter() - start)))
'''

BUNDLE_README = """A beamsense run {run_id}: its MuJoCo model and recorded trajectory.

model.xml        the run's world (MJCF), with the trajectory as keyframes:
                 python -m mujoco.viewer --mjcf=model.xml, then the Key slider
trajectory.npz   t_s (N,) and qpos (N, {nq}) in the joint order {joints}
replay.py        plays the trajectory at real time: python replay.py
"""


def mjcf_bundle(result: RunResult) -> bytes:
    """The zip of model.xml, trajectory.npz, replay.py and README.txt (module doc)."""
    t, qpos = trajectory(result)
    npz = io.BytesIO()
    joints = joint_names(result)
    np.savez_compressed(npz, t_s=t, qpos=qpos, joints=np.array(joints))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("model.xml", replay_mjcf(result))
        z.writestr("trajectory.npz", npz.getvalue())
        z.writestr("replay.py", REPLAY_SCRIPT)
        z.writestr(
            "README.txt",
            BUNDLE_README.format(run_id=result.run_id, joints=joints, nq=len(joints)),
        )
    return buf.getvalue()
