"""The docs' figures from one place: a small committed snapshot of the default study's results.

``python scripts/update_docs.py RESULTS`` reads a finished default study and
writes ``docs/results/`` (:func:`write`): ``headline.csv`` (the pooled
evaluation rows the README and the docs quote, full precision), ``run.json``
(the commit and date of the run) and the figures the docs show. The tables
in ``README.md`` and ``docs/*.md`` between ``<!-- snapshot:NAME -->`` and
``<!-- /snapshot:NAME -->`` are rendered from that snapshot
(:func:`render`), never typed, and a test checks that they still are
(:func:`stale_blocks`), so a figure cannot be changed in one place and left
stale in another.
"""

from __future__ import annotations

import re
import shutil
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from pplc.io import atomic_path, read_json, write_csv, write_json
from pplc.report.evaluation import read_summary
from pplc.report.markdown import table

SNAPSHOT = Path("docs/results")
#: What the snapshot keeps of ``eval/summary.csv``'s pooled rows.
METRICS = ("production_m3_h", "violation_s_any", "violation_s_velocity", "blockages")
#: The figures the docs show, copied beside the tables (results path -> snapshot name).
FIGURES = {
    "eval/hour_plant.png": "hour_plant.png",
    "eval/production_violations.png": "production_violations.png",
}
#: The controllers in the tables' order, with the names the docs give them.
NAMES = {
    "operator": "operator",
    "pi": "PI with limits",
    "pi+guard": "PI with limits, predictive guard",
    "ddpg": "DDPG",
    "td3": "TD3",
    "td3+guard": "TD3, predictive guard",
    "td3bc": "TD3+BC (offline, d3rlpy)",
    "iql": "IQL (offline, d3rlpy)",
}
SETTINGS = (("learned", 500), ("plant", 500), ("plant", 3600))
_BLOCK = re.compile(
    r"(<!-- snapshot:(?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- /snapshot:(?P=name) -->)", re.S
)


# ---- writing the snapshot -------------------------------------------------------------
def _run_facts(results: Path) -> dict:
    """The commit and date of the run: its MLflow workflow run's tag, else the summary's mtime alone."""
    summary = results / "eval" / "summary.csv"
    date = datetime.fromtimestamp(summary.stat().st_mtime, tz=UTC).strftime("%Y-%m-%d")
    commit = None
    db = results / "mlflow.db"
    if db.is_file():
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            row = con.execute(
                "SELECT t.value FROM tags t JOIN runs r ON r.run_uuid = t.run_uuid "
                "WHERE t.key = 'git_commit' ORDER BY r.start_time DESC LIMIT 1"
            ).fetchone()
        commit = row[0] if row and row[0] != "unknown" else None
    return {"commit": commit, "date": date}


def write(results, snapshot=SNAPSHOT, **facts) -> list[Path]:
    """The snapshot of a finished study under ``results`` into ``snapshot``; returns the files written.

    ``facts`` (``commit``, ``date``) replace what the run's files say (a copy of a study made
    outside a git checkout records no commit)."""
    results, snapshot = Path(results), Path(snapshot)
    pooled = read_summary(results / "eval" / "summary.csv")
    keep = pooled[pooled["metric"].isin(METRICS)]
    columns = ["controller", "env", "horizon_s", "metric", "mean", "lo", "hi", "n", "worst_seed", "worst"]
    keep = keep[[c for c in columns if c in keep.columns]].reset_index(drop=True)
    snapshot.mkdir(parents=True, exist_ok=True)
    write_csv(snapshot / "headline.csv", keep)
    write_json(snapshot / "run.json", {**_run_facts(results), **{k: v for k, v in facts.items() if v}})
    written = [snapshot / "headline.csv", snapshot / "run.json"]
    for rel, name in FIGURES.items():
        if (results / rel).is_file():
            with atomic_path(snapshot / name) as tmp:
                shutil.copyfile(results / rel, tmp)
            written.append(snapshot / name)
    return [Path(p) for p in written]


# ---- rendering the tables -------------------------------------------------------------
def read(snapshot=SNAPSHOT) -> tuple[pd.DataFrame, dict]:
    snapshot = Path(snapshot)
    return pd.read_csv(snapshot / "headline.csv"), read_json(snapshot / "run.json")


def _n(x: float) -> str:
    return f"{x:,.0f}"


def _row(rows: pd.DataFrame, controller: str, env: str, horizon: int, metric: str):
    """The pooled row of one controller, setting and metric (``None`` where it was not evaluated)."""
    r = rows[
        (rows["controller"] == controller)
        & (rows["env"] == env)
        & (rows["horizon_s"] == horizon)
        & (rows["metric"] == metric)
    ]
    return None if r.empty else r.iloc[0]


def _value(rows: pd.DataFrame, controller: str, env: str, horizon: int, metric: str, interval: bool):
    r = _row(rows, controller, env, horizon, metric)
    if r is None:
        return None
    return f"{_n(r['mean'])} [{_n(r['lo'])}, {_n(r['hi'])}]" if interval else _n(r["mean"])


def _controllers(rows: pd.DataFrame) -> list[str]:
    seen = set(rows["controller"])
    return [c for c in NAMES if c in seen] + sorted(seen - set(NAMES))


def _table(rows: pd.DataFrame, run: dict, columns: list[str], cells) -> str:
    """One row per controller (``cells(controller)``, after its name), then the run the figures come from."""
    body = [[NAMES.get(c, c), *cells(c)] for c in _controllers(rows)]
    return table(pd.DataFrame(body, columns=["controller", *columns])) + "\n" + _source(run) + "\n"


def _front(rows: pd.DataFrame, run: dict) -> str:
    columns = ["learned 500 s: m³/h", "violation-s", "plant 500 s: m³/h", "violation-s"]
    columns += ["plant 1 h: m³/h", "violation-s"]

    def cells(c):
        return [
            _value(rows, c, env, horizon, metric, False) or "–"
            for env, horizon in SETTINGS
            for metric in ("production_m3_h", "violation_s_any")
        ]

    return _table(rows, run, columns, cells)


def _evaluation(rows: pd.DataFrame, run: dict) -> str:
    columns = ["learned 500 s: production m³/h", "violation s", "plant 500 s: production", "violation s"]
    columns += ["plant 1 h: production", "violation s", "of them low velocity", "blockages per h"]

    def cells(c):
        out = [
            _value(rows, c, env, horizon, metric, True) or "(plant only)"
            for env, horizon in SETTINGS
            for metric in ("production_m3_h", "violation_s_any")
        ]
        out.append(_value(rows, c, "plant", 3600, "violation_s_velocity", False) or "–")
        blockages = _row(rows, c, "plant", 3600, "blockages")
        return [*out, "–" if blockages is None else f"{blockages['mean']:.1f}"]

    return _table(rows, run, columns, cells)


def _source(run: dict) -> str:
    commit = (run.get("commit") or "unknown commit")[:7]
    date = run.get("date")
    return f"*From `docs/results/headline.csv`: the default study at `{commit}`, evaluated on {date}.*"


RENDERERS = {"front": _front, "evaluation": _evaluation}


def render(name: str, snapshot=SNAPSHOT) -> str:
    """The markdown of block ``name`` from the snapshot (an unknown name is an error)."""
    if name not in RENDERERS:
        raise KeyError(f"unknown snapshot block {name!r}; known: {', '.join(RENDERERS)}")
    rows, run = read(snapshot)
    return RENDERERS[name](rows, run)


def blocks(text: str) -> list[tuple[str, str]]:
    """(name, body) of every snapshot block of a markdown text."""
    return [(m["name"], m["body"]) for m in _BLOCK.finditer(text)]


def refresh(text: str, snapshot=SNAPSHOT) -> str:
    """``text`` with every snapshot block's body rendered anew."""
    return _BLOCK.sub(lambda m: m.group(1) + render(m["name"], snapshot) + m.group(4), text)


def stale_blocks(paths, snapshot=SNAPSHOT) -> list[str]:
    """``path: name`` of each block whose body is not what the snapshot renders."""
    out = []
    for path in paths:
        text = Path(path).read_text(encoding="utf-8")
        for name, body in blocks(text):
            if body != render(name, snapshot):
                out.append(f"{path}: {name}")
    return out
