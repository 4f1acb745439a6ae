"""The learned world from the files a rule hands in: the inputs every stage that loads it declares.

The agents train in this world, ``agents-compare`` replays the operator in
it and the evaluation judges every controller in it: each declares
:data:`WORLD_INPUTS` and loads it with :func:`load_world`, from the files it
was given (never a folder it was not given). No torch at import.
"""

from __future__ import annotations

from pplc.stage import CHANNEL_TABLE, Input

#: The files of the learned world (:func:`load_world`), inputs of every stage that loads it.
WORLD_INPUTS = {
    "codes": Input("sdae's codes.parquet (where episodes start)"),
    "sdae": Input("sdae's model.pt (decodes the safety channels)"),
    "dynamics": Input("dynamics/improved/model.pt (the learned transitions)"),
    "reward": Input("reward's spec.json (eq. 14-19)"),
    "channels": CHANNEL_TABLE,
}


def load_world(inputs, bounded: bool | None = None):
    """The learned world from the files the rule handed in (never a folder it was not given);
    ``bounded`` as :class:`~pplc.envs.world.LearnedWorld`'s (:class:`~pplc.envs.options.WorldOptions`)."""
    import pandas as pd

    from pplc.channels import read_channel_table
    from pplc.dynamics.model import DynamicsModel
    from pplc.envs.world import LearnedWorld
    from pplc.reward.spec import RewardSpec
    from pplc.runs import check_facts
    from pplc.sdae.estimator import SDAE

    codes = pd.read_parquet(inputs["codes"])
    check_facts(codes, inputs["codes"])
    return LearnedWorld(
        DynamicsModel.load(inputs["dynamics"]),
        SDAE.load(inputs["sdae"]),
        RewardSpec.load(inputs["reward"]),
        codes,
        read_channel_table(inputs["channels"]).target,
        bounded,
    )
