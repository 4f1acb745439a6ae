"""Offline RL baselines: the logs as a Minari dataset, TD3+BC and IQL (d3rlpy) trained on it.

PPLC learns a dynamics model and trains TD3 inside it (source §4.4). The
standard offline-RL answer learns a policy straight from the logged
transitions instead; these modules build that comparison from the same MDP:

- :mod:`pplc.offline.data`: the transitions of the logs in the learned env's
  observation, action and reward (eq. 14-19 on the logged safety channels),
  written as a Minari dataset and as the flat arrays d3rlpy's ``MDPDataset`` takes;
- :mod:`pplc.offline.dataset`: the ``offline-dataset`` stage that writes them;
- :mod:`pplc.offline.agent`: TD3+BC and IQL with d3rlpy's defaults, and the
  export of their actors to the ``policy.pt`` format of :mod:`pplc.envs.policy`;
- :mod:`pplc.offline.stage`: the ``offline-agent`` stage ``{algo}``.

d3rlpy and minari are installed without their dependencies
(``environment-nodeps.txt``, ``docs/offline.md``) and imported only inside
functions, so importing this package stays cheap.
"""
