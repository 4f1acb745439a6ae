"""The evaluation's figures: Fig. 13 (learned and plant), production against violations, validity."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pplc.plots import subplots

COLORS = {
    "operator": "k",
    "pi": "tab:green",
    "ddpg": "tab:orange",
    "td3": "tab:blue",
    "td3bc": "tab:purple",
    "iql": "tab:brown",
}
LABELS = {
    "operator": "operator",
    "pi": "PI with limits",
    "ddpg": "DDPG",
    "td3": "TD3",
    "td3bc": "TD3+BC (offline)",
    "iql": "IQL (offline)",
}


def _color(name: str) -> str:
    return COLORS.get(name, "tab:purple")


def plot_fig13(trajectories: dict, spec, title: str, seconds: int):
    """Concentration and the safety channels over ``seconds`` for each controller from one start.

    ``trajectories``: controller → :class:`~pplc.evaluate.trajectory.Trajectory`.
    Dashed red: the reward's safety threshold; dotted: the alarm limit; the
    density panel also shows the goal (green).
    """
    fig, axes = subplots(3, 2, figsize=(12, 9), sharex=True)
    axes = axes.ravel()
    panels = [("concentration (Cv, %)", None)] + [(ch, i) for i, ch in enumerate(spec.channels)]
    for ax, (label, i) in zip(axes, panels):
        for name, tr in trajectories.items():
            t = np.arange(min(seconds, len(tr)))
            y = tr.concentration_pct[t] if i is None else tr.h[t, i]
            ax.plot(t, y, color=_color(name), lw=1.1, label=LABELS.get(name, name))
        if i is not None:
            ax.axhline(spec.threshold[i], color="r", ls="--", lw=1, label="safety threshold")
            if np.isfinite(spec.alarm[i]):
                ax.axhline(spec.alarm[i], color="r", ls=":", lw=1, label="alarm limit")
            if i == 0:
                ax.axhline(spec.goal[0], color="tab:green", ls="-.", lw=1, label="goal")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("seconds from the start")
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    return fig


def plot_production_violations(summary: pd.DataFrame, env: str = "plant"):
    """Production against violation seconds per controller (mean, 95 % interval), one panel per horizon."""
    s = summary[(summary["env"] == env) & (summary["seed"] == -1)]
    horizons = sorted(s["horizon_s"].unique())
    fig, axes = subplots(1, max(len(horizons), 1), figsize=(6 * max(len(horizons), 1), 5), squeeze=False)
    for ax, hz in zip(axes[0], horizons):
        part = s[s["horizon_s"] == hz]
        for name in part["controller"].unique():
            c = part[part["controller"] == name].set_index("metric")
            if "production_m3_h" not in c.index or "violation_s_any" not in c.index:
                continue
            p, v = c.loc["production_m3_h"], c.loc["violation_s_any"]
            ax.errorbar(
                v["mean"],
                p["mean"],
                xerr=[[v["mean"] - v["lo"]], [v["hi"] - v["mean"]]],
                yerr=[[p["mean"] - p["lo"]], [p["hi"] - p["mean"]]],
                fmt="o",
                color=_color(name),
                capsize=4,
                label=f"{LABELS.get(name, name)} (n={int(p['n'])})",
            )
        ax.set_xlabel(f"seconds beyond a safety threshold (any concern) in {hz:g} s")
        ax.set_ylabel("solids production, eq. 1 (m³/h)")
        ax.set_title(f"{env}, {hz:g} s from each start")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Production against violations: mean and 95 % interval over starts (and seeds)")
    fig.tight_layout()
    return fig


def plot_validity(table: pd.DataFrame):
    """Sign agreement and learned/plant ratio per channel and hold, per factor: of the response to the step
    (the stepped run minus the held one) where the table has it, else of the change from the start.
    Hatched bars: the plant's mean response is within the channel's measurement noise."""
    response = "response_ratio" in table and table["response_ratio"].notna().any()
    sign, ratio = ("response_sign_agreement", "response_ratio") if response else ("sign_agreement", "ratio")
    what = "response to the step" if response else "change from the start"
    factors = sorted(table["factor"].unique())
    holds = sorted(table["hold_s"].unique())
    channels = list(dict.fromkeys(table["channel"]))
    fig, axes = subplots(len(factors), 2, figsize=(13, 3.6 * len(factors)), squeeze=False)
    width = 0.8 / max(len(holds), 1)
    x = np.arange(len(channels))
    for r, factor in enumerate(factors):
        part = table[table["factor"] == factor]
        for j, hs in enumerate(holds):
            rows = part[part["hold_s"] == hs].set_index("channel").reindex(channels)
            still = ~rows["moves"].fillna(False).astype(bool) if response else np.zeros(len(rows), bool)
            hatch = ["//" if s else None for s in still]
            for k, (col, ax) in enumerate(((sign, axes[r][0]), (ratio, axes[r][1]))):
                values = rows[col] if k == 0 else rows[col].clip(-2, 3)
                bars = ax.bar(x + j * width, values, width, label=f"{hs:g} s", color=f"C{j}")
                for bar, h in zip(bars, hatch):
                    bar.set_hatch(h)
        axes[r][0].axhline(0.85, color="r", ls="--", lw=1)
        axes[r][0].set_ylim(0, 1.05)
        axes[r][0].set_ylabel(f"sign agreement\n(step to {factor:g}×)")
        axes[r][1].axhline(1.0, color="k", lw=1)
        axes[r][1].axhspan(0.7, 1.3, color="tab:green", alpha=0.15)
        axes[r][1].set_ylabel(f"learned / plant mean\n(step to {factor:g}×, clipped to [-2, 3])")
        for ax in axes[r]:
            ax.set_xticks(x + width * (len(holds) - 1) / 2)
            ax.set_xticklabels(channels, rotation=20, fontsize=8, ha="right")
            ax.grid(alpha=0.3, axis="y")
    hatched = "\n(hatched: the plant's mean response is within the measurement noise)" if response else ""
    fig.suptitle(f"Learned model against plant, same starts: the {what}{hatched}", x=0.01, ha="left")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, title="held for", ncol=len(holds), fontsize=8, loc="upper right")
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return fig
