"""Stage ``screen-mic``: the MIC (eq. 3-4) of one group of the screen's candidate channels.

MIC is the screen's cost, and each channel's value depends on that channel and
the target alone. So the candidates are cut into ``screen.groups`` contiguous
groups (:func:`pplc.screen.group`), one job each writes ``screen/mic/<g>.csv``
(:data:`pplc.screen.PART_COLUMNS`), and the ``screen`` stage merges them. On a
cluster the groups run on separate nodes; on one machine they share its cores
as the single job did. The values are those :func:`pplc.screen.mic_scores`
gives for the whole set, through the same per-channel cache.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pplc.io import UserInputError, write_csv
from pplc.params import param
from pplc.screen import MicParams, group, mic_part, training_rows
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, Input, Stage, StageResult


@dataclass(frozen=True)
class Params(MicParams):
    """The MIC of one group of candidate channels (source §3.1.1, eq. 3-4)."""

    group: int = param(
        0, "This job's group of candidates, from 0 (the rule's wildcard).", minimum=0, config=None
    )


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Write ``<group>.csv``: channel, MIC and the settings, for the candidates of ``params.group``."""
    p, outdir = params, Path(outdir)
    if p.group >= p.groups:
        raise UserInputError(f"group {p.group} of {p.groups}: groups count from 0")
    _, _, names, X, y = training_rows(inputs)
    cols = group(len(names), p.groups, p.group)
    mine = [names[j] for j in cols]
    log(f"screen-mic: group {p.group} of {p.groups}: {len(mine)} of {len(names)} candidate channels")
    m = p.scores(X[:, cols], y, mine, threads=threads, cache_dir=inputs.get("cache"), log=log)
    path = outdir / f"{p.group}.csv"
    write_csv(path, mic_part(mine, m, p))
    return StageResult(metrics={"n_channels": len(mine)}, artifacts=[path])


STAGE = Stage(
    name="screen-mic",
    help="MIC of one group of the screen's candidate channels (source §3.1.1, eq. 3-4)",
    inputs={
        "logs": CLEAN_LOGS,
        "channels": CHANNEL_TABLE,
        "cache": Input("folder of cached MIC values (resume)", scratch=True),
    },
    params=Params,
    run=run,
    threads=True,
    config_section="screen",
)
