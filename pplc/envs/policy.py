"""The policy file format (``policy.pt``): what a trainer writes and a controller reads. No torch here.

A trainer of a policy in the learned env (the ``agent`` stage, TD3 and DDPG;
the ``offline-agent`` stage, TD3+BC and IQL) saves with ``torch.save`` a dict
of ``format`` (:data:`POLICY_FORMAT`), ``version`` (:data:`POLICY_FORMAT_VERSION`),
``algo``, ``seed``, ``actor`` (the state dict of
:func:`pplc.agents.networks.policy_network`), ``hidden``, ``window``,
``code_dim``, ``code_columns``, ``obs_mean`` and ``obs_std`` (the observation's
standardisation) and ``action`` (``channel``, ``low_m_min``, ``high_m_min``,
``rate_limit_m_min_per_s``: the env's :class:`~pplc.envs.action.ActionMap`).
:func:`pplc.controller.policy.load_policy` reads it back.
"""

POLICY_FORMAT = "pplc.policy"
POLICY_FORMAT_VERSION = 1
