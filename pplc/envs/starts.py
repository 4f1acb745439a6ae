"""Fixed starts in the learned world, and the operator's logged actions from them.

To compare controllers in the learned world, all act from the *same*
starting windows with the *same* transition-noise seeds: the agents score
their policies against the operator from fixed training windows
(:mod:`pplc.agents.fixed_starts`), the evaluation every controller from
held-out ones (:mod:`pplc.evaluate.rollouts`).

Starts are evenly spaced rows of a split that end a window inside one run
with the operator dredging and whose run lasts the whole horizon, so the
operator has a logged action for every step; the operator's logged
setpoints ``a_t, a_{t+1}, ...`` from the start row on are replayed through
the same :class:`~pplc.envs.action.ActionMap` (range and rate limit) every
controller faces.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pplc.runs import window_ends


def fixed_starts(world, horizon: int, n: int, split: str = "train") -> np.ndarray:
    """Up to ``n`` evenly spaced rows of ``split`` ending a window while dredging, ``horizon`` rows left."""
    ends = window_ends(world.frame, world.window, horizon)[split]
    ends = ends[world.setpoints[ends] > 0]
    if len(ends) == 0:
        raise ValueError(f"no {split} window with {horizon} rows after it in one run while dredging")
    if len(ends) > n:
        ends = ends[np.unique(np.linspace(0, len(ends) - 1, n).round().astype(int))]
    return ends


def operator_actions(world, action_map, starts: np.ndarray) -> Callable[[int, np.ndarray], np.ndarray]:
    """The operator's logged setpoint at row ``start + k``, as the action whose target it is."""
    setpoints = world.setpoints

    def act(k, obs):
        return action_map.to_action(setpoints[starts + k]).reshape(-1, 1).astype(np.float32)

    return act
