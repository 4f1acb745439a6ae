"""The embedded cutter suction dredger (``docs/plant.md``): logs, ground truth, environment.

Public API (imported lazily, so that reading the parameters or declaring the
``simulate`` stage does not compile the physics):

- :class:`PlantParams` (``PlantParams.from_config(d)``): vessel, soil, operator, procedure,
  sensor and environment parameters, the ``plant:`` section of the config;
- :func:`simulate_logs` ``(hours, seed, params) -> (logs, channels)``;
- :func:`write_raw` ``(outdir, hours, seed, params) -> (summary, artifacts)``;
- :class:`CSDPlantEnv`, registered as ``pplc/CSDPlant-v0``;
- :class:`Operator`, the human-operator model that wrote the logs;
- :class:`Plant`, the plant object both of them step.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from pplc.lazy import exports

ENV_ID = "pplc/CSDPlant-v0"
if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="pplc.plant.env:CSDPlantEnv")

_WHERE = {
    "Plant": "core",
    "CSDPlantEnv": "env",
    "CHANNEL_NAMES": "instruments",
    "channel_table": "instruments",
    "Operator": "operator",
    "PlantParams": "params",
    "plant_schema": "params",
    "run_simulation": "simulate",
    "simulate_logs": "simulate",
    "summarize": "simulate",
    "write_raw": "simulate",
}

__getattr__ = exports("pplc.plant", _WHERE)


__all__ = ["ENV_ID", *sorted(_WHERE)]
