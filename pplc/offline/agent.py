"""TD3+BC and IQL from d3rlpy on the logged transitions, and their actors as PPLC policies.

- **TD3+BC** (Fujimoto & Gu, 2021): TD3 whose actor maximises
  ``λ Q(s, π(s)) − (π(s) − a)²`` with ``λ = α / mean|Q|`` (α = 2.5);
  d3rlpy's ``TD3PlusBCConfig()`` defaults (batch 256, lr 3e-4 both, γ 0.99,
  τ 0.005, two critics, target smoothing 0.2 clipped at 0.5, actor every 2nd
  step). The actor is deterministic: an MLP (256, 256, ReLU) and a linear
  head through tanh.
- **IQL** (Kostrikov et al., 2021): expectile regression of V on Q
  (expectile 0.7), Q on ``r + γ V(s')``, and advantage-weighted regression of
  a Gaussian actor (β = 3, weights clipped at 100); d3rlpy's ``IQLConfig()``
  defaults (batch 256, lr 3e-4, γ 0.99, τ 0.005). Its actor's mean is
  ``tanh`` of the same MLP's linear head and its std a state-independent
  parameter; d3rlpy's ``predict`` acts with the mean, and so does the
  exported policy (the std is dropped).

Both train with d3rlpy's own minibatch sampler and ``update`` (the loop of
its ``fitter``, without its file logger and progress bar), on ``cpu:0``,
seeded by ``d3rlpy.seed`` (Python, NumPy and torch) inside
:func:`pplc.seeding.torch_session` (deterministic kernels, ``threads``
threads), so a seed gives the same weights on every run.

:func:`export_actor` turns the actor into the state dict of
``nn.Sequential(Linear, ReLU, ..., Linear, Tanh)`` that
:func:`pplc.agents.networks.policy_network` rebuilds and
:class:`pplc.controller.Controller` runs; :func:`train` checks on a probe of
logged observations that it gives d3rlpy's ``predict`` (to 1e-5).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

#: The baselines: the wildcard ``{algo}`` -> d3rlpy's config class.
CONFIGS = {"td3bc": "TD3PlusBCConfig", "iql": "IQLConfig"}
EXPORT_TOLERANCE = 1e-5


def import_d3rlpy():
    """d3rlpy, with its console logs (structlog, to stdout) below warnings silenced."""
    import logging

    import d3rlpy
    import structlog

    structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))
    return d3rlpy


def make_config(algo: str):
    """d3rlpy's config of ``algo`` with its published defaults."""
    if algo not in CONFIGS:
        raise ValueError(f"unknown offline algorithm {algo!r}; one of {sorted(CONFIGS)}")
    return getattr(import_d3rlpy().algos, CONFIGS[algo])()


def export_actor(learner) -> dict:
    """The actor of a built d3rlpy TD3+BC or IQL as a ``Linear/ReLU/.../Linear`` + tanh state dict.

    d3rlpy's actor is ``VectorEncoder`` (Linear, ReLU per hidden layer) then a
    linear head (``_fc`` of the deterministic policy, ``_mu`` of IQL's
    Gaussian one) and tanh; anything else (batch or layer norm, dropout, another
    activation) cannot be written in this format and raises.
    """
    from torch import nn

    policy = learner.impl.policy
    layers = list(policy._encoder._layers)
    head = getattr(policy, "_fc", None) or getattr(policy, "_mu", None)
    linears = layers[0::2]
    if (
        not isinstance(head, nn.Linear)
        or len(layers) % 2
        or not all(isinstance(m, nn.Linear) for m in linears)
        or not all(isinstance(m, nn.ReLU) for m in layers[1::2])
    ):
        raise ValueError(f"cannot export this actor as ReLU MLP + tanh: {policy}")
    sd = {}
    for k, lin in enumerate([*linears, head]):
        sd[f"{2 * k}.weight"] = lin.weight.detach().clone()
        sd[f"{2 * k}.bias"] = lin.bias.detach().clone()
    return sd


@dataclass
class OfflineRun:
    """One seed's result: the exported actor, its curve, what it cost, and the d3rlpy learner itself."""

    actor: dict
    hidden: list[int]
    curve: pd.DataFrame
    seconds: float
    config: dict
    export_max_abs_diff: float
    learner: object = field(repr=False, default=None)

    @property
    def steps(self) -> int:
        return int(self.curve["step"].iloc[-1]) if len(self.curve) else 0


def train(
    dataset,
    algo: str,
    seed: int,
    steps: int,
    *,
    log_interval: int,
    probe_obs: np.ndarray,
    probe_actions: np.ndarray,
    threads: int = 1,
    log: Callable[[str], None] = print,
) -> OfflineRun:
    """``steps`` gradient steps of ``algo`` on ``dataset`` (a d3rlpy ``MDPDataset``) from ``seed``.

    Every ``log_interval`` steps (and at the end) the curve gets a row: the
    mean of each loss d3rlpy reports over those steps (TD3+BC's actor losses
    only on its delayed steps), the elapsed training seconds and
    ``action_mse_to_logged``, the mean squared distance in [-1, 1] of the
    policy's action from the operators' on ``probe_obs``.
    """
    import json

    import torch

    from pplc.agents.networks import policy_forward
    from pplc.seeding import torch_session

    d3rlpy = import_d3rlpy()
    with torch_session(seed, threads):
        d3rlpy.seed(seed)
        cfg = make_config(algo)
        learner = cfg.create(device="cpu:0")
        learner.build_with_dataset(dataset)
        rows, sums, counts = [], {}, {}
        t0 = time.perf_counter()
        for step in range(1, steps + 1):
            loss = learner.update(dataset.sample_transition_batch(cfg.batch_size))
            for k, v in loss.items():
                sums[k] = sums.get(k, 0.0) + float(v)
                counts[k] = counts.get(k, 0) + 1
            if step % log_interval == 0 or step == steps:
                seconds = time.perf_counter() - t0
                mse = float(np.mean((learner.predict(probe_obs) - probe_actions) ** 2))
                rows.append(
                    {"step": step, "seconds": seconds, **{k: sums[k] / counts[k] for k in sums}}
                    | {"action_mse_to_logged": mse}
                )
                sums, counts = {}, {}
                log(
                    f"offline {algo} seed {seed}: step {step}/{steps}, "
                    + ", ".join(f"{k} {v:.4g}" for k, v in rows[-1].items() if k not in ("step", "seconds"))
                    + f" [{seconds:.0f} s]"
                )
        seconds = time.perf_counter() - t0
        actor = export_actor(learner)
        ours = policy_forward(actor, torch.as_tensor(probe_obs)).numpy()
        theirs = learner.predict(probe_obs)
    diff = float(np.max(np.abs(ours - theirs))) if len(probe_obs) else 0.0
    if not diff <= EXPORT_TOLERANCE:
        raise RuntimeError(f"the exported {algo} actor differs from d3rlpy's predict by {diff:.3g}")
    hidden = [int(actor[f"{2 * k}.weight"].shape[0]) for k in range(len(actor) // 2 - 1)]
    return OfflineRun(
        actor=actor,
        hidden=hidden,
        curve=pd.DataFrame(rows),
        seconds=seconds,
        config=json.loads(cfg.serialize()),
        export_max_abs_diff=diff,
        learner=learner,
    )
