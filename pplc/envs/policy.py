"""The policy file format (``policy.pt``): what a trainer writes and a controller reads. No torch here.

A trainer of a policy in the learned env (the ``agent`` stage, TD3 and DDPG;
the ``offline-agent`` stage, TD3+BC and IQL) saves with ``torch.save`` a dict
of ``format`` (:data:`POLICY_FORMAT`), ``version`` (:data:`POLICY_FORMAT_VERSION`),
``algo``, ``seed``, ``actor`` (the state dict of
:func:`pplc.agents.networks.policy_network`), ``hidden``, ``window``,
``code_dim``, ``code_columns``, ``obs_mean`` and ``obs_std`` (the observation's
standardisation) and ``action`` (``channel``, ``low_m_min``, ``high_m_min``,
``rate_limit_m_min_per_s``: the env's :class:`~pplc.envs.action.ActionMap`) and
``decision_s`` (the seconds each action is held; absent: 1).
:func:`pplc.controller.policy.load_policy` reads it back.
"""

POLICY_FORMAT = "pplc.policy"
POLICY_FORMAT_VERSION = 1


def decision_interval(policy: dict) -> int:
    """The seconds a policy holds each action (its ``decision_s``; 1 for a policy file without one)."""
    return int(policy.get("decision_s", 1))


def held(act, decision_s: int):
    """``act(k, *args)`` asked only at ``k = 0, d, 2d, ...``; its last answer is repeated in between.

    How a policy trained with a decision interval of ``d`` seconds acts at
    1 Hz: the action (a target setpoint) stays for ``d`` seconds while the
    rate limit moves the setpoint towards it, as in training.
    """
    d = int(decision_s)
    if d == 1:
        return act
    last = {}

    def act_held(k, *args):
        if k % d == 0 or "a" not in last:
            last["a"] = act(k, *args)
        return last["a"]

    return act_held
