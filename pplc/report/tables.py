"""The report's tables of the learning stages, each read from that stage's own files.

One function per table, each returning a DataFrame with the numbers as they
are in the file (formatting is :mod:`pplc.report.markdown`'s job), so the CSV
beside ``report.md`` holds full precision and the Markdown four digits.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from pplc.io import read_json
from pplc.report import source

METRICS = ("r2", "mae", "rmse", "evs")  # eq. 25-28, in the order the source reports them


def channels(selected_path, scores_path) -> tuple[pd.DataFrame, dict]:
    """The channels screening kept (source §3.1.1): role, |Pearson r| and MIC; and the counts."""
    sel = read_json(selected_path)
    scores = pd.read_csv(scores_path).set_index("channel")
    concern_of = {ch: concern for concern, ch in (sel.get("safety") or {}).items()}
    safety_only = set(sel.get("kept_for_safety_only") or [])
    rows = []
    for ch in sel["channels"]:
        if ch == sel["target"]:
            role = "target"
        elif ch in concern_of:
            role = f"safety: {concern_of[ch]}" + (" (kept for safety only)" if ch in safety_only else "")
        else:
            role = "state"
        score = scores.loc[ch] if ch in scores.index else {}
        rows.append({"channel": ch, "role": role, "pearson": score.get("pearson"), "mic": score.get("mic")})
    facts = {k: sel.get(k) for k in ("n_candidates", "n_kept", "n_train", "target", "action")}
    facts["thresholds"] = sel.get("thresholds") or {}
    return pd.DataFrame(rows, columns=["channel", "role", "pearson", "mic"]), facts


def sdae(metrics_path) -> pd.DataFrame:
    """Source Table 1: reconstruction accuracy of the SDAE (standardised units) against PCA."""
    m = read_json(metrics_path)
    k = m.get("code_dim")
    rows = [
        ("SDAE", "held-out", m),
        ("SDAE", "train", m.get("train")),
        (f"PCA-{k}", "held-out", m.get("pca")),
    ]
    return pd.DataFrame(
        [
            {"model": name, "rows": split, **{key: part[key] for key in METRICS}}
            for name, split, part in rows
            if part
        ]
    )


def dynamics(metrics_paths) -> pd.DataFrame:
    """Source Table 2: one-step accuracy of each CNN (codes, held-out), persistence, rollout R²."""
    rows = []
    persistence = None
    for path in metrics_paths:
        m = read_json(path)
        arch = m.get("arch", Path(path).parent.name)
        row = {"model": arch, "ensemble": m.get("ensemble"), **{k: m[k] for k in METRICS}}
        row["accuracy"] = (m.get("accuracy") or {}).get("value")
        for h, r in sorted((m.get("rollout") or {}).items(), key=lambda kv: _horizon(kv[0])):
            if isinstance(r, dict) and "r2" in r:
                row[f"rollout_r2_{h}s"] = r["r2"]
        rows.append(row)
        persistence = persistence or m.get("persistence")
    if persistence:  # the same held-out windows for every arch: the no-change forecast once
        rows.append({"model": "persistence (no change)", **{k: persistence[k] for k in METRICS}})
    return pd.DataFrame(rows)


LIMIT_COLUMNS = ("concern", "view", "logged_s", "seen_s", "recall", "precision", "scored")
#: The dynamics stage's references for the one-step view (pplc.dynamics.evaluate.limits).
REFERENCE_VIEWS = {
    "one_step_persistence": "one step, no change (code held, decoded)",
    "logged_persistence": "one step, the logs a second late",
}


def limits(sdae_path, dynamics_paths) -> pd.DataFrame:
    """Issue "fidelity at the limits": each concern's held-out violation recall and precision, per view.

    Views: the SDAE's reconstruction (``sdae/metrics.json``), the improved
    ensemble's one-step and h-step predictions decoded (its ``limits``), and the
    one-step view's two references (``REFERENCE_VIEWS``) and the decoded view's (the
    logs through a centred 3-s median); a view whose stage was run without the reward
    spec is absent.
    """
    views = []
    sd = read_json(sdae_path).get("limits") or {}
    if sd.get("decoded"):
        views.append(("decoded (SDAE)", sd["decoded"]))
    if sd.get("logs_median_3s"):
        views.append(("the logs, centred 3-s median", sd["logs_median_3s"]))
    for path in dynamics_paths:
        m = read_json(path)
        if m.get("arch", Path(path).parent.name) != "improved" or not m.get("limits"):
            continue
        for key, part in m["limits"].items():
            if key in REFERENCE_VIEWS:
                views.append((REFERENCE_VIEWS[key], part))
            elif key == "one_step" or key.startswith("rollout_"):
                label = "one step" if key == "one_step" else f"{key.split('_')[1]} s ahead"
                views.append((f"{label} (CNN, decoded)", part))
    rows = []
    for view, part in views:
        for concern, d in part.items():
            if isinstance(d, dict) and "recall" in d:
                rows.append(
                    {
                        "concern": concern,
                        "view": view,
                        "logged_s": d["logged"],
                        "seen_s": d["seen"],
                        "recall": d["recall"],
                        "precision": d["precision"],
                        "scored": d.get("scored", ""),
                    }
                )
    return pd.DataFrame(rows, columns=list(LIMIT_COLUMNS))


def focus_r2(sdae_path) -> pd.DataFrame:
    """The SDAE's held-out R² of the channels the reward reads (the target and the safety channels)."""
    lim = read_json(sdae_path).get("limits") or {}
    return pd.DataFrame(
        [{"channel": c, "r2": v} for c, v in (lim.get("r2") or {}).items()], columns=["channel", "r2"]
    )


def _horizon(key) -> float:
    try:
        return float(key)
    except ValueError:
        return float("inf")


def som(contributions_path) -> pd.DataFrame:
    """Source Table 3: each channel's contribution degree to the concentration (eq. 11-13)."""
    df = pd.read_csv(contributions_path, keep_default_na=False, na_values=[""])
    cols = [c for c in ("rank", "channel", "contribution", "plane_correlation", "role", "concern") if c in df]
    return df.sort_values("rank")[cols].reset_index(drop=True)


def hyperparameters(metrics_paths) -> pd.DataFrame:
    """Source Table 4 beside the values each algorithm ran with (from its seeds' ``metrics.json``)."""
    ran: dict[str, dict] = {}
    for path in metrics_paths:
        m = read_json(path)
        ran.setdefault(m["algo"], {**m.get("params", {}), "seeds": set()})["seeds"].add(m["seed"])
    declared = source.table4()
    algos = sorted(ran, key=lambda a: (a != "td3", a))
    names = list(declared) + [k for a in algos for k in ran[a] if k not in declared and k != "seeds"]
    rows = []
    for name in dict.fromkeys([*names, "seeds"]):
        row = {"parameter": name, "source (Table 4)": _cell(declared.get(name))}
        for algo in algos:
            value = ran[algo].get(name)
            row[algo] = len(value) if name == "seeds" else _cell(value)
        rows.append(row)
    return pd.DataFrame(rows)


def tendency_sentence(metrics_paths) -> str:
    """Which tendency term (``reward.tendency``) the agents' returns were summed with, as a sentence."""
    forms = sorted({read_json(p).get("reward_tendency", "one_sided") for p in metrics_paths})
    if forms == ["one_sided"]:
        return (
            "with the source's one-sided tendency term (eq. 17: never positive, so a policy that stops "
            "dredging and lets the state settle scores the best return; `docs/reward.md`):"
        )
    return (
        f"with the tendency term {', '.join(f'`{f}`' for f in forms)} (`reward.tendency`; summed "
        "over an episode, the signed term is the distance to the goal at the start minus the one at "
        "the end; `docs/reward.md`):"
    )


def _cell(value):
    """A list as ``64, 64`` so a table cell reads like the source's."""
    if isinstance(value, list | tuple):
        return ", ".join(str(v) for v in value)
    return value


def agents(summary_path) -> pd.DataFrame:
    """Fig. 12 in numbers: return of the last 50 episodes and from the fixed starts, over seeds.

    The spread is the standard deviation over seeds with ``ddof=0``, the one
    the README's "TD3 −8.05 ± 1.57" uses, so the two can be compared.
    """
    df = pd.read_csv(summary_path)
    rows = []
    for algo, g in df.groupby("algo", sort=False):
        rows.append(
            {
                "algo": algo,
                "seeds": len(g),
                "return_last50_mean": g["return_last50"].mean(),
                "return_last50_std": g["return_last50"].std(ddof=0),  # as the README quotes it
                "fixed_starts_return_mean": g["fixed_starts_return"].mean(),
                "fixed_starts_violation_steps_mean": g["fixed_starts_violation_steps"].mean(),
            }
        )
    if "operator_fixed_starts_return" in df:
        rows.append(
            {
                "algo": "operator (logged actions replayed)",
                "fixed_starts_return_mean": df["operator_fixed_starts_return"].iloc[0],
                "fixed_starts_violation_steps_mean": df["operator_fixed_starts_violation_steps"].iloc[0],
            }
        )
    return pd.DataFrame(rows)


def wall_time(benchmarks_dir) -> pd.DataFrame:
    """Wall time per job from Snakemake's ``benchmark:`` TSVs (column ``s``; the mean if repeated)."""
    rows = []
    for path in sorted(Path(benchmarks_dir).glob("*.tsv")) if benchmarks_dir else []:
        df = pd.read_csv(path, sep="\t")
        if "s" in df and len(df):
            rows.append({"job": path.stem, "s": float(df["s"].mean())})
    table = pd.DataFrame(rows, columns=["job", "s"])
    if len(table):
        table = pd.concat([table, pd.DataFrame([{"job": "total", "s": table["s"].sum()}])], ignore_index=True)
    table["min"] = table["s"] / 60
    return table
