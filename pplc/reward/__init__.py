"""The safety-aware reward, source §4.3.2 (eq. 14-19), in modules of one concept each:

- :mod:`pplc.reward.spec` — :class:`RewardSpec` and the reward of a transition (eq. 14-19);
- :mod:`pplc.reward.build` — the spec's constants from the training rows (goal, thresholds);
- :mod:`pplc.reward.goal` — the holdable goal: the line's memory and the concentration it can hold;
- :mod:`pplc.reward.baseline` — the operator's logged trajectory scored with it;
- :mod:`pplc.reward.figures` — the operator figure;
- :mod:`pplc.reward.stage` — the workflow stage.
"""

from pplc.reward.build import gaussian_thresholds, gaussian_z
from pplc.reward.spec import CONCERN_LABELS, RewardSpec, reward, reward_components

__all__ = ["CONCERN_LABELS", "RewardSpec", "gaussian_thresholds", "gaussian_z", "reward", "reward_components"]
