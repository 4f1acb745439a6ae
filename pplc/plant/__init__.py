"""The embedded cutter suction dredger (PLANT.md): logs, ground truth, environment.

Public API:

- :class:`PlantParams` (``PlantParams.from_config(d)``): vessel, soil, operator,
  sensor and environment parameters, the ``plant:`` section of the config;
- :func:`simulate_logs` ``(hours, seed, params) -> (logs, channels)``;
- :func:`write_raw` ``(outdir, hours, seed, plant_config) -> summary``;
- :class:`CSDPlantEnv`, registered as ``pplc/CSDPlant-v0``;
- :class:`Operator`, the human-operator model that wrote the logs;
- :class:`Plant`, the plant object both of them step.
"""

from gymnasium.envs.registration import register, registry

from pplc.plant.core import Plant
from pplc.plant.env import CSDPlantEnv
from pplc.plant.instruments import CHANNEL_NAMES, channel_table
from pplc.plant.operator import Operator
from pplc.plant.params import PlantParams, plant_schema
from pplc.plant.simulate import run_simulation, simulate_logs, summarize, write_raw

ENV_ID = "pplc/CSDPlant-v0"
if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="pplc.plant.env:CSDPlantEnv")

__all__ = [
    "CHANNEL_NAMES",
    "CSDPlantEnv",
    "ENV_ID",
    "Operator",
    "Plant",
    "PlantParams",
    "channel_table",
    "plant_schema",
    "run_simulation",
    "simulate_logs",
    "summarize",
    "write_raw",
]
