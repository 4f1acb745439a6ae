"""The evaluation's figures: Fig. 13 (learned and plant), production against violations, validity, and
one start over the plant's hour."""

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
    "pi+guard": "tab:olive",
    "td3+guard": "tab:pink",
}
LABELS = {
    "operator": "operator",
    "pi": "PI with limits",
    "ddpg": "DDPG",
    "td3": "TD3",
    "td3bc": "TD3+BC (offline)",
    "iql": "IQL (offline)",
    "pi+guard": "PI inside the guard",
    "td3+guard": "TD3 inside the guard",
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


#: The controllers of the hour figure, in the order they are drawn; the choice of start and seed is TD3's.
HOUR_SHOWN = ("operator", "td3", "td3+guard")
#: The seconds the mixture takes through the discharge line (about 2.5 km): the line mean's window.
LINE_TRANSIT_S = 490
#: How far below its threshold the hour's velocity panel reaches (m/s); lower seconds are named in a note.
VELOCITY_BELOW_SHOWN = 1.2


def _velocity_low(frame: pd.DataFrame, spec) -> np.ndarray:
    """Per row of ``frame``: the flow velocity beyond its safety threshold."""
    i = list(spec.concerns).index("velocity")
    return spec.violations(frame[list(spec.concerns)].to_numpy(dtype=float))[:, i]


def hour_choice(frame: pd.DataFrame, spec) -> dict | None:
    """The seed and start of :func:`plot_hour_plant`, from the plant rows of ``frame`` (``rollouts.parquet``).

    The subject is TD3 (the operator where there is no TD3 on the plant). Seed: the subject's seed whose
    mean seconds beyond any threshold over the starts are closest to its pooled mean over seeds and
    starts. Start: the start where that seed's low-velocity seconds are closest to their median over
    the starts. Ties: the lowest seed, the earliest start. ``None`` without plant rows of the operator
    or TD3. Returns ``{"subject", "seed", "start", "starts", "violation_s_seed", "violation_s_pooled",
    "low_s", "low_s_median"}``.
    """
    plant = frame[(frame["env"] == "plant") & frame["controller"].isin(HOUR_SHOWN)]
    if not len(plant):
        return None
    names = set(plant["controller"].astype(str))
    subject = "td3" if "td3" in names else next(c for c in HOUR_SHOWN if c in names)
    rows = plant[plant["controller"] == subject]
    viol = spec.violations(rows[list(spec.concerns)].to_numpy(dtype=float))
    per = pd.DataFrame({
        "seed": rows["seed"].to_numpy(), "start": rows["start"].to_numpy(),
        "any": viol.any(axis=1), "low": _velocity_low(rows, spec),
    }).groupby(["seed", "start"]).sum()  # fmt: skip
    by_seed = per["any"].groupby(level="seed").mean()
    pooled = float(per["any"].mean())
    seed = int(min(by_seed.index, key=lambda s: (abs(by_seed[s] - pooled), s)))
    low = per.loc[seed, "low"]
    median = float(low.median())
    start = int(min(low.index, key=lambda s: (abs(low[s] - median), s)))
    return {
        "subject": subject,
        "seed": seed,
        "start": start,
        "starts": int(len(low)),
        "violation_s_seed": float(by_seed[seed]),
        "violation_s_pooled": pooled,
        "low_s": int(low[start]),
        "low_s_median": median,
    }


def _spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(a, b), ...]``: the stretches ``mask[a:b]`` that hold."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(edges[::2], edges[1::2]))


def preceding_mean(x: np.ndarray, window: int) -> np.ndarray:
    """``out[t]``: the mean of ``x[t - window : t]``, the ``window`` values before ``t``; NaN where fewer."""
    from pplc.runs import window_mean

    x = np.asarray(x, dtype=float)
    return window_mean(x, np.zeros(len(x), dtype=np.int64), np.arange(len(x)) - int(window), window)


def plot_hour_plant(frame: pd.DataFrame, spec, transit_s: int = LINE_TRANSIT_S):
    """One held-out start over the plant's whole rollout (the hour): setpoint, Cv and flow velocity.

    ``frame``: the rows of ``rollouts.parquet``. One line per controller of :data:`HOUR_SHOWN` that has
    plant rows (TD3 and TD3 inside the guard: the seed of :func:`hour_choice`); the start is
    :func:`hour_choice`'s. Shaded, in each controller's colour: its seconds with the velocity below the
    threshold. The Cv panel also draws each controller's line mean, the mean Cv over the preceding
    ``transit_s`` seconds (what fills the discharge line). ``None`` when :func:`hour_choice` is.
    """
    choice = hour_choice(frame, spec)
    if choice is None:
        return None
    i_vel = list(spec.concerns).index("velocity")
    threshold = float(spec.threshold[i_vel])
    plant = frame[(frame["env"] == "plant") & (frame["start"] == choice["start"])]
    fig, axes = subplots(3, 1, figsize=(13, 9.5), sharex=True)
    floor = threshold - VELOCITY_BELOW_SHOWN
    below, top = [], threshold
    for name in HOUR_SHOWN:
        rows = plant[plant["controller"] == name]
        if name != "operator":
            rows = rows[rows["seed"] == choice["seed"]]
        if not len(rows):
            continue
        rows = rows.sort_values("t_s")
        t_min = rows["t_s"].to_numpy(dtype=float) / 60.0
        low = _velocity_low(rows, spec)
        color = _color(name)
        who = "operator" if name == "operator" else f"TD3 seed {choice['seed']}"
        who += " inside the guard" if name.endswith("+guard") else ""
        label = f"{who}: {int(low.sum())} s below {threshold:.2f} m/s"
        cv = rows["concentration_pct"].to_numpy(dtype=float)
        series = (rows["setpoint_m_min"].to_numpy(dtype=float), cv, rows["velocity"].to_numpy(dtype=float))
        blocked = rows["blocked"].to_numpy(dtype=bool) if "blocked" in rows else np.zeros(len(rows), bool)
        for ax, y in zip(axes, series):
            ax.plot(t_min, y, color=color, lw=0.7, alpha=0.6 if ax is axes[1] else 0.85, label=label)
            for a, b in _spans(low):
                ax.axvspan(
                    t_min[a] - 1 / 60, t_min[b - 1], color="0.5" if color == "k" else color, alpha=0.12, lw=0
                )
            for a, _ in _spans(blocked):
                ax.axvline(t_min[a], color=color, ls=":", lw=1.8, label="line blocked (dotted)")
        axes[1].plot(t_min, preceding_mean(cv, transit_s), color=color, lw=2.2)
        velocity = series[2]
        top = max(top, float(np.nanmax(velocity)))
        if (velocity < floor).any():
            below.append(
                f"{who} for {int((velocity < floor).sum())} s, down to {np.nanmin(velocity):.2f} m/s"
            )
    if below:  # a blockage would squash the threshold's neighbourhood: the panel stops short of it
        axes[2].set_ylim(floor, top + 0.1)
        note = f"below the panel's {floor:.2f} m/s: " + "; ".join(below)
        box = {"facecolor": "white", "alpha": 0.8, "lw": 0}
        axes[2].text(0.005, 0.03, note, transform=axes[2].transAxes, fontsize=8, va="bottom", bbox=box)
    axes[2].axhline(threshold, color="r", ls="--", lw=1.2, label=f"safety threshold {threshold:.2f} m/s")
    axes[0].set_ylabel("swing-speed setpoint (m/min)")
    line = f"\n(thick: mean over the\npreceding {transit_s} s, the line)"
    axes[1].set_ylabel("concentration Cv (%)" + (line if plant["t_s"].max() > transit_s else ""))
    axes[2].set_ylabel("flow velocity (m/s)")
    axes[2].set_xlabel("minutes from the start")
    for ax in axes:
        ax.grid(alpha=0.3)
    seconds = int(plant["t_s"].max())
    axes[2].set_xlim(0, seconds / 60)
    span = f"{seconds // 60} min" if seconds % 60 == 0 else f"{seconds} s"
    handles, labels = [], []
    for h, lab in zip(*axes[2].get_legend_handles_labels()):
        if lab not in labels:
            handles.append(h)
            labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    who = LABELS.get(choice["subject"], choice["subject"])
    seed = ""
    if choice["subject"] != "operator":
        mean, pooled = choice["violation_s_seed"], choice["violation_s_pooled"]
        who += f" seed {choice['seed']}"
        seed = f"\nSeed: the one whose mean seconds beyond a threshold ({mean:.0f}) are nearest all seeds' "
        seed += f"({pooled:.0f})."
    fig.suptitle(
        f"Plant, {span} from held-out row {choice['start']}; shaded: the seconds with the velocity"
        " below the threshold, in each controller's colour\n"
        f"Start: where {who}'s low-velocity seconds ({choice['low_s']}) are nearest their median over "
        f"{choice['starts']} starts ({choice['low_s_median']:.0f}).{seed}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.04, 1, 0.94))
    return fig
