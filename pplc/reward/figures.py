"""The figure of the operator's trajectory under the reward (``reward/operator_reward.png``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pplc.plots import subplots
from pplc.reward.spec import RewardSpec


def plot_operator(spec: RewardSpec, series: dict, n_train: int, rolling_s: int, summary: dict):
    t, el = series["t"], series["elapsed_h"]
    x = el[t + 1]
    k = max(1, int(rolling_s))
    fig, axes = subplots(3, 1, figsize=(11, 7.5), sharex=True, gridspec_kw={"height_ratios": [2, 1.3, 1.6]})
    ax = axes[0]
    for key, colour, label in (
        ("reward", "k", "reward r"),
        ("tendency", "tab:blue", "tendency r^j"),
        ("safety", "tab:red", "safety w_s·r^s"),
    ):
        v = series[key] * (spec.safety_weight if key == "safety" else 1.0)
        smooth = pd.Series(v).rolling(k, min_periods=1).mean().to_numpy()
        ax.plot(x, smooth, color=colour, lw=0.8 if key != "reward" else 1.0, label=f"{label}, {k}-s mean")
    for hrow in summary["hourly"]:
        if hrow["reward_mean_per_step"] is not None:
            ax.hlines(hrow["reward_mean_per_step"], hrow["start_h"], hrow["end_h"], color="tab:orange", lw=2)
    ax.plot([], [], color="tab:orange", lw=2, label="hourly mean reward per step")
    ax.set_ylabel("reward per step")
    ax.legend(fontsize=7, loc="best", ncol=2)
    ax = axes[1]
    ax.plot(x, pd.Series(series["distance_next"]).rolling(k, min_periods=1).mean(), color="tab:green", lw=0.9)
    ax.set_ylabel("distance to goal\n(normalised)")
    ax = axes[2]
    rows_x = el
    for i in range(len(spec.concerns)):
        for mask, colour in (
            (series["row_violations"][:, i], "tab:orange"),
            (series["row_alarms"][:, i], "tab:red"),
        ):
            if mask.any():
                ax.scatter(rows_x[mask], np.full(mask.sum(), i), marker="|", s=80, color=colour, lw=0.8)
    ax.scatter([], [], marker="|", color="tab:orange", label="beyond safety threshold")
    ax.scatter([], [], marker="|", color="tab:red", label="beyond alarm limit")
    ax.set_yticks(range(len(spec.concerns)))
    ax.set_yticklabels([f"{c} ({s})" for c, s in zip(spec.concerns, spec.sides)], fontsize=8)
    ax.set_ylim(-0.7, len(spec.concerns) - 0.3)
    ax.invert_yaxis()
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.set_xlabel("elapsed time [h]")
    if 0 < n_train < len(el):
        for a in axes:
            a.axvline(el[n_train], color="grey", ls="--", lw=1)
        axes[0].text(
            el[n_train], 1.0, " held out →", transform=axes[0].get_xaxis_transform(), fontsize=8, va="bottom"
        )
    for a in axes:
        a.grid(alpha=0.3)
    form = "signed tendency" if spec.tendency == "signed" else "one-sided tendency, eq. 17 as the source"
    title = f"Operator's logged trajectory under the safety-aware reward (eq. 15-19, {form})"
    te, al = summary["test"], summary["all"]
    if te["reward_per_hour"] is not None and al["reward_per_hour"] is not None:
        title += f": {al['reward_per_hour']:.1f} per hour overall, {te['reward_per_hour']:.1f} held out"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
