"""The stages of the workflow, in DAG order: name -> the module that declares it (``STAGE``).

Importing a stage module is cheap (no torch); the CLI and the config schema
generator read every declaration from here.
"""

from __future__ import annotations

import importlib

from pplc.stage import Stage

STAGE_MODULES: dict[str, str] = {
    "simulate": "pplc.plant.stage",
    "ingest": "pplc.ingest",
    "screen": "pplc.screen",  # its Params declare the screen: section, so it comes before its parts
    "screen-mic": "pplc.screen_mic",
    "sdae": "pplc.sdae.stage",
    "som": "pplc.som.stage",
    "reward": "pplc.reward.stage",
    "dynamics": "pplc.dynamics.stage",
    "dynamics-compare": "pplc.dynamics.compare",
    "agent": "pplc.agents.stage",
    "agents-compare": "pplc.agents.compare",
    "offline-dataset": "pplc.offline.dataset",
    "offline-agent": "pplc.offline.stage",
    "pi": "pplc.controller.stage",
    "forecast": "pplc.controller.forecast_stage",
    "evaluate-rollouts": "pplc.evaluate.rollouts",
    "evaluate-validity": "pplc.evaluate.validity",
    "evaluate": "pplc.evaluate.stage",
    "report": "pplc.report.stage",
}


def get(name: str) -> Stage:
    """The declaration of stage ``name``."""
    return importlib.import_module(STAGE_MODULES[name]).STAGE


def all_stages() -> list[Stage]:
    return [get(name) for name in STAGE_MODULES]
