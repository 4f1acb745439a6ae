"""Agents: TD3 as in Alg. 1 and DDPG, learning the swing speed against the learned dredger (source §4.4).

S seeds learn side by side in one job as stacked tensors, each an independent
learner with its own random streams:

- ``params.py``: :class:`AgentParams` (Table 4 and the TD3 / PER / SD3
  settings), :func:`algorithm_defaults` (the five switches that make TD3
  or DDPG) and the agent stages' ``Params`` (with the learned env's options of
  :mod:`pplc.envs.options`), without torch;
- ``networks.py``: actor and fused twin critics, ``(S, in, out)`` weights, one
  ``baddbmm`` per layer, gradients backpropagated by hand; ``optim.py``: Adam
  on the flat stack;
- ``replay.py``: a FIFO buffer per seed and, for PER (eq. 23), a sum tree per seed;
- ``td3.py``: one update of every seed, readable top to bottom (eq. 20-24);
- ``train.py``: the loop against a Gymnasium vector env (one sub-env per
  seed), curves, progress lines and bit-identical checkpoints.

Entry points: ``train(envs, params, algo, seeds, ...) -> TrainResult`` and, for
one seed's trained actor, ``policy_network(state_dict)`` /
``policy_forward(state_dict, obs)``. The names below are imported lazily, so
declaring the stage does not load torch.
"""

from __future__ import annotations

from pplc.lazy import exports

_WHERE = {
    "ALGOS": "params",
    "AgentParams": "params",
    "algorithm_defaults": "params",
    "resolve": "params",
    "policy_forward": "networks",
    "policy_network": "networks",
    "unstack_actor": "networks",
    "Learner": "td3",
    "softmax_operator": "td3",
    "PrioritizedReplay": "replay",
    "ReplayBuffer": "replay",
    "SumTree": "replay",
    "INFO_MEANS": "train",
    "INFO_SUMS": "train",
    "TrainResult": "train",
    "train": "train",
}
__getattr__ = exports(__name__, _WHERE)
__all__ = sorted(_WHERE)
