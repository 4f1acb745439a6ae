"""The plant as a Gymnasium environment (docs/plant.md, "The plant as an environment").

``CSDPlantEnv`` steps the same :class:`~pplc.plant.core.Plant` that writes
the logs. Action: the swing-speed setpoint in m/min, ``Box(0, 25, (1,))``.
Observation: the raw channel vector (float32) in the order of
``channels.csv`` (:attr:`CSDPlantEnv.channel_names`). An episode starts from
an operating point drawn from the reset seed, lasts ``horizon`` steps
(``truncated``) unless the line blocks (``terminated``). ``info`` carries the
physical KPIs: ``production_m3_h`` (solids, source eq. 1), ``cv_pct``,
``alarms`` (concern -> bool, on the noise-free measurements), ``blockage``,
``setpoint_m_min`` (the setpoint in force), ``forced_stop`` (``""``,
``"carriage_reset"`` or ``"anchor_move"``: the dredging procedure holds the
coming second's swing at zero whatever the action, :mod:`pplc.plant.procedure`;
the observation's ``carriage_reset_flag`` and ``anchor_move_flag`` show the same) and
``swinging`` (the cutter moved in the last second), so evaluations can report
production per hour of swinging.

The default reward is a plain production-minus-alarms signal,
``production / production_scale − alarm_penalty · (alarms active) −
blockage_penalty · blockage``; pass ``reward_fn(info) -> float`` to replace it
(the workflow's learned reward lives elsewhere).

By default the observation carries noise, vibration, quantisation and the
densitometer lag but no sensor faults (NaN dropouts would break the
observation space and ``check_env``'s determinism check); ``sensor_faults=True``
adds spikes, stuck sensors and dropouts as in the logs.

Replaying a log: ``reset(options={"log_seed": s, "start_s": t0})`` rebuilds
the plant of ``simulate_logs(hours, s)`` and replays its operator for ``t0``
seconds, so the plant is in the log's state at row ``t0``; the operator
itself is ``env.operator`` (act with ``env.operator.act(obs, env.shift_time)``).
See :class:`~pplc.plant.operator.Operator` for comparing controllers.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pplc.plant.core import Plant
from pplc.plant.instruments import CHANNEL_NAMES, channel_table
from pplc.plant.operator import Operator
from pplc.plant.params import PlantParams

SEED_LIMIT = 2**31 - 1


class CSDPlantEnv(gym.Env):
    """Cutter suction dredger, ground-truth environment (see the module docstring).

    Parameters
    ----------
    params : vessel, soil, sensors, environment (and the operator used for replays).
    horizon : steps per episode (1 s each).
    sensor_faults : spikes, stuck sensors and NaN dropouts in the observation.
    reward_fn : ``info -> float``; default production minus alarm penalties.
    production_scale_m3_h, alarm_penalty, blockage_penalty : weights of the default reward.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        params: PlantParams | None = None,
        horizon: int = 500,
        sensor_faults: bool = False,
        reward_fn: Callable[[dict], float] | None = None,
        production_scale_m3_h: float = 1000.0,
        alarm_penalty: float = 1.0,
        blockage_penalty: float = 10.0,
    ):
        super().__init__()
        if isinstance(params, dict):
            params = PlantParams.from_config(params)
        self.params = params or PlantParams()
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.horizon = int(horizon)
        self.sensor_faults = bool(sensor_faults)
        self.reward_fn = reward_fn
        self.production_scale_m3_h = float(production_scale_m3_h)
        self.alarm_penalty = float(alarm_penalty)
        self.blockage_penalty = float(blockage_penalty)
        self.channel_names: list[str] = list(CHANNEL_NAMES)
        self.channel_table = channel_table(self.params)
        n = len(self.channel_names)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
        self.action_space = spaces.Box(
            0.0, float(self.params.vessel.swing.max_speed_m_min), shape=(1,), dtype=np.float32
        )
        self.plant: Plant | None = None
        self.operator: Operator | None = None
        self.plant_seed: int | None = None
        self._start_s = 0
        self._steps = 0

    @property
    def shift_time(self) -> int:
        """Seconds since the start of the (log's) shift: the ``t`` to give :meth:`Operator.act`."""
        return self._start_s + self._steps

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        if "log_seed" in options:
            log_seed = int(options["log_seed"])
            start_s = int(options.get("start_s", 0))
            self.plant = Plant(self.params, log_seed, sensor_faults=True)
            self.operator = Operator(self.params, log_seed)
            obs = self.plant.observation
            for k in range(start_s):
                obs = self.plant.step(self.operator.act(obs, k)[0])
            self.plant.sensor_faults = self.sensor_faults
            self.plant_seed = log_seed
            self._start_s = start_s
        else:
            self.plant_seed = int(self.np_random.integers(SEED_LIMIT))
            self.plant = Plant(self.params, self.plant_seed, sensor_faults=self.sensor_faults)
            self.operator = Operator(self.params, self.plant_seed)
            self._start_s = 0
        self._steps = 0
        return self.plant.observation.astype(np.float32), self._info()

    def step(self, action):
        if self.plant is None:
            raise RuntimeError("call reset() before step()")
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not np.isfinite(a):
            raise ValueError(f"action must be finite, got {action!r}")
        a = min(max(a, float(self.action_space.low[0])), float(self.action_space.high[0]))
        obs = self.plant.step(a).astype(np.float32)
        self._steps += 1
        info = self._info()
        reward = self.reward_fn(info) if self.reward_fn is not None else self._default_reward(info)
        terminated = bool(info["blockage"])
        truncated = (self._steps >= self.horizon) and not terminated
        return obs, float(reward), terminated, truncated, info

    def _info(self) -> dict:
        p = self.plant
        return {
            "production_m3_h": p.production_m3_h,
            "cv_pct": p.cv_pct,
            "alarms": p.alarms(),
            "blockage": p.blocked,
            "setpoint_m_min": p.setpoint_m_min,  # in force: 0 during a forced stop
            "forced_stop": p.forced_stop,
            "swinging": p.swinging,
            "shift_time_s": self.shift_time,
            "plant_seed": self.plant_seed,
        }

    def _default_reward(self, info: dict) -> float:
        n_alarms = sum(info["alarms"].values())
        return (
            info["production_m3_h"] / self.production_scale_m3_h
            - self.alarm_penalty * n_alarms
            - self.blockage_penalty * float(info["blockage"])
        )
