"""The learned dredger as Gymnasium environments (source §4.4, §5.3): what the agents train against.

Built only from files under a results root (the SDAE, its codes, the improved
CNN ensemble, the reward spec, the channel table); the plant is never seen.

- :class:`LearnedWorld` (``world.py``): what every env of a batch shares,
  loaded once, ``LearnedWorld.from_results(results_root)``.
- :class:`LearnedDredgerEnv` (``learned.py``): one episode at a time;
  registered as ``gymnasium.make("pplc/LearnedCSD-v0", results=...)`` once
  this package is imported (or ``gymnasium.make("pplc.envs:pplc/LearnedCSD-v0", ...)``);
  ``make_learned_env(results_root, **options)``.
- :class:`LearnedDredgerVectorEnv` (``vector.py``): N episodes, one ensemble
  forward per step, Gymnasium's SAME_STEP autoreset;
  ``gymnasium.make_vec("pplc/LearnedCSD-v0", num_envs=N, results=...)``.
- :class:`ActionMap` (``action.py``): action ``[-1, 1]`` ↔ rate-limited swing-speed
  setpoint (m/min), shared with the plant evaluation and the controller.
- :class:`WorldOptions` and :class:`TrainingOptions` (``options.py``): the env's
  options, declared once (what defines the world; what shapes only the training reward).
- :func:`load_world` and :data:`WORLD_INPUTS` (``inputs.py``): the world from the files a
  rule hands in; :func:`fixed_starts` and :func:`operator_actions` (``starts.py``): the
  starts every controller is compared from, and the operator's logged actions from them.
- :data:`POLICY_FORMAT` (``policy.py``): the format of the ``policy.pt`` files trained here.

Entry points are strings and the names below load lazily: importing this
package registers the environment without loading torch.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from pplc.lazy import exports

ENV_ID = "pplc/LearnedCSD-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="pplc.envs.learned:LearnedDredgerEnv",
        vector_entry_point="pplc.envs.vector:LearnedDredgerVectorEnv",
    )

_WHERE = {
    "ActionMap": "action",
    "dredging_rate_limit": "action",
    "EpisodeOptions": "episodes",
    "WORLD_INPUTS": "inputs",
    "load_world": "inputs",
    "LearnedDredgerEnv": "learned",
    "make_learned_env": "learned",
    "TrainingOptions": "options",
    "WorldOptions": "options",
    "POLICY_FORMAT": "policy",
    "POLICY_FORMAT_VERSION": "policy",
    "fixed_starts": "starts",
    "operator_actions": "starts",
    "LearnedDredgerVectorEnv": "vector",
    "LearnedWorld": "world",
    "SafetyDecoder": "world",
}

__getattr__ = exports("pplc.envs", _WHERE)

__all__ = sorted([*_WHERE, "ENV_ID"])
