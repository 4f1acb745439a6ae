"""The evaluation's tables: the headline per env and horizon, the full summary, the validity check.

They read the ``evaluate`` stage's contract: ``eval/summary.csv`` in long
format (controller, seed, env, horizon_s, metric, mean, lo, hi, n; ``seed``
-1, or ``all``, is a controller's pooled row over starts and seeds) and
``eval/validity.csv`` (learned against plant response per factor, hold and
channel). Only pooled rows are reported: a controller's per-seed rows are in
``summary.csv`` for whoever wants them. A learned controller's pooled row
may carry its worst seed's mean (``worst_seed``, ``worst``; older summaries
lack them); on the plant it is shown beside the pooled figure, since the
seeds of one study can disagree by orders of magnitude.
"""

from __future__ import annotations

import pandas as pd

from pplc.report.markdown import fmt, interval

SUMMARY_COLUMNS = ("controller", "seed", "env", "horizon_s", "metric", "mean", "lo", "hi", "n")
WORST_COLUMNS = ("worst_seed", "worst")  # optional: the pooled row's worst seed and its mean
VALIDITY_COLUMNS = (
    "env_pair",
    "factor",
    "hold_s",
    "channel",
    "plant_change_mean",
    "learned_change_mean",
    "sign_agreement",
    "correlation",
    "ratio",
    "n",
)
#: The validity columns the report shows (the rest are in ``report/validity.csv``): the change from
#: the start and, where the stage measured it, the response to the step (``pplc.evaluate.validity``).
VALIDITY_SHOWN = (
    *(c for c in VALIDITY_COLUMNS if c not in ("env_pair", "correlation", "n")),
    "plant_response_mean",
    "learned_response_mean",
    "response_sign_agreement",
    "response_ratio",
    "moves",
    "n",
)
#: The headline's columns: what the dredge produces, how long it is unsafe, the target it tracks.
HEADLINE = {
    "production_m3_h": "production (m³/h)",
    "violation_s_any": "violation s (any concern)",
    "concentration_pct": "concentration (%)",
}
FIRST = ("operator", "pi")  # the baselines lead; learned controllers follow in file order


def _require(df: pd.DataFrame, columns, path) -> None:
    """A file off the contract is a bug of the stage that wrote it, so a traceback, not one line."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} of the evaluate stage's contract")


def read_summary(path) -> pd.DataFrame:
    """The pooled rows of ``eval/summary.csv`` (seed -1 or ``all``), in controller order."""
    df = pd.read_csv(path)
    _require(df, SUMMARY_COLUMNS, path)
    seed = df["seed"].astype(str).str.strip()
    pooled = df[seed.isin(["-1", "all"])].copy()
    pooled["horizon_s"] = pooled["horizon_s"].astype(int)
    if "worst_seed" in pooled.columns:  # read back as float where some rows have none
        pooled["worst_seed"] = pooled["worst_seed"].astype("Int64")
    order = {c: i for i, c in enumerate(FIRST)}
    seen = list(dict.fromkeys(pooled["controller"]))
    rank = {c: order.get(c, len(FIRST) + seen.index(c)) for c in seen}
    pooled["_rank"] = pooled["controller"].map(rank)
    return pooled.sort_values(["env", "horizon_s", "_rank"], kind="stable").drop(columns="_rank")


def groups(pooled: pd.DataFrame):
    """(env, horizon_s, rows) for each evaluated setting, learned env first (the one trained on)."""
    envs = sorted(pooled["env"].unique(), key=lambda e: (e != "learned", e))
    for env in envs:
        part = pooled[pooled["env"] == env]
        for horizon in sorted(part["horizon_s"].unique()):
            yield env, int(horizon), part[part["horizon_s"] == horizon]


def headline_csv(pooled: pd.DataFrame) -> pd.DataFrame:
    """The headline's numbers, long format with full precision (``report/headline.csv``)."""
    rows = pooled[pooled["metric"].isin(list(HEADLINE))]
    columns = ["env", "horizon_s", "controller", "metric", "mean", "lo", "hi", "n"]
    columns += [c for c in WORST_COLUMNS if c in rows.columns]
    return rows[columns].reset_index(drop=True)


def wide(rows: pd.DataFrame, metrics: dict[str, str] | None = None, worst: bool = False) -> pd.DataFrame:
    """controller × metric of one setting, each cell ``mean [lo, hi]``; a metric not evaluated is left out.

    ``worst``: where a row names its worst seed, the cell ends ``; worst seed <its mean>``.
    """
    if metrics is None:
        metrics = {m: m for m in dict.fromkeys(rows["metric"])}
    controllers = list(dict.fromkeys(rows["controller"]))
    out = pd.DataFrame({"controller": controllers})
    for metric, label in metrics.items():
        cells = {r.controller: _cell(r, worst) for r in rows[rows["metric"] == metric].itertuples()}
        if cells:
            out[label] = [cells.get(c, "–") for c in controllers]
    return out


def _cell(row, worst: bool) -> str:
    cell = interval(row.mean, row.lo, row.hi)
    value = getattr(row, "worst", None)
    if worst and value is not None and pd.notna(value):
        cell += f"; worst seed {fmt(value)}"
    return cell


def long_by_metric(rows: pd.DataFrame, worst: bool = False) -> pd.DataFrame:
    """metric × controller of one setting: every metric the evaluation wrote, as rows."""
    t = wide(rows, worst=worst).set_index("controller").T
    return t.rename_axis("metric").reset_index()


def read_validity(path) -> pd.DataFrame:
    """``eval/validity.csv``, sorted by factor, hold and channel."""
    df = pd.read_csv(path)
    _require(df, VALIDITY_COLUMNS, path)
    keys = ["env_pair", "factor", "hold_s", "channel"]
    return df[[*VALIDITY_COLUMNS, *(c for c in df.columns if c not in VALIDITY_COLUMNS)]].sort_values(keys)
