"""Building the reward spec (eq. 14-19's constants) from the training rows of the clean logs.

- the channels of the evaluation vector: one per safety concern, by its role in
  the clean channel table, confirmed (or not) by the SOM ranking;
- eq. 14's min-max normalisation: the training rows' range;
- the goal: the per-channel median of the safe training rows at the top of the
  concentration (``goal_quantile``, the source's), or of those whose trailing
  mean concentration lies near the one the discharge line can hold
  (``goal: holdable``, :mod:`pplc.reward.goal`);
- the safety thresholds: ``μ ± z σ`` of the training rows on the alarm side
  (:func:`gaussian_thresholds`), clamped to the alarm limits.

See :mod:`pplc.reward.spec` for the definitions.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pplc.channels import SAFETY_CONCERNS, ChannelTable
from pplc.io import UserInputError
from pplc.params import as_dict
from pplc.reward.goal import holdable_goal
from pplc.reward.spec import CONCERN_LABELS, RewardSpec


def gaussian_z(confidence: float) -> float:
    """``z`` with ``P(|N(0,1)| ≤ z) = confidence`` (two-sided, 1.96 at 0.95)."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    from statistics import NormalDist

    return float(NormalDist().inv_cdf((1 + confidence) / 2))


def gaussian_thresholds(mean, std, sides, confidence: float, alarm) -> tuple[np.ndarray, np.ndarray]:
    """Safety thresholds ``μ ± z σ`` on the alarm side, clamped to the alarm limits.

    ``alarm`` holds the limit on each concern's side (NaN: none). Returns the
    thresholds and a bool array of where the clamp applied.
    """
    mean, std, alarm = (np.asarray(a, dtype=float) for a in (mean, std, alarm))
    high = np.array([s == "high" for s in sides])
    z = gaussian_z(confidence)
    raw = np.where(high, mean + z * std, mean - z * std)
    beyond = np.where(high, raw > alarm, raw < alarm) & np.isfinite(alarm)
    return np.where(beyond, alarm, raw), beyond


def safety_channels(table: ChannelTable) -> dict[str, str]:
    """Concern -> channel from the channel table's roles; every concern needs one."""
    found = table.safety
    for concern in SAFETY_CONCERNS:
        if concern not in found:
            raise UserInputError(
                f"no channel has the safety concern '{concern}'", file=table.path, column="concern"
            )
    return found


def read_som_ranks(path) -> pd.DataFrame | None:
    """``som/contributions.csv`` indexed by channel (None without a SOM)."""
    if path is None:
        return None
    return pd.read_csv(path).set_index("channel")


def top_quantile_rows(y, safe, target: str, params, log=print) -> tuple[np.ndarray, dict]:
    """The source's goal rows: the safe rows with the target at or above its ``goal_quantile``.

    Too few safe ones (``min_goal_rows``): all rows at or above the quantile.
    Returns the rows and their ``goal_method`` entries.
    """
    q = float(params.goal_quantile)
    cut = float(np.quantile(y[safe], q)) if safe.any() else float(np.quantile(y, q))
    rows = safe & (y >= cut)
    basis = "safe rows with concentration at or above the quantile"
    if rows.sum() < params.min_goal_rows:
        cut = float(np.quantile(y, q))
        rows = y >= cut
        basis = "too few safe top rows: all rows with concentration at or above the quantile"
        log(f"reward: warning: {basis}")
    return rows, {
        "method": "top_quantile",
        "basis": basis,
        "target": target,
        "quantile": q,
        "target_cut": cut,
    }


def holdable_rows(
    train: pd.DataFrame, y, velocity_m_s, threshold_m_s, safe, source_rows, source: dict, params, log=print
) -> tuple[np.ndarray, dict]:
    """The holdable goal's rows (:mod:`pplc.reward.goal`) and their ``goal_method`` entries.

    Where the logs give no holdable limit below the source's goal, the rows and
    the basis stay the source's (``source_rows``, ``source``).
    """
    run = train["run"].to_numpy() if "run" in train.columns else np.zeros(len(train), dtype=np.int64)
    found = holdable_goal(
        y, velocity_m_s, run, safe, threshold_m_s, float(np.median(y[source_rows])), params, log
    )
    rows = found.pop("rows")
    all_rows = found.pop("all_rows")
    rule = {"margin_quantile": float(params.goal_margin_quantile), "min_r2": float(params.goal_min_r2)}
    method = {**source, "method": "holdable", **rule, **found}
    if rows is None:
        return source_rows, method
    w = found["window_s"]
    method["basis"] = (
        f"too few safe rows near the holdable concentration: all rows whose trailing {w}-s mean lies in "
        "the band"
        if all_rows
        else f"safe rows whose trailing {w}-s mean concentration lies in the band around the holdable one"
    )
    if all_rows:
        log(f"reward: warning: {method['basis']}")
    return rows, method


def build_spec(
    train: pd.DataFrame, table: ChannelTable, som: pd.DataFrame | None, params, log=print
) -> RewardSpec:
    """The reward spec from the training rows (physical units), with its provenance in ``meta``.

    ``params`` is the stage's :class:`~pplc.reward.stage.Params`.
    """
    target = table.target
    roles = safety_channels(table)
    concerns = list(SAFETY_CONCERNS)
    channels = [roles[c] for c in concerns]
    sides = [SAFETY_CONCERNS[c] for c in concerns]
    H = train[channels].to_numpy(dtype=float)
    lo, hi = H.min(axis=0), H.max(axis=0)
    mean, std = H.mean(axis=0), H.std(axis=0)

    alarm = np.array([table.alarm(ch, s) for ch, s in zip(channels, sides)])
    thr, clamped = gaussian_thresholds(mean, std, sides, params.confidence, alarm)
    gauss, _ = gaussian_thresholds(mean, std, sides, params.confidence, np.full(len(alarm), np.nan))

    # goal (eq. 16): the per-channel median of the safe rows at the top of the concentration, or near
    # the concentration the line can hold
    proto = RewardSpec(channels, concerns, sides, lo, hi, mean, thr, alarm)
    safe = ~proto.violations(H).any(axis=1)
    y = train[target].to_numpy(dtype=float)
    rows, goal_method = top_quantile_rows(y, safe, target, params, log)
    if params.goal == "holdable":
        v = concerns.index("velocity")
        rows, goal_method = holdable_rows(train, y, H[:, v], thr[v], safe, rows, goal_method, params, log)
    goal_method.update(n_rows=int(rows.sum()), n_safe_rows=int(safe.sum()), n_train=len(H))
    goal_method["statistic"] = "median per channel"
    if params.goal == "holdable":
        goal_method["goal_cv_pct"] = float(np.median(y[rows]))
    goal = np.median(H[rows], axis=0)
    spec = RewardSpec(
        channels, concerns, sides, lo, hi, goal, thr, alarm, float(params.safety_weight), params.tendency
    )

    n_som = len(som) if som is not None else 0
    per = []
    for i, (c, ch) in enumerate(zip(concerns, channels)):
        entry = {
            "concern": c,
            "label": CONCERN_LABELS[c],
            "channel": ch,
            "unit": table.unit(ch),
            "side": sides[i],
            "role": table.role_of(ch) or "safety",
            "role_source": "channels.csv",
            "som_rank": None,
            "som_contribution": None,
            "som_n_channels": n_som,
            "som_confirms": None,
            "min": lo[i],
            "max": hi[i],
            "mean": mean[i],
            "std": std[i],
            "gaussian_threshold": gauss[i],
            "alarm": None if not np.isfinite(alarm[i]) else alarm[i],
            "threshold": thr[i],
            "threshold_normalized": spec.threshold_normalized[i],
            "threshold_clamped_to_alarm": bool(clamped[i]),
            "goal": goal[i],
            "goal_normalized": spec.goal_normalized[i],
        }
        if som is not None and ch in som.index:
            contrib = float(som.loc[ch, "contribution"])
            entry["som_rank"] = int(som.loc[ch, "rank"])
            entry["som_contribution"] = contrib
            entry["som_confirms"] = bool(contrib >= params.som_confirm_share / n_som)
        why = f"role 'safety', concern '{c}' (channels.csv)"
        if entry["som_rank"] is not None:
            verdict = "confirms" if entry["som_confirms"] else "does not confirm"
            why += (
                f"; SOM rank {entry['som_rank']} of {n_som}, "
                f"contribution {entry['som_contribution']:.4f} ({verdict})"
            )
            if not entry["som_confirms"]:
                log(
                    f"reward: note: the SOM ranks {ch} ({c}) low "
                    f"({entry['som_rank']} of {n_som}); kept by its role"
                )
        elif som is not None:
            why += "; not among the SOM's channels"
        entry["why"] = why
        per.append(entry)

    spec.meta.update(
        {
            "target": target,
            "concentration": {
                "goal": (
                    f"density channel {channels[0]!r}, goal from the rows near the highest sustained "
                    f"{target!r} the discharge line can hold"
                    if params.goal == "holdable"
                    else f"density channel {channels[0]!r}, goal from the rows of highest {target!r}"
                ),
                "safety": f"density channel {channels[0]!r} (alarm_high {entry_alarm(per[0])})",
                "why": "density carries the alarm; it is affine in the volumetric concentration, "
                "so a high-density goal is a high-concentration goal",
            },
            "goal_method": goal_method,
            "threshold_method": {
                "kind": "central Gaussian confidence interval of the training rows, bound on the alarm side",
                "confidence": float(params.confidence),
                "z": gaussian_z(params.confidence),
                "formula": "mean + z*std (upper alarm), mean - z*std (lower alarm); "
                "clamped to the alarm limit",
            },
            "normalization": "min-max over the training rows (eq. 14)",
            "reward": {
                "eq15": "r = r_j + safety_weight * r_s",
                "eq16": "d = ||h_norm - goal_norm||_2",
                "eq17": (
                    "r_j = d_prev - d_next (signed: the source's eq. 17 without its loophole)"
                    if params.tendency == "signed"
                    else "r_j = 0 if d_next <= d_prev else -(d_next - d_prev)"
                ),
                "eq18": "r_s = 0 if h_next safe else -d_s",
                "eq19": "d_s = sqrt(sum over violated concerns of (h_norm - threshold_norm)^2); "
                "violated: above threshold for side 'high', below for side 'low'",
            },
            "per_concern": per,
            "som_top": (
                [
                    {"channel": str(n), "rank": int(r["rank"]), "contribution": float(r["contribution"])}
                    for n, r in som.head(5).iterrows()
                ]
                if som is not None
                else None
            ),
            "params": as_dict(params),
        }
    )
    return spec


def entry_alarm(entry: dict) -> str:
    return "none" if entry["alarm"] is None else f"{entry['alarm']:g}"
