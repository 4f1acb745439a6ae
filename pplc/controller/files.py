"""The files under a results root that the controllers read, and the stage that writes each.

A deployable controller is assembled from a finished workflow's outputs; a
missing one is the user's mistake (the wrong folder, a stage not run yet), so
it is a :class:`~pplc.io.UserInputError` naming the file and the stage to run.
"""

from __future__ import annotations

from pathlib import Path

from pplc.io import UserInputError

#: key -> (path relative to the results root, the stage that writes it)
FILES = {
    "sdae": ("sdae/model.pt", "sdae"),
    "channels": ("clean/channels.csv", "ingest"),
    "report": ("clean/report.json", "ingest"),
    "logs": ("clean/logs.parquet", "ingest"),
    "reward": ("reward/spec.json", "reward"),
    "pi": ("pi/controller.json", "pi"),
    "forecast": ("forecast/model.json", "forecast"),
}


def policy_path(algo: str, seed: int) -> tuple[str, str]:
    """``agents/{algo}/seed{seed}/policy.pt`` and the stage that writes it."""
    return f"agents/{algo}/seed{int(seed)}/policy.pt", f"agent {algo}"


def results_file(results, key: str, *, algo: str = "td3", seed: int = 0) -> Path:
    """The path of ``key`` (a :data:`FILES` key or ``"policy"``) under ``results``; missing: a user error."""
    rel, stage = policy_path(algo, seed) if key == "policy" else FILES[key]
    path = Path(results) / rel
    if not path.is_file():
        raise UserInputError(f"not found; it is written by the '{stage}' stage", file=path)
    return path
