"""The source's own numbers, only as far as this repository states them.

The study's tables are not in the repository; what it does state is kept here,
each with where it is stated, so the report never shows a source value that
nobody can check. A table whose source column is unknown has no source column.
"""

from __future__ import annotations

import dataclasses

#: Source Table 1, the SDAE's held-out R² (README, "Results of the default run":
#: "The study's 0.99 is not reached"). Its MAE, RMSE and EVS are not stated.
SDAE_R2 = 0.99


def table4() -> dict[str, object]:
    """The agent hyper-parameters the code declares as the source's Table 4 values.

    Read from :class:`pplc.agents.params.AgentParams`: a field whose doc cites
    "(Table 4)" has the source's value as its default; the others (replay
    size, noise, PER and softmax constants) are PPLC's choices and get none.
    """
    from pplc.agents.params import AgentParams

    values = {}
    for f in dataclasses.fields(AgentParams):
        if "(Table 4)" in f.metadata.get("doc", ""):
            default = f.default
            values[f.name] = list(default) if isinstance(default, tuple) else default
    return values
