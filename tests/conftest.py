"""Shared fixtures: small synthetic monitoring logs, a CLI runner and a real ``mlflow server``."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent

ROLE_ARGS = [
    "--timestamp", "time",
    "--target", "cv_pct",
    "--action", "swing_m_min",
    "--density", "density_t_m3",
    "--cutter-current", "cutter_a",
    "--pump-current", "pump_a",
    "--vacuum", "vacuum_kpa",
    "--velocity", "velocity_m_s",
]  # fmt: skip


def synthetic_logs(n: int = 600, seed: int = 0, dt_s: float = 1.0) -> pd.DataFrame:
    """A small log with the role channels, a few unrelated ones, noise, at ``dt_s`` seconds."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt_s
    swing = 10 + 3 * np.sin(2 * np.pi * t / 90) + rng.normal(0, 0.2, n)
    cv = 12 + 0.8 * np.roll(swing, 15) + rng.normal(0, 0.3, n)
    df = pd.DataFrame(
        {
            "time": pd.Timestamp("2024-05-01 06:00:00") + pd.to_timedelta(t, unit="s"),
            "cv_pct": cv,
            "swing_m_min": swing,
            "density_t_m3": 1.025 + cv / 100 * 1.625 + rng.normal(0, 0.005, n),
            "cutter_a": 90 + 4 * swing + rng.normal(0, 2, n),
            "pump_a": 140 + 0.8 * cv + rng.normal(0, 1, n),
            "vacuum_kpa": 40 + 0.6 * cv + rng.normal(0, 0.5, n),
            "velocity_m_s": 5.4 - 0.02 * cv + rng.normal(0, 0.02, n),
            "air_temp_degc": 15 + np.cumsum(rng.normal(0, 0.01, n)),
            "pump_running_flag": np.ones(n),
            "gear_mode": (t // 120 % 3).astype(float),
        }
    )
    return df


@pytest.fixture
def logs_df() -> pd.DataFrame:
    return synthetic_logs()


def run_pplc(*args, cwd=ROOT, env=None, timeout=300) -> subprocess.CompletedProcess:
    """Run ``python -m pplc ARGS`` as a subprocess, as a user would."""
    full_env = {**os.environ, **(env or {})}
    full_env.pop("MLFLOW_RUN_ID", None)
    return subprocess.run(
        [sys.executable, "-m", "pplc", *map(str, args)],
        cwd=cwd,
        env=full_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def write_clean(folder: Path, frame: pd.DataFrame, target: str, action: str, safety=None, train_fraction=0.8):
    """Write ``frame`` as ingest would: ``logs.parquet`` with ``split`` and ``run``, and ``channels.csv``.

    ``frame`` holds ``timestamp``, ``segment`` and the channels; ``safety``
    maps a concern to its channel. Returns ``{"logs": ..., "channels": ...}``
    (a stage's inputs).
    """
    from pplc.runs import chronological_split, run_ids

    folder.mkdir(parents=True, exist_ok=True)
    frame = frame.reset_index(drop=True)
    split = chronological_split(len(frame), train_fraction)
    facts = {"split": split, "run": run_ids(frame["segment"].to_numpy(), split)}
    cols = [c for c in frame.columns if c not in ("timestamp", "segment")]
    clean = pd.concat([frame[["timestamp", "segment"]], pd.DataFrame(facts), frame[cols]], axis=1)
    clean.to_parquet(folder / "logs.parquet", index=False)
    concern_of = {v: k for k, v in (safety or {}).items()}
    role = {target: "target", action: "action", **dict.fromkeys(concern_of, "safety")}
    pd.DataFrame(
        {
            "name": cols,
            "unit": "",
            "role": [role.get(c, "") for c in cols],
            "concern": [concern_of.get(c, "") for c in cols],
        }
    ).to_csv(folder / "channels.csv", index=False)
    return {"logs": folder / "logs.parquet", "channels": folder / "channels.csv"}


def toy_reward_spec(train: pd.DataFrame, safety: dict[str, str], target: str = "cv_pct"):
    """A reward spec of ``train``'s safety channels (``safety``: concern -> column, in the
    source's order): thresholds at mean ± 2 std on each concern's alarm side, the goal the median."""
    from pplc.reward.spec import RewardSpec

    H = train[list(safety.values())].to_numpy()
    mean, std = H.mean(0), H.std(0)
    high = np.array([True, True, True, True, False])
    return RewardSpec(
        list(safety.values()),
        list(safety),
        ["high", "high", "high", "high", "low"],
        H.min(0),
        H.max(0),
        np.median(H, 0),
        np.where(high, mean + 2 * std, mean - 2 * std),
        np.full(5, np.nan),
        meta={"target": target, "goal_method": {"quantile": 0.9, "basis": "safe rows"}},
    )


@pytest.fixture
def spec():
    """A reward spec on 0-10 (ĥ = h / 10), goal 5, thresholds 8 (upper) and 2 (velocity, lower)."""
    from pplc.channels import SAFETY_CONCERNS
    from pplc.reward.spec import RewardSpec

    return RewardSpec(
        channels=("rho", "i_cut", "i_pump", "vac", "vel"),
        concerns=tuple(SAFETY_CONCERNS),
        sides=tuple(SAFETY_CONCERNS.values()),
        minimum=np.zeros(5),
        maximum=np.full(5, 10.0),
        goal=np.full(5, 5.0),
        threshold=np.array([8.0, 8.0, 8.0, 8.0, 2.0]),
        alarm=np.array([9.5, 9.5, 9.5, 9.5, np.nan]),
    )


def mlflow_api(port: int, path: str, body=None) -> dict:
    """One call of the MLflow REST API of the server on 127.0.0.1:``port`` (POST when ``body`` is given)."""
    url = f"http://127.0.0.1:{port}/api/2.0/mlflow/{path}"
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def mlflow_server(store_uri: str, ready: str, timeout_s: float = 120):
    """A real ``mlflow server`` on 127.0.0.1 over ``store_uri``; yields its port.

    It is up once the API answers ``ready`` (a GET path of :func:`mlflow_api`, e.g. the experiment
    the test reads), waited for up to ``timeout_s``. Its process group is ended on the way out:
    the server's job consumers outlive its own PID.
    """
    port = _free_port()
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "mlflow"), "server", "--host", "127.0.0.1", "--port", str(port),
         "--workers", "1", "--backend-store-uri", store_uri],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.time() + timeout_s
        while True:
            try:
                mlflow_api(port, ready)
                break
            except OSError:
                if time.time() > deadline or proc.poll() is not None:
                    raise
                time.sleep(1)
        yield port
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
