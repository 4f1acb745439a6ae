"""The deployable learned controller: a trained policy acting on raw monitoring rows.

Training saw the dredger only through ingest's cleaning, the SDAE's codes and
a window of standardised codes; :class:`Controller` bundles that whole chain,
row by row, from the files of a finished run:

raw row → :class:`~pplc.controller.guard.RowGuard` (ingest's online repairs
and the checks) → SDAE encoding of its input channels → the last ``window``
codes (the policy file's window) → standardised by the policy's
``obs_mean``/``obs_std`` (as :meth:`pplc.envs.world.LearnedWorld.observe`) →
the actor (:func:`pplc.agents.networks.policy_forward`'s arithmetic) →
:class:`~pplc.envs.action.ActionMap` with the policy's range and rate limit
from the previous setpoint. A policy trained with a decision interval
(``decision_s`` = d) is asked every d seconds of acting; its action (a target
setpoint) is held in between while the rate limit moves towards it, as in training.

Until ``window`` usable rows are in the history (warm-up), and while a
dropout is bridged, it holds the setpoint; when a channel stays unusable it
slows down and its history restarts (:mod:`pplc.controller.base`).
Seconds missing inside a bridged time gap repeat the last code, as holding
every channel would. A reading the trailing spike test doubts holds the
setpoint; ``hampel_half_window`` seconds later, when ingest's centred window
is known, the guard judges it as ingest did and the code of that second in
the window is replaced (:meth:`RowGuard._hampel`), so the windows the policy
acts on converge to those it was trained on.
"""

from __future__ import annotations

import math

import numpy as np

from pplc.controller.base import GuardedController
from pplc.controller.dense import policy_actor, sdae_encoder
from pplc.controller.files import results_file
from pplc.controller.guard import Check, CleaningParams, RowGuard, Verdict
from pplc.envs.action import ActionMap
from pplc.envs.policy import POLICY_FORMAT, decision_interval
from pplc.io import UserInputError
from pplc.line_memory import COLUMN as LINE_MEMORY


def load_policy(path) -> dict:
    """A ``policy.pt`` of the agent stage (``torch.load(..., weights_only=True)``), its ``path`` added."""
    import torch

    policy = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(policy, dict) or policy.get("format") != POLICY_FORMAT:
        fmt = policy.get("format") if isinstance(policy, dict) else type(policy).__name__
        raise UserInputError(f"not a policy file (format {fmt!r})", file=path)
    return {**policy, "path": str(path)}


class Controller(GuardedController):
    """A trained policy as a controller on raw rows (see the module docstring).

    Build it with :meth:`load` from a results root; ``act(row)`` /
    ``act_array(values, t)`` / ``reset()`` come from
    :class:`~pplc.controller.base.GuardedController`. ``last_action`` is the
    policy's last action in [-1, 1] (NaN when it did not act).

    Parameters
    ----------
    sdae : the fitted :class:`~pplc.sdae.estimator.SDAE` (its ``channels_`` are the inputs).
    policy : the contents of a ``policy.pt`` (:mod:`pplc.agents.stage`).
    guard : a :class:`RowGuard` of the SDAE's channels, in ``sdae.channels_`` order.
    **kwargs : :class:`GuardedController`'s (``channel_names``, ``timestamp``, ...).
    """

    def __init__(self, sdae, policy: dict, guard: RowGuard, **kwargs):
        if list(guard.channels) != list(sdae.channels_):
            raise ValueError("the guard must check the SDAE's input channels, in its order")
        act = policy["action"]
        action_map = ActionMap(
            float(act["low_m_min"]), float(act["high_m_min"]), float(act["rate_limit_m_min_per_s"])
        )
        kwargs.setdefault("action_channel", act.get("channel"))
        super().__init__(guard, action_map, **kwargs)
        self.window, self.code_dim = int(policy["window"]), int(policy["code_dim"])
        self.encoder, self.actor = sdae_encoder(sdae), policy_actor(policy["actor"])
        # the channels the SDAE carries beside its learned code (standardised, unchanged)
        self._explicit = [list(sdae.channels_).index(c) for c in sdae.explicit]
        # the line memory (pplc.line_memory), the state's last element where the policy was trained on it
        columns = list(policy.get("code_columns", []))
        self.line_memory = sdae.line_memory_ if columns[-1:] == [LINE_MEMORY] else None
        if columns[-1:] == [LINE_MEMORY] and self.line_memory is None:
            raise ValueError("the policy observes a line memory, the SDAE defines none")
        self._cv = list(sdae.channels_).index(self.line_memory.channel) if self.line_memory else -1
        self._memory, self._primed = float("nan"), False
        n_codes = self.encoder.n_out + len(self._explicit) + (self.line_memory is not None)
        if n_codes != self.code_dim or self.actor.n_in != self.window * self.code_dim:
            raise ValueError(
                f"the policy acts on windows of {self.window} codes of {self.code_dim} elements, "
                f"the SDAE gives {n_codes} and the actor takes {self.actor.n_in} inputs"
            )
        self._mean, self._scale = np.asarray(sdae.mean_, np.float64), np.asarray(sdae.scale_, np.float64)
        self._obs_mean = np.asarray(policy["obs_mean"], dtype=np.float32).reshape(1, -1)
        self._obs_std = np.asarray(policy["obs_std"], dtype=np.float32).reshape(1, -1)
        self.algo, self.seed = policy.get("algo"), policy.get("seed")
        self.decision_s = decision_interval(policy)
        self._since, self._held = 0, float("nan")  # seconds into the decision interval, its action
        self._history = np.zeros((self.window, self.code_dim), dtype=np.float32)
        self._filled = 0
        self.last_action = float("nan")

    @classmethod
    def load(
        cls,
        results,
        algo: str = "td3",
        seed: int = 0,
        *,
        channel_names=None,
        safe_speed_m_min: float | None = None,
        plausible_margin: float = 0.25,
    ) -> Controller:
        """The controller of ``agents/{algo}/seed{seed}/policy.pt`` under ``results``.

        Reads that file, ``sdae/model.pt``, ``clean/channels.csv`` (the
        action channel), ``clean/report.json`` (ingest's cleaning parameters
        and the timestamp column) and the training rows of
        ``clean/logs.parquet`` (the guard's statistics). A missing file is a
        :class:`~pplc.io.UserInputError` naming it and the stage that writes it.
        """
        return cls.from_files(
            results_file(results, "policy", algo=algo, seed=seed),
            results_file(results, "sdae"),
            results_file(results, "channels"),
            results_file(results, "report"),
            results_file(results, "logs"),
            channel_names=channel_names,
            safe_speed_m_min=safe_speed_m_min,
            plausible_margin=plausible_margin,
        )

    @classmethod
    def from_files(
        cls,
        policy_path,
        sdae_path,
        channels_path,
        report_path,
        logs_path,
        *,
        channel_names=None,
        safe_speed_m_min: float | None = None,
        plausible_margin: float = 0.25,
    ) -> Controller:
        """The controller from the files themselves (a workflow stage hands them in one by one)."""
        return cls.for_policies(
            [load_policy(policy_path)],
            sdae_path,
            channels_path,
            report_path,
            logs_path,
            channel_names=channel_names,
            safe_speed_m_min=safe_speed_m_min,
            plausible_margin=plausible_margin,
        )[0]

    @classmethod
    def for_policies(
        cls,
        policies,
        sdae_path,
        channels_path,
        report_path,
        logs_path,
        *,
        channel_names=None,
        safe_speed_m_min: float | None = None,
        plausible_margin: float = 0.25,
    ) -> list[Controller]:
        """One controller per loaded policy (:func:`load_policy`) of the same learned world.

        The SDAE, the channel table, ingest's report and the guard's
        statistics are read and fitted once; each controller gets its own
        copy of the guard (a guard holds the state of one stream of rows).
        """
        import pandas as pd

        from pplc.channels import read_channel_table
        from pplc.io import read_json
        from pplc.sdae.estimator import SDAE

        sdae = SDAE.load(sdae_path)
        action = read_channel_table(channels_path).action
        timestamp = read_json(report_path).get("roles", {}).get("timestamp", "timestamp")
        channels = list(dict.fromkeys(sdae.channels_))
        frame = pd.read_parquet(logs_path, columns=["split", "run", *channels])
        guard = RowGuard.fit(
            frame, sdae.channels_, CleaningParams.from_report(report_path), plausible_margin=plausible_margin
        )
        out = []
        for policy in policies:
            if action != policy["action"].get("channel", action):
                raise UserInputError(
                    f"the policy acts on '{policy['action']['channel']}', "
                    f"the channel table's action is '{action}'",
                    file=policy.get("path", "policy.pt"),
                )
            out.append(
                cls(
                    sdae,
                    policy,
                    RowGuard.from_dict(guard.to_dict()),
                    channel_names=channel_names,
                    timestamp=timestamp,
                    action_channel=action,
                    safe_speed_m_min=safe_speed_m_min,
                )
            )
        return out

    # ---- the decision ------------------------------------------------------------
    def _restart(self) -> None:
        self._filled = 0
        if not self._primed:  # M1 starts again at the next row, as on a new run of the logs
            self._memory = float("nan")
        self._primed = False
        self.last_action = float("nan")
        self._since, self._held = 0, float("nan")

    def encode(self, values: np.ndarray) -> np.ndarray:
        """The SDAE code (float32) of one repaired row, as ``SDAE.encode`` computes it."""
        x = ((values - self._mean) / self._scale).astype(np.float32)
        code = self.encoder(x)
        return np.concatenate([code, x[..., self._explicit]], axis=-1) if self._explicit else code

    def _state(self, values: np.ndarray) -> np.ndarray:
        """The state of one repaired row: its code, then the line memory advanced by its Cv (M1)."""
        code = self.encode(values)
        if self.line_memory is None:
            return code
        self._memory, self._primed = self._advance(self._memory, values[self._cv]), False
        return np.append(code, np.float32(self._memory))

    def _advance(self, memory: float, cv: float) -> float:
        return float(self.line_memory.step(memory, float(cv))) if math.isfinite(cv) else memory

    def prime(self, rows) -> None:
        """Take in raw rows (``channel_names`` order) from before the warm-up: the line memory only.

        A memory of time constant tau needs about 3 tau seconds of rows
        (:attr:`~pplc.line_memory.LineMemory.history_s`); the window of codes, 7.
        """
        if self.line_memory is None or self._absent[self._cv]:
            return
        for row in rows:
            values = np.asarray(row, dtype=np.float64).reshape(-1)
            self._memory = self._advance(self._memory, values[self._idx[self._cv]])
        self._primed = True  # the stream's first row (a guard restart) keeps it

    def observation(self) -> np.ndarray:
        """The policy's input: the window of codes standardised as in training (``LearnedWorld.observe``)."""
        return ((self._history - self._obs_mean) / self._obs_std).reshape(-1)

    def _push(self, code: np.ndarray, times: int = 1) -> None:
        h = self._history
        for _ in range(min(times, self.window)):
            h[:-1] = h[1:]
            h[-1] = code
        self._filled = min(self._filled + times, self.window)

    def _update(self, check: Check) -> None:
        if check.gap_s > 1 and self._filled:
            self._push(self._history[-1].copy(), check.gap_s - 1)
        self._push(self._state(check.values))
        lag = self.guard.cleaning.hampel_half_window
        if check.fix is not None and lag < self.window and self._filled > lag:
            fixed = self.encode(check.fix)  # as ingest would have cleaned it (its memory stays)
            self._history[self.window - 1 - lag, : len(fixed)] = fixed

    def _decide(self, check: Check) -> tuple[float, str]:
        self.last_action = float("nan")
        if self._filled < self.window:
            return self.actuator.hold(), f"warm-up {self._filled}/{self.window}"
        if check.verdict is Verdict.HOLD:
            return self.actuator.hold(), check.reason
        if self._since == 0 or not np.isfinite(self._held):  # a decision (again, after a non-finite one)
            self._held, self._since = float(self.actor(self.observation())[0]), 0
        a = self._held
        self._since = (self._since + 1) % self.decision_s
        if not np.isfinite(a):
            return self.actuator.slow(), "slow: non-finite policy output"
        self.last_action = a
        return self.actuator.act(a), "ok"
