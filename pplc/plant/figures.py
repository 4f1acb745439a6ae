"""Figures of the raw logs: Fig. 9 of the source and one overview per subsystem."""

from __future__ import annotations

import matplotlib.dates as mdates
import pandas as pd
from matplotlib.ticker import MaxNLocator

from pplc.plots import subplots

#: Fig. 9 shows this many hours of the log (or the whole log if shorter).
FIG9_HOURS = 3.0
#: Subsystem overviews plot at most this many points per channel (plain decimation).
MAX_POINTS = 6000
#: Height of one subsystem panel and of the figure margins (inches).
PANEL_HEIGHT_IN, MARGIN_IN = 1.15, 0.9


def _time_axis(ax):
    ax.xaxis.set_major_formatter(mdates.DateFormatter("%H:%M"))


def fig9(logs: pd.DataFrame, path) -> None:
    """Swing speed (setpoint and actual) and slurry concentration over the first 3 h (source Fig. 9)."""
    ts = logs["timestamp"]
    end = ts.iloc[0] + pd.Timedelta(hours=FIG9_HOURS)
    part = logs[ts < end]
    fig, (ax1, ax2) = subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
    ax1.plot(part["timestamp"], part["swing_speed_m_min"], lw=0.6, color="tab:blue", label="swing speed")
    ax1.plot(
        part["timestamp"],
        part["swing_speed_setpoint_m_min"],
        lw=0.8,
        color="tab:orange",
        alpha=0.8,
        label="setpoint (operator)",
    )
    ax1.set_ylabel("swing speed (m/min)")
    ax1.legend(loc="upper right", fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.plot(part["timestamp"], part["slurry_cv_pct"], lw=0.5, color="tab:brown")
    ax2.set_ylabel("slurry concentration Cv (%)")
    ax2.set_xlabel("time (2024-01-01)")
    ax2.grid(alpha=0.3)
    _time_axis(ax2)
    fig.suptitle("Embedded dredger: operator swing speed and slurry concentration (cf. source Fig. 9)")
    fig.savefig(path, dpi=110, format="png")


def subsystem_figure(logs: pd.DataFrame, channels: pd.DataFrame, subsystem: str, path) -> None:
    """All channels of one subsystem over the whole log, one small panel each (two columns)."""
    rows = channels[channels["subsystem"] == subsystem].reset_index(drop=True)
    n = len(rows)
    ncol = 2 if n > 4 else 1
    nrow = -(-n // ncol)
    step = max(1, len(logs) // MAX_POINTS)
    part = logs.iloc[::step]
    hours = (part["timestamp"] - logs["timestamp"].iloc[0]).dt.total_seconds().to_numpy() / 3600.0
    fig, axes = subplots(
        nrow, ncol, figsize=(6.0 * ncol, PANEL_HEIGHT_IN * nrow + MARGIN_IN), sharex=True, squeeze=False
    )
    height = PANEL_HEIGHT_IN * nrow + MARGIN_IN
    fig.subplots_adjust(
        left=0.07, right=0.98, top=1.0 - 0.45 / height, bottom=0.5 / height, hspace=0.55, wspace=0.18
    )
    for k in range(nrow * ncol):
        ax = axes[k % nrow, k // nrow]
        if k >= n:
            ax.set_visible(False)
            continue
        ch = rows.iloc[k]
        ax.plot(hours, part[ch["name"]].to_numpy(), lw=0.5, color="tab:blue")
        for lim in (ch["alarm_low"], ch["alarm_high"]):
            if pd.notna(lim):
                ax.axhline(lim, color="tab:red", lw=0.8, ls="--")
        ax.text(0.005, 1.02, f"{ch['name']} ({ch['unit']})", transform=ax.transAxes, fontsize=7, va="bottom")
        ax.yaxis.set_major_locator(MaxNLocator(3))
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        ax.tick_params(labelsize=6)
        ax.grid(alpha=0.3)
    for c in range(ncol):
        axes[-1, c].set_xlabel("hours since log start", fontsize=7)
    fig.suptitle(f"subsystem: {subsystem} (every {step} s; red: alarm limits)", fontsize=9)
    fig.savefig(path, dpi=80, format="png")
