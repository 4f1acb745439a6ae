"""The logged transitions in the learned env's MDP: observation, action, reward of eq. 14-19, episodes.

One transition per row ``t`` of the codes' training split whose window
``t-window+1 … t`` and successor ``t+1`` lie in one run
(:func:`pplc.runs.window_ends`), exactly the transitions the dynamics model
was fitted on (§3.2), so the offline agents and PPLC's TD3 act in one MDP:

- **observation** ``s_t``: the window of SDAE codes ending at ``t``,
  standardised with the codes' training mean and std as the dynamics model
  computes them (:class:`pplc.dynamics.data.WindowData`), flattened row by
  row: what :meth:`pplc.envs.world.LearnedWorld.observe` gives;
- **action** ``a_t``: the logged setpoint at ``t`` (the one the model pairs
  with that window to predict ``t+1``) mapped to ``[-1, 1]`` by the learned
  env's :class:`~pplc.envs.action.ActionMap` (:meth:`ActionMap.to_action`,
  the inverse of its linear map onto the training range). The env also
  limits the setpoint's rate; ``beyond_rate_limit_share`` counts the logged
  changes it could not have made in one step;
- **reward** ``r_t``: eq. 15 (``r^j + w_s r^s``, eq. 16-19 after the min-max
  normalisation of eq. 14) of the **logged** safety channels at ``t`` and
  ``t+1`` (``RewardSpec.evaluate``), where the learned env judges decoded ones;
- **episodes**: maximal chains of consecutive transitions, so an episode ends
  where a run ends (an ingest cut, a dropped row, the split) or where a
  safety channel is not logged; never terminated (the learned env does not
  terminate by default), truncated at its last step.

Two layouts of the same numbers: :class:`Transitions` holds d3rlpy's flat one
(every episode's ``T + 1`` observations in a row, the last with reward 0 and
``timeout`` 1, which d3rlpy's ``MDPDataset`` turns into ``T`` transitions) and
:func:`write_minari` writes Minari's per-episode one (``T + 1`` observations,
``T`` actions and rewards) with ``minari.create_dataset_from_buffers``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.dynamics.data import WindowData, stack_windows
from pplc.envs.action import ActionMap, dredging_rate_limit
from pplc.io import UserInputError, atomic_path
from pplc.runs import window_ends

#: Minari's ``namespace/name-vN``; the dataset lies under ``<root>/pplc/dredger-logs-v0``.
DATASET_ID = "pplc/dredger-logs-v0"
ARRAYS = (
    "observations",
    "actions",
    "rewards",
    "terminals",
    "timeouts",
    "episode",
    "row",
    "setpoint",
    "safety",
)


def env_action_map(data: WindowData, rate_limit_m_min_per_s: float | None, percentile: float) -> ActionMap:
    """The learned env's :class:`ActionMap` from the codes alone (:meth:`LearnedWorld.action_map`).

    The range is the training range of the setpoint (what the dynamics model
    stores as ``action_low``/``action_high``), the rate limit the given one or
    the ``percentile`` of the operators' changes while dredging; no change at
    all leaves the setpoint free, as there.
    """
    low, high = data.action_range
    rate = rate_limit_m_min_per_s
    if rate is None:
        rate = dredging_rate_limit(data.frame, data.action, percentile)
        if not (math.isfinite(rate) and rate > 0):
            warnings.warn(
                "the training logs show no setpoint change while dredging: no rate limit", stacklevel=2
            )
            rate = high - low
    return ActionMap(low, high, float(rate))


def logged_channels(codes: pd.DataFrame, logs: pd.DataFrame, channels, path=None) -> np.ndarray:
    """``(len(codes), len(channels))``: the clean logs' values of ``channels`` at each codes row.

    The SDAE's codes keep a subset of the clean rows (it drops rows with a
    NaN input), with their timestamps, so rows are matched on ``timestamp``.
    """
    missing = [c for c in channels if c not in logs.columns]
    if missing:
        raise UserInputError(f"the reward's channels {missing} are not in the clean logs", file=path)
    if logs["timestamp"].duplicated().any():
        raise UserInputError("timestamps repeat: cannot match the codes to their rows", file=path)
    merged = codes[["timestamp"]].merge(
        logs[["timestamp", *channels]], on="timestamp", how="left", indicator=True
    )
    if (merged["_merge"] != "both").any():
        raise UserInputError(
            "codes rows missing from these clean logs: not the logs the SDAE encoded", file=path
        )
    return merged[list(channels)].to_numpy(dtype=np.float64)


@dataclass
class Transitions:
    """The offline dataset in d3rlpy's flat layout (see the module docstring); ``meta`` as JSON values.

    Per row: ``observations`` (N, window·code_dim) float32, ``actions`` (N, 1)
    float32 in [-1, 1], ``rewards`` (N,) float32, ``terminals`` and
    ``timeouts`` (N,) float32, ``episode`` (N,) its episode, ``row`` (N,) the
    codes row the observation's window ends at, ``setpoint`` (N,) the logged
    setpoint in m/min, ``safety`` (N, 5) the logged safety channels.
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminals: np.ndarray
    timeouts: np.ndarray
    episode: np.ndarray
    row: np.ndarray
    setpoint: np.ndarray
    safety: np.ndarray
    meta: dict

    @property
    def n_episodes(self) -> int:
        return int(self.timeouts.sum())

    @property
    def n_transitions(self) -> int:
        return len(self.rewards) - self.n_episodes

    def episodes(self):
        """``(rows, steps)`` index arrays per episode: its ``T + 1`` observation rows and its ``T`` steps."""
        ends = np.flatnonzero(self.timeouts) + 1
        for start, end in zip(np.r_[0, ends[:-1]], ends):
            yield np.arange(start, end), np.arange(start, end - 1)

    def steps(self) -> tuple[np.ndarray, ...]:
        """``(s, a, r, s', terminal)`` of every transition, one row per step (d3rlpy's flat layout undone)."""
        t = np.flatnonzero(self.timeouts == 0)  # an episode's last observation is only ever an s'
        return (
            self.observations[t],
            self.actions[t],
            self.rewards[t],
            self.observations[t + 1],
            self.terminals[t],
        )

    def policy_fields(self) -> dict:
        """What a ``policy.pt`` carries besides its actor (:mod:`pplc.envs.policy`'s keys)."""
        import torch

        m = self.meta
        return {
            "window": int(m["window"]),
            "code_dim": int(m["code_dim"]),
            "code_columns": list(m["code_columns"]),
            "obs_mean": torch.tensor(m["obs_mean"], dtype=torch.float32),
            "obs_std": torch.tensor(m["obs_std"], dtype=torch.float32),
            "action": dict(m["action"]),
        }

    def mdp_dataset(self):
        """d3rlpy's ``MDPDataset`` of these transitions (continuous actions, one per step)."""
        from pplc.offline.agent import import_d3rlpy

        d3rlpy = import_d3rlpy()
        return d3rlpy.dataset.MDPDataset(
            self.observations,
            self.actions,
            self.rewards,
            self.terminals,
            self.timeouts,
            action_space=d3rlpy.constants.ActionSpace.CONTINUOUS,
            action_size=int(self.actions.shape[1]),
        )

    def save(self, path) -> Path:
        """``np.savez`` of the arrays and ``meta`` (a JSON string), written atomically."""
        path = Path(path)
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, meta=np.array(json.dumps(self.meta)), **{k: getattr(self, k) for k in ARRAYS})
        return path

    @classmethod
    def load(cls, path) -> Transitions:
        """What :meth:`save` wrote; another file is a :class:`~pplc.io.UserInputError` naming it."""
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            raise UserInputError(f"not an offline dataset (.npz): {exc}", file=path) from None
        missing = [k for k in (*ARRAYS, "meta") if k not in arrays]
        if missing:
            raise UserInputError(f"not an offline dataset: it lacks {missing}", file=path)
        return cls(**{k: arrays[k] for k in ARRAYS}, meta=json.loads(str(arrays["meta"])))


def build_transitions(
    codes: pd.DataFrame,
    logs: pd.DataFrame,
    spec,
    action: str,
    window: int,
    *,
    rate_limit_m_min_per_s: float | None = None,
    rate_limit_percentile: float = 99.0,
    path=None,
) -> Transitions:
    """The training transitions of ``codes`` (``sdae/codes.parquet``) judged on ``logs``' safety channels."""
    if action not in codes.columns:
        raise UserInputError(f"the action channel '{action}' is not in the codes", file=path)
    try:
        data = WindowData(codes, window=window, action=action)
    except ValueError as exc:
        raise UserInputError(str(exc), file=path) from None
    amap = env_action_map(data, rate_limit_m_min_per_s, rate_limit_percentile)
    frame = data.frame
    safety = logged_channels(frame, logs, spec.channels, path)
    logged = np.isfinite(safety).all(axis=1)
    t = window_ends(frame, data.window, 1)["train"]
    n_windows = len(t)
    t = t[logged[t] & logged[t + 1]]
    if len(t) == 0:
        raise UserInputError(
            f"no training transition with a window of {data.window} rows in one run", file=path
        )
    new = np.r_[True, np.diff(t) != 1]  # a chain of t, t+1, ... is one episode
    episode_of_step = np.cumsum(new) - 1
    last = np.r_[np.flatnonzero(new)[1:] - 1, len(t) - 1]  # each episode's last step
    # observation rows: every step's t, and after each episode's last step its t + 1
    rows = np.sort(np.r_[t, t[last] + 1])
    is_final = np.zeros(len(rows), dtype=bool)
    is_final[np.searchsorted(rows, t[last] + 1)] = True
    episode = np.cumsum(np.r_[False, is_final[:-1]]).astype(np.int64)

    codes32 = frame[data.code_columns].to_numpy(dtype=np.float32)
    mean = data.stats["code_mean"].astype(np.float32)
    std = data.stats["code_std"].astype(np.float32)
    obs = ((stack_windows(codes32, rows, data.window) - mean) / std).reshape(len(rows), -1)
    setpoints = data.actions
    parts = spec.evaluate(safety[t], safety[t + 1])  # eq. 14-19 on the logged channels
    rewards = np.zeros(len(rows), dtype=np.float32)
    rewards[~is_final] = parts["reward"]
    # the logged change into a_t from the setpoint before it (in the window's run when window >= 2)
    before = np.maximum(t - 1, 0)
    run = frame["run"].to_numpy()
    jump = (np.abs(setpoints[t] - setpoints[before]) > amap.max_step * (1 + 1e-9)) & (run[before] == run[t])
    act = amap.to_action(setpoints[rows]).astype(np.float32)[:, None]
    steps = np.bincount(episode_of_step)
    hours = len(t) / 3600.0
    meta = {
        "dataset_id": DATASET_ID,
        "window": data.window,
        "code_dim": data.code_dim,
        "code_columns": list(data.code_columns),
        "obs_mean": mean.tolist(),
        "obs_std": std.tolist(),
        "action": {
            "channel": data.action,
            "low_m_min": amap.low,
            "high_m_min": amap.high,
            "rate_limit_m_min_per_s": amap.rate_limit,
        },
        "reward_channels": list(spec.channels),
        "concerns": list(spec.concerns),
        "episodes": int(len(steps)),
        "transitions": int(len(t)),
        "hours": hours,
        "training_windows": int(n_windows),
        "windows_without_logged_safety": int(n_windows - len(t)),
        "episode_steps": {
            "min": int(steps.min()),
            "median": float(np.median(steps)),
            "max": int(steps.max()),
        },
        "reward_mean_per_step": float(parts["reward"].mean()),
        "reward_per_hour": float(parts["reward"].sum() / hours),
        "tendency_per_hour": float(parts["tendency"].sum() / hours),
        "safety_per_hour": float(parts["safety"].sum() / hours),
        "violation_share": float(parts["violations"].any(axis=1).mean()),
        "beyond_rate_limit_share": float(jump.mean()),
        "actions_at_bounds_share": float((np.abs(act[~is_final, 0]) >= 1.0).mean()),
    }
    return Transitions(
        observations=np.ascontiguousarray(obs, dtype=np.float32),
        actions=act,
        rewards=rewards,
        terminals=np.zeros(len(rows), dtype=np.float32),
        timeouts=is_final.astype(np.float32),
        episode=episode,
        row=rows.astype(np.int64),
        setpoint=setpoints[rows].astype(np.float64),
        safety=safety[rows],
        meta=meta,
    )


@contextlib.contextmanager
def minari_root(root):
    """``MINARI_DATASETS_PATH`` set to ``root`` inside the block (Minari reads it at every call)."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield Path(root)
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def write_minari(root, tr: Transitions, description: str = "") -> Path:
    """Write ``tr`` as the Minari dataset :data:`DATASET_ID` under ``root`` (replaced whole, atomically).

    Built in a temporary folder beside ``root`` with ready-made
    ``EpisodeBuffer``\\ s and ``create_dataset_from_buffers`` (hdf5, no jax),
    then renamed onto ``root``. Each episode's ``infos`` hold, per
    observation, the codes ``row``, the logged ``setpoint_m_min`` and the
    logged ``safety_channels`` the rewards were computed from.
    """
    import gymnasium as gym
    import minari
    from minari.data_collector import EpisodeBuffer

    root = Path(root)
    # absolute: Minari joins a relative dataset path onto itself when it sizes the file it wrote
    tmp = root.absolute().parent / f".{root.name}.{os.getpid()}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    d = tr.observations.shape[1]
    buffers = []
    for i, (rows, steps) in enumerate(tr.episodes()):
        truncations = np.zeros(len(steps), dtype=bool)
        truncations[-1] = True
        buffers.append(
            EpisodeBuffer(
                id=i,
                observations=tr.observations[rows],
                actions=tr.actions[steps],
                rewards=tr.rewards[steps].astype(np.float64),
                terminations=np.zeros(len(steps), dtype=bool),
                truncations=truncations,
                infos={
                    "row": tr.row[rows],
                    "setpoint_m_min": tr.setpoint[rows],
                    "safety_channels": tr.safety[rows],
                },
            )
        )
    try:
        with minari_root(tmp), warnings.catch_warnings():
            # its advice to name an eval env, a code permalink and an e-mail: there are none to name
            warnings.filterwarnings("ignore", category=UserWarning, module="minari.utils")
            minari.create_dataset_from_buffers(
                dataset_id=DATASET_ID,
                buffer=buffers,
                observation_space=gym.spaces.Box(-np.inf, np.inf, (d,), np.float32),
                action_space=gym.spaces.Box(-1.0, 1.0, (1,), np.float32),
                algorithm_name="operators (logged)",
                author="PPLC",
                description=description,
                data_format="hdf5",
            )
        if root.exists():
            shutil.rmtree(root)
        os.replace(tmp, root)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return root / DATASET_ID
