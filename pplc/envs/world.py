"""What every learned-dredger environment of a batch shares, loaded once from a results root.

The learned world of source §4.4: the SDAE codes of the logs (where episodes
start), the CNN ensemble that moves them (§3.2, §4.2), the SDAE decoder that
turns them back into physical channels (§3.1.2, eq. 7) and the reward spec
that judges those (§4.3.2, eq. 14-19). It reads only files under
``results/``; it never sees the plant.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from pplc.channels import read_channel_table
from pplc.dynamics.data import stack_windows
from pplc.dynamics.model import DynamicsModel
from pplc.envs.action import ActionMap, dredging_rate_limit
from pplc.line_memory import COLUMN as LINE_MEMORY
from pplc.reward.spec import RewardSpec
from pplc.runs import check_facts, window_ends
from pplc.sdae.estimator import SDAE

#: The files a learned world reads, relative to the results root, and the stage that writes each.
FILES = {
    "codes": ("sdae/codes.parquet", "sdae"),
    "sdae": ("sdae/model.pt", "sdae"),
    "reward": ("reward/spec.json", "reward"),
    "channels": ("clean/channels.csv", "ingest"),
}


def results_file(root, key: str, arch: str = "improved") -> Path:
    """The path of one input under ``root``; a missing file names the stage that writes it."""
    rel, stage = FILES[key] if key != "dynamics" else (f"dynamics/{arch}/model.pt", f"dynamics {arch}")
    path = Path(root) / rel
    if not path.is_file():
        raise FileNotFoundError(f"{path}: not found; the learned env needs the '{stage}' stage's output")
    return path


class SafetyDecoder:
    """The SDAE decoder (eq. 7) cut down to the output rows of the named channels, in physical units.

    The decoder's last layer is linear, so the rows of the channels the
    reward needs (the five safety channels and the target) are exactly what
    decoding every channel and picking these would give, at a fraction of
    the work. A channel the SDAE carries explicitly beside its code is read
    from its element of the code, not decoded (when all are, no network runs).
    ``decoder(codes (N, n_codes) float32 tensor) → (N, len(channels))``
    float64, as ``SDAE.decode`` computes it (float32 network, float64 scaling).
    """

    def __init__(self, sdae: SDAE, channels):
        missing = [c for c in channels if c not in sdae.channels_]
        if missing:
            raise ValueError(f"the SDAE does not reconstruct {missing}; its channels: {sdae.channels_}")
        self.channels = list(channels)
        self.code_dim = int(sdae.code_dim)
        explicit = list(sdae.explicit)
        # (output column, code element) of the channels read from the code; the rest are decoded
        self.read = [(j, self.code_dim + explicit.index(c)) for j, c in enumerate(channels) if c in explicit]
        self.decoded = [j for j, c in enumerate(channels) if c not in explicit]
        idx = [sdae.channels_.index(c) for c in channels]
        rows = [idx[j] for j in self.decoded]
        with torch.no_grad():
            layers = list(sdae.model_.decoder)
            self.hidden = [(lin.bias.clone(), lin.weight.t().contiguous()) for lin in layers[:-1]]
            self.out_bias = layers[-1].bias[rows].clone()
            self.out_weight = layers[-1].weight[rows].t().contiguous()
        self.scale = np.asarray(sdae.scale_, dtype=np.float64)[idx]
        self.mean = np.asarray(sdae.mean_, dtype=np.float64)[idx]

    def __call__(self, codes: torch.Tensor) -> np.ndarray:
        if not self.read:  # the source's code: everything decoded (the agents' hot path)
            return self._decode(codes) * self.scale + self.mean
        z = np.empty((codes.shape[0], len(self.channels)))
        if self.decoded:
            z[:, self.decoded] = self._decode(codes)
        for j, k in self.read:
            z[:, j] = codes[:, k].double().numpy()
        return z * self.scale + self.mean

    def _decode(self, codes: torch.Tensor) -> np.ndarray:
        h = codes[:, : self.code_dim]  # the learned code (a state's explicit channels and memory follow)
        for bias, weight in self.hidden:  # tanh hidden layers, the linear output layer last
            h = torch.addmm(bias, h, weight).tanh_()
        return torch.addmm(self.out_bias, h, self.out_weight).double().numpy()


class LearnedWorld:
    """The loaded learned world: ensemble, decoder, reward spec and the codes episodes start from.

    ``starts`` are the rows ``t`` of the codes' training split that end a
    window of ``model.window`` rows inside one run (:func:`pplc.runs.window_ends`)
    with the operator dredging at ``t`` (setpoint > 0). One world serves any
    number of environments (:class:`~pplc.envs.learned.LearnedDredgerEnv`,
    :class:`~pplc.envs.vector.LearnedDredgerVectorEnv`); it holds no episode state.
    """

    def __init__(
        self,
        model: DynamicsModel,
        sdae: SDAE,
        spec: RewardSpec,
        codes: pd.DataFrame,
        target: str,
        bounded: bool | None = None,
    ):
        check_facts(codes, "codes frame")
        missing = [c for c in (*model.code_columns, model.action) if c not in codes.columns]
        if missing:
            raise ValueError(f"the codes frame lacks the dynamics model's columns {missing}")
        self.model, self.spec, self.target = model, spec, str(target)
        self.frame = codes.reset_index(drop=True)
        self.codes = self.frame[model.code_columns].to_numpy(dtype=np.float32)
        self.setpoints = self.frame[model.action].to_numpy(dtype=np.float64)
        ends = window_ends(self.frame, model.window, 0)["train"]
        self.starts = ends[self.setpoints[ends] > 0]
        if len(self.starts) == 0:
            raise ValueError(f"no training window of {model.window} rows in one run ends while dredging")
        # the reward's five channels, then the target: one decode per step gives both
        self.decoder = SafetyDecoder(sdae, [*spec.channels, self.target])
        # ``bounded``: the env keeps every element of the state within its range in the training
        # codes (a world cannot show what its logs never did). The CNN's extrapolation from a state
        # beyond that range feeds on itself; the decoder's tanh layers keep decoded channels in range,
        # but not the state. Channels carried beside the code (``sdae.carry_focus``) have no decoder
        # at all, and a wider code (12 elements) drifts too: ``None`` bounds the state when channels are
        # carried, and leaves it free otherwise, as in the source.
        self.explicit = list(sdae.explicit)
        self.bounded = bool(self.explicit) if bounded is None else bool(bounded)
        low = np.full(model.code_dim, -np.inf, dtype=np.float32)
        high = np.full(model.code_dim, np.inf, dtype=np.float32)
        if self.bounded:
            train = self.codes[self.frame["split"].to_numpy() == "train"]
            low, high = train.min(0), train.max(0)
        self.state_low, self.state_high = torch.from_numpy(low), torch.from_numpy(high)
        self.code_mean = torch.as_tensor(model.stats["code_mean"], dtype=torch.float32)
        self.code_std = torch.as_tensor(model.stats["code_std"], dtype=torch.float32)
        self.residual_std = np.asarray(model.residual_std, dtype=np.float64)
        # the state's last element is the line memory (pplc.line_memory) where the model was trained on it
        self.line_memory = sdae.line_memory_ if model.code_columns[-1] == LINE_MEMORY else None
        if model.code_columns[-1] == LINE_MEMORY and self.line_memory is None:
            raise ValueError("the dynamics model's state has a line memory, the SDAE defines none")

    @classmethod
    def from_results(cls, results, arch: str = "improved", bounded: bool | None = None) -> LearnedWorld:
        """Load ``sdae/codes.parquet``, ``sdae/model.pt``, ``dynamics/<arch>/model.pt``,
        ``reward/spec.json`` and ``clean/channels.csv`` (for the target channel) under ``results``."""
        model = DynamicsModel.load(results_file(results, "dynamics", arch))
        sdae = SDAE.load(results_file(results, "sdae"))
        spec = RewardSpec.load(results_file(results, "reward"))
        target = read_channel_table(results_file(results, "channels")).target
        codes = pd.read_parquet(results_file(results, "codes"))
        check_facts(codes, results_file(results, "codes"))
        return cls(model, sdae, spec, codes, target, bounded)

    @property
    def window(self) -> int:
        return self.model.window

    @property
    def code_dim(self) -> int:
        return self.model.code_dim

    def action_map(self, rate_limit_m_min_per_s: float | None = None, rate_limit_percentile: float = 99.0):
        """The :class:`ActionMap` onto the dynamics model's training range of the setpoint.

        The rate limit is ``rate_limit_m_min_per_s`` if given, else the
        ``rate_limit_percentile`` of the operator's changes while dredging
        (:func:`dredging_rate_limit`); where the logs give none (no change at
        all), the setpoint is left free (the limit is the whole range per second).
        """
        low, high = self.model.action_low, self.model.action_high
        rate = rate_limit_m_min_per_s
        if rate is None:
            rate = dredging_rate_limit(self.frame, self.model.action, rate_limit_percentile)
            if not (math.isfinite(rate) and rate > 0):
                warnings.warn(
                    "the training logs show no setpoint change while dredging: no rate limit",
                    stacklevel=2,
                )
                rate = high - low
        return ActionMap(low, high, float(rate))

    def observe(self, history: torch.Tensor) -> np.ndarray:
        """Observations (N, window·code_dim) float32: raw code windows standardised as the model's input."""
        with torch.inference_mode():
            return ((history - self.code_mean) / self.code_std).reshape(history.shape[0], -1).numpy()

    def windows(self, rows) -> torch.Tensor:
        """Raw code windows (N, window, code_dim) float32 ending at ``rows``."""
        return torch.from_numpy(stack_windows(self.codes, np.asarray(rows), self.window))
