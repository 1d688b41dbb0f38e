"""beamsense from Python: the simulator and the service's client in one namespace.

    import beamsense
    result = beamsense.simulate(beamsense.RunConfig(strategy="push").replace(beams={"k1": 0.5}))
    result.to_dataframe()                    # with pandas installed
    with beamsense.Client("http://127.0.0.1:8000") as client:
        result = client.run(strategy="force_feedback", beams={"k1": 0.05, "k2": 0.05})
    field = beamsense.simulate(beamsense.RunConfig(strategy="avoid").replace(field={"count": 5}))

A facade over ``sim`` (the simulator) and :mod:`beamsense.client` (the REST API); the layers
below stay as they are (docs/architecture.md).
"""

from beamsense.client import ApiError, Client, Run, WaitTimeout
from sim.config import (
    BeamsConfig,
    ConfigError,
    ContactConfig,
    ControlConfig,
    FieldConfig,
    OptimalConfig,
    OscillationConfig,
    RowConfig,
    RunConfig,
    SensingConfig,
)
from sim.export import mjcf_bundle, series_csv, series_npz
from sim.result import RunResult, load_result
from sim.run import simulate
from sim.versions import package_version

__version__ = package_version("beamsense")

__all__ = [
    "ApiError",
    "BeamsConfig",
    "Client",
    "ConfigError",
    "ContactConfig",
    "ControlConfig",
    "FieldConfig",
    "OptimalConfig",
    "OscillationConfig",
    "RowConfig",
    "Run",
    "RunConfig",
    "RunResult",
    "SensingConfig",
    "WaitTimeout",
    "load_result",
    "mjcf_bundle",
    "series_csv",
    "series_npz",
    "simulate",
]
