"""``DynamicsModel``: the trained ensemble as the learned environment and the agents use it."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from pplc.dynamics.network import CNNDynamics, make_net
from pplc.io import atomic_path

FORMAT = "pplc.dynamics"
FORMAT_VERSION = 1


class DynamicsModel:
    """An ensemble of K CNN state-transition models with their normalisation.

    ``predict(history, action)`` takes raw codes ``(B, window, code_dim)`` (rows
    t-window+1 … t, oldest first) and the swing-speed setpoint at t in m/min
    ``(B,)`` and returns the ensemble mean and standard deviation (over the
    members, ddof 1; zeros for K = 1) of the codes at t+1, each ``(B, code_dim)``.
    Each member predicts the normalised change, ``ŝ_{t+1} = s_t + Δ̂ σ_Δ + μ_Δ``.

    Attributes: ``window``, ``code_dim``, ``action`` (column name),
    ``action_low`` / ``action_high`` (the training data's range; the model was
    trained on nothing outside it and does not clip), ``arch``, ``ensemble_size``.
    Not thread-safe to share across torch thread settings; inference runs under
    ``torch.inference_mode`` with whatever threads the caller has set.
    """

    def __init__(self, nets: Sequence[CNNDynamics], stats: dict, meta: dict):
        if not nets:
            raise ValueError("a DynamicsModel needs at least one network")
        self.nets = [net.eval() for net in nets]
        self.stats = {k: np.asarray(v, dtype=np.float64) for k, v in stats.items()}
        self.meta = json.loads(json.dumps(meta))
        self.arch = self.meta["arch"]
        self.window = int(self.meta["window"])
        self.code_dim = int(self.meta["code_dim"])
        self.action = self.meta.get("action")
        self.code_columns = list(self.meta.get("code_columns", [f"code_{i}" for i in range(self.code_dim)]))
        self.action_low = float(self.meta["action_low"])
        self.action_high = float(self.meta["action_high"])
        self.residual_std = np.asarray(
            self.meta.get("residual_std", np.zeros(self.code_dim)), dtype=np.float64
        )
        self._t = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in self.stats.items()}

    @property
    def ensemble_size(self) -> int:
        return len(self.nets)

    def __repr__(self) -> str:
        return (
            f"DynamicsModel(arch={self.arch!r}, K={self.ensemble_size}, window={self.window}, "
            f"code_dim={self.code_dim}, action in [{self.action_low:g}, {self.action_high:g}])"
        )

    # ---- inference -------------------------------------------------------------
    def members_torch(self, history: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(K, B, D) next codes from float32 tensors (history (B, W, D), action (B,)); no checks."""
        t = self._t
        x = (history - t["code_mean"]) / t["code_std"]
        a = (action - t["action_mean"]) / t["action_std"]
        last = history[:, -1, :]
        return torch.stack([last + net(x, a) * t["delta_std"] + t["delta_mean"] for net in self.nets])

    def _check(self, history, action):
        h = np.asarray(history, dtype=np.float32)
        single = h.ndim == 2
        if single:
            h = h[None]
        if h.ndim != 3 or h.shape[1:] != (self.window, self.code_dim):
            raise ValueError(
                f"history must be (B, {self.window}, {self.code_dim}) codes, got shape {np.shape(history)}"
            )
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if a.size == 1 and h.shape[0] > 1:
            a = np.full(h.shape[0], a[0], dtype=np.float32)
        if a.shape[0] != h.shape[0]:
            raise ValueError(f"{h.shape[0]} histories but {a.shape[0]} actions")
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(a))):
            raise ValueError("history or action holds NaN or infinite values")
        return torch.from_numpy(h), torch.from_numpy(a), single

    def predict_members(self, history, action) -> np.ndarray:
        """Every member's prediction of the codes at t+1: (K, B, code_dim)."""
        h, a, single = self._check(history, action)
        with torch.inference_mode():
            out = self.members_torch(h, a).double().numpy()
        return out[:, 0] if single else out

    def predict(self, history, action, with_residual: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Ensemble mean and std of the codes at t+1, each (B, code_dim); (code_dim,) for one history.

        ``std`` is the members' spread (epistemic: where the members disagree).
        ``with_residual=True`` adds, in quadrature, ``residual_std``: the RMS error
        of the ensemble mean on training windows per code (what the model cannot
        predict at all, mostly measurement noise), for a stochastic environment.
        """
        h, a, single = self._check(history, action)
        with torch.inference_mode():
            m = self.members_torch(h, a)
            mean = m.mean(0)
            std = m.std(0) if m.shape[0] > 1 else torch.zeros_like(mean)
        mean, std = mean.double().numpy(), std.double().numpy()
        if with_residual:
            std = np.sqrt(std**2 + self.residual_std**2)
        return (mean[0], std[0]) if single else (mean, std)

    def rollout(self, history, actions) -> tuple[np.ndarray, np.ndarray]:
        """Open loop: the ensemble mean fed back for ``H`` steps.

        ``history`` (B, window, code_dim), ``actions`` (B, H) in m/min (the actions
        at t, t+1, …) → predicted codes at t+1 … t+H and the members' spread at
        each step (given the fed-back history), each (B, H, code_dim).
        """
        n = 1 if np.ndim(history) == 2 else len(history)
        h, _, _ = self._check(history, np.zeros(n))
        acts = torch.as_tensor(np.asarray(actions, dtype=np.float32).reshape(n, -1))
        means, stds = [], []
        with torch.inference_mode():
            for k in range(acts.shape[1]):
                m = self.members_torch(h, acts[:, k])
                mean = m.mean(0)
                means.append(mean)
                stds.append(m.std(0) if m.shape[0] > 1 else torch.zeros_like(mean))
                h = torch.cat([h[:, 1:], mean[:, None, :]], dim=1)
        return torch.stack(means, 1).double().numpy(), torch.stack(stds, 1).double().numpy()

    # ---- persistence -----------------------------------------------------------
    def to_dict(self) -> dict:
        """Tensors and plain containers only (``torch.load(..., weights_only=True)`` reads it)."""
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "meta": json.loads(json.dumps(self.meta)),
            "stats": {k: torch.from_numpy(v.copy()) for k, v in self.stats.items()},
            "members": [{k: v.detach().clone() for k, v in net.state_dict().items()} for net in self.nets],
        }

    def save(self, path) -> Path:
        """Write ``to_dict()`` atomically (temporary file + rename)."""
        path = Path(path)
        with atomic_path(path) as tmp:
            torch.save(self.to_dict(), tmp)
        return path

    @classmethod
    def from_dict(cls, d: dict) -> DynamicsModel:
        if d.get("format") != FORMAT:
            raise ValueError(f"not a dynamics model file (format {d.get('format')!r})")
        meta = d["meta"]
        nets = []
        for sd in d["members"]:
            net = make_net(meta["arch"], meta["window"], meta["code_dim"], meta["hparams"])
            net.load_state_dict(sd)
            nets.append(net)
        return cls(nets, {k: v.numpy() for k, v in d["stats"].items()}, meta)

    @classmethod
    def load(cls, path) -> DynamicsModel:
        return cls.from_dict(torch.load(path, map_location="cpu", weights_only=True))
