"""The ``report`` stage: ``report/report.md``, the source's tables beside PPLC's, with CSVs beside it.

The last step of the workflow. It reads what the stages wrote (no model is
loaded, no number recomputed beyond means over seeds and a sum of wall
times), so the report can never disagree with the files it cites. Figures are
linked, not copied: ``report.md`` sits in ``results/report/`` and points at
``../screen/fig10.png`` and so on, which is what a reader of the results root
(or GitHub's Markdown view of it) expects.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from pplc.io import write_csv, write_text
from pplc.report import evaluation, source, tables
from pplc.report.markdown import fmt, table
from pplc.stage import Input, Stage, StageResult

#: Known figures: ``<folder>/<file>`` -> (section, title). A figure not listed goes under "Other figures".
FIGURES = {
    "eval/fig13_learned.png": ("headline", "Fig. 13, in the learned dredger"),
    "eval/fig13_plant.png": ("headline", "Fig. 13, in the plant (ground truth)"),
    "eval/production_violations.png": ("headline", "Production against violation seconds"),
    "eval/hour_plant.png": (
        "headline",
        "One start over the hour on the plant: operator, TD3 and TD3 with the guard",
    ),
    "eval/validity.png": ("validity", "The learned dredger's response against the plant's"),
    "screen/fig10.png": ("screen", "Fig. 10, Pearson and MIC of every channel"),
    "sdae/reconstruction.png": ("sdae", "Held-out reconstruction, SDAE against PCA"),
    "som/planes.png": ("som", "SOM component planes"),
    "dynamics/fig11.png": ("dynamics", "Fig. 11, improved against conventional CNN"),
    "agents/fig12.png": ("agents", "Fig. 12, TD3 against DDPG"),
    "reward/operator_reward.png": ("reward", "The operator under the safety-aware reward"),
    "raw/fig9.png": ("data", "Fig. 9, swing speed and concentration of the logs"),
}
#: The report's CSVs, each one table of ``report.md`` with full precision (the rule declares them).
CSVS = (
    "headline",
    "validity",
    "channels",
    "sdae",
    "dynamics",
    "limits",
    "focus_r2",
    "som",
    "hyperparameters",
    "agents",
    "wall_time",
)


@dataclass(frozen=True)
class Params:
    """The report reads the run's files (no parameters)."""


def _key(path) -> str:
    p = Path(path)
    return f"{p.parent.name}/{p.name}"


def _figures(paths, outdir: Path, section: str) -> str:
    lines = []
    for path in paths:
        known = FIGURES.get(_key(path))
        if (known[0] if known else "other") == section:
            title = known[1] if known else Path(path).name
            lines.append(f"![{title}]({Path(os.path.relpath(path, outdir)).as_posix()})\n\n*{title}.*\n")
    return "\n".join(lines)


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Write ``report.md`` and one CSV per table to ``outdir`` from the inputs' files."""
    outdir = Path(outdir)
    figures = [Path(p) for p in inputs.get("figures") or []]
    data = {}
    md = ["# PPLC report\n"]
    md.append(
        "Every number below is read from this run's files (the stage that wrote it is named in each "
        "section); a table's full-precision values are in the CSV beside this file. A source column "
        "appears only where the repository states the source's value.\n"
    )

    pooled = evaluation.read_summary(inputs["summary"])
    data["headline"] = evaluation.headline_csv(pooled)
    md.append("## Headline: the controllers in the learned dredger and in the plant\n")
    md.append(
        "From `eval/summary.csv`: mean over starts and seeds with its 95 % interval `[lo, hi]` (for a "
        "learned controller a bootstrap over seeds, then starts within each seed) and, on the plant, "
        "the mean of its worst seed (the most violations, the least production); production in m³/h, "
        "violation seconds beyond any safety threshold, slurry concentration in %.\n"
    )
    for env, horizon, rows in evaluation.groups(pooled):
        md.append(f"### {env}, {horizon} s\n")
        md.append(table(evaluation.wide(rows, evaluation.HEADLINE, worst=env == "plant")))
    md.append(_figures(figures, outdir, "headline"))
    md.append("### Evaluation summary, every metric\n")
    for env, horizon, rows in evaluation.groups(pooled):
        md.append(f"#### {env}, {horizon} s\n")
        md.append(table(evaluation.long_by_metric(rows, worst=env == "plant")))

    md.append("## Validity: does the learned dredger respond like the plant?\n")
    if not inputs.get("validity"):  # a user's own logs: no plant to step
        data["validity"] = pd.DataFrame(columns=list(evaluation.VALIDITY_COLUMNS))
        md.append(
            "Not evaluated: the logs are not the embedded dredger's, so there is no plant to compare with.\n"
        )
    else:
        data["validity"] = evaluation.read_validity(inputs["validity"])
        md.append(
            "From `eval/validity.csv`: the swing-speed setpoint stepped to `factor` times the one in force "
            "and held for `hold_s`, and from the same start held where it was. `change`: the mean of the "
            "hold's last seconds minus the value at the start, in the plant and in the learned dredger, the "
            "share of starts where their signs agree and the learned/plant ratio of the means. `response`: "
            "the stepped run minus the held one, the effect of the step itself (the plant replays the same "
            "disturbances in both). `moves`: the plant's mean response exceeds the channel's measurement "
            "noise. `n` starts; every column is in `validity.csv`.\n"
        )
        shown = [c for c in evaluation.VALIDITY_SHOWN if c in data["validity"].columns]
        md.append(table(data["validity"][shown]))
    md.append(_figures(figures, outdir, "validity"))

    data["channels"], facts = tables.channels(inputs["selected"], inputs["scores"])
    md.append("## Selected channels (source §3.1.1, Fig. 10)\n")
    thresholds = ", ".join(f"{k} ≥ {fmt(v)}" for k, v in facts["thresholds"].items())
    md.append(
        f"From `screen/selected.json` and `screen/scores.csv`: {fmt(facts['n_kept'])} of "
        f"{fmt(facts['n_candidates'])} candidate channels kept ({thresholds}; "
        f"{fmt(facts['n_train'])} training rows), with the target `{facts['target']}`; the action "
        f"`{facts['action']}` is never a state channel.\n"
    )
    md.append(table(data["channels"]))
    md.append(_figures(figures, outdir, "screen"))

    data["sdae"] = tables.sdae(inputs["sdae"])
    md.append("## SDAE reconstruction (source Table 1)\n")
    md.append(
        "From `sdae/metrics.json`, standardised units. The source reports a held-out R² of "
        f"{fmt(source.SDAE_R2)}; its MAE, RMSE and EVS are not stated in this repository.\n"
    )
    md.append(table(data["sdae"]))
    md.append(_figures(figures, outdir, "sdae"))

    data["som"] = tables.som(inputs["som"])
    md.append("## SOM contribution degrees (source Table 3)\n")
    md.append("From `som/contributions.csv` (eq. 11-13); contributions sum to 1 over the channels.\n")
    md.append(table(data["som"]))
    md.append(_figures(figures, outdir, "som"))

    data["dynamics"] = tables.dynamics(inputs["dynamics"])
    md.append("## CNN dynamics, improved against conventional (source Table 2, Fig. 11)\n")
    md.append(
        "From `dynamics/{arch}/metrics.json`: one-step prediction of the SDAE codes on the held-out "
        "windows (eq. 25-28), the share within tolerance (`accuracy`) and the R² of open-loop rollouts.\n"
    )
    md.append(table(data["dynamics"]))
    md.append(_figures(figures, outdir, "dynamics"))

    data["limits"] = tables.limits(inputs["sdae"], inputs["dynamics"])
    data["focus_r2"] = tables.focus_r2(inputs["sdae"])
    md.append("## Does the learned dredger see the safety limits?\n")
    md.append(
        "From `sdae/metrics.json` and `dynamics/improved/metrics.json` (`limits`): on the held-out rows, "
        "the seconds beyond each safety threshold in the logs and in the learned view of the same rows; "
        "recall = share of the logged ones the view shows, precision = share of the shown ones that "
        "happened. A concern with fewer than 20 logged seconds is not scored. The agents learn safety "
        "only from what this view shows. Measurement noise makes violation-seconds flicker across a "
        "threshold, so three references say how much of each view is within reach: for the decoded one, "
        "the logs through a centred 3-s running median (a mild denoiser); for the one-step one, the code of "
        "the second before, held and decoded (a model that predicts no change), and the logs a second late "
        "(no forecast of the state foretells the noise). "
        "The SDAE's held-out R² of the channels the reward reads:\n"
    )
    md.append(table(data["focus_r2"]))
    md.append(table(data["limits"]))

    data["hyperparameters"] = tables.hyperparameters(inputs["agents"])
    data["agents"] = tables.agents(inputs["agents_summary"])
    md.append("## Agents, TD3 against DDPG (source Table 4, Fig. 12)\n")
    md.append(
        "Hyper-parameters from each seed's `agents/{algo}/seed{s}/metrics.json`; the source column is "
        "the value `pplc.agents.params` declares as Table 4's (blank: PPLC's own choice).\n"
    )
    md.append(table(data["hyperparameters"]))
    md.append(
        "Returns from `agents/summary.csv` (mean and standard deviation over seeds, ddof 0), "
        f"{tables.tendency_sentence(inputs['agents'])}\n"
    )
    md.append(table(data["agents"]))
    md.append(_figures(figures, outdir, "agents"))

    for section, title in (
        ("reward", "Reward (source §4.3.2)"),
        ("data", "The logs"),
        ("other", "Other figures"),
    ):
        text = _figures(figures, outdir, section)
        if text:
            md.append(f"## {title}\n")
            md.append(text)

    data["wall_time"] = tables.wall_time(inputs.get("benchmarks"))
    md.append("## Wall time per job\n")
    md.append("From Snakemake's `benchmarks/<job>.tsv` (column `s`); this report's own job is not in it.\n")
    md.append(table(data["wall_time"]))

    for name in CSVS:
        write_csv(outdir / f"{name}.csv", data[name])
    write_text(outdir / "report.md", "\n".join(md))
    log(f"report: {len(figures)} figures, {len(pooled)} pooled evaluation rows -> {outdir / 'report.md'}")
    return StageResult(
        metrics={"figures": len(figures)},
        artifacts=[outdir / "report.md", *(outdir / f"{name}.csv" for name in CSVS)],
    )


STAGE = Stage(
    name="report",
    help="The report: the source's tables beside PPLC's, the evaluation and the figures",
    inputs={
        "selected": Input("screen's selected.json"),
        "scores": Input("screen's scores.csv"),
        "sdae": Input("sdae's metrics.json"),
        "som": Input("som's contributions.csv"),
        "dynamics": Input("metrics.json of each dynamics arch", many=True),
        "agents": Input("metrics.json of every agent seed", many=True),
        "agents_summary": Input("agents-compare's summary.csv"),
        "summary": Input("the evaluation's summary.csv (long format, pooled rows seed -1)"),
        "validity": Input(
            "the evaluation's validity.csv (learned against plant; none for own logs)", optional=True
        ),
        "figures": Input("the figures to show (PNG)", many=True),
        # read, never written; not a Snakemake input, since no rule declares the folder as an output
        "benchmarks": Input("folder of Snakemake's benchmark TSVs", scratch=True),
    },
    params=Params,
    run=run,
)
