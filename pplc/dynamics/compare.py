"""The ``dynamics-compare`` stage: Fig. 11 of every trained architecture side by side."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from pplc.io import save_figure
from pplc.stage import Input, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """Fig. 11 of both architectures side by side (no parameters)."""


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Draw ``outdir/fig11.png`` from the ``curve.csv`` of each arch (its folder's name is the arch)."""
    from pplc.dynamics.figures import plot_fig11_compare

    curves = {Path(path).parent.name: pd.read_csv(path) for path in inputs["curves"]}
    fig_path = Path(outdir) / "fig11.png"
    save_figure(fig_path, plot_fig11_compare(curves))
    return StageResult(artifacts=[fig_path])


STAGE = Stage(
    name="dynamics-compare",
    help="Fig. 11 of both architectures side by side",
    inputs={"curves": Input("curve.csv of each arch (its folder's name is the arch)", many=True)},
    params=Params,
    run=run,
)
