"""Scores of a trained dynamics model on held-out windows: Table 2, rollouts, ensemble spread."""

from __future__ import annotations

import numpy as np

from pplc.dynamics.data import WindowData, rollout_starts
from pplc.dynamics.model import DynamicsModel
from pplc.dynamics.train import accuracy
from pplc.metrics import METRIC_NAMES, per_column, regression_metrics


def metric_block(true: np.ndarray, pred: np.ndarray) -> dict:
    """Eq. 25-28 averaged over columns, as plain floats."""
    return {k: float(v) for k, v in regression_metrics(true, pred).items()}


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr

    if len(x) < 3 or np.std(x) == 0 or np.std(y) == 0:
        return float("nan")
    return float(spearmanr(x, y).statistic)


class Decoder:
    """Codes → physical channels through the SDAE; averages in units of the decoded training std."""

    def __init__(self, sdae, train_codes: np.ndarray):
        self.sdae = sdae
        self.channels = list(getattr(sdae, "channels_", []))
        y = sdae.decode(train_codes)
        if not self.channels:
            self.channels = [f"x{i}" for i in range(y.shape[1])]
        s = y.std(axis=0)
        self.scale = np.where(s > 0, s, 1.0)

    def block(
        self, true_codes: np.ndarray, pred_codes: np.ndarray, last_codes=None, per_channel=True
    ) -> dict:
        yt, yp = self.sdae.decode(true_codes), self.sdae.decode(pred_codes)
        out = metric_block(yt / self.scale, yp / self.scale)
        if last_codes is not None:
            out["persistence"] = metric_block(yt / self.scale, self.sdae.decode(last_codes) / self.scale)
        if per_channel:
            pc = per_column(yt, yp)
            out["channels"] = {
                c: {k: float(pc[k][i]) for k in METRIC_NAMES} for i, c in enumerate(self.channels)
            }
        return out


PHYSICAL_DEFINITION = (
    "predicted and true codes decoded through the SDAE; mae/rmse/r2/evs: mean over channels of eq. 25-28 "
    "on the decoded channels divided by the decoded training channels' std; channels: eq. 25-28 per "
    "channel in physical units"
)


def one_step(
    model: DynamicsModel, data: WindowData, tol: float, decoder: Decoder | None
) -> tuple[dict, dict, np.ndarray]:
    """Held-out one-step scores (Table 2) and the ensemble-spread relation; (scores, uncertainty, mean).

    ``mean``: the ensemble mean's prediction for every held-out window (``data.test``), what
    :func:`limits` judges at one step.
    """
    te = data.test
    last, true = data.codes[te], data.codes[te + 1]
    members = model.predict_members(data.histories(te), data.actions[te])  # (K, n, D)
    mean = members.mean(0)
    code_std = data.stats["code_std"]
    out = metric_block(true, mean)
    pc = per_column(true, mean)
    out["per_code"] = {c: {k: float(pc[k][i]) for k in METRIC_NAMES} for i, c in enumerate(data.code_columns)}
    out["delta"] = metric_block(true - last, mean - last)
    out["persistence"] = metric_block(true, last)
    out["accuracy"] = {
        "value": accuracy(mean, true, code_std, tol),
        "persistence": accuracy(last, true, code_std, tol),
        "tolerance": tol,
        "definition": (
            f"share of held-out one-step predictions (ensemble mean) whose every code element is within "
            f"±{tol:g} training standard deviations of that element of the truth"
        ),
    }
    K = members.shape[0]
    if K > 1:
        out["members"] = [metric_block(true, p) for p in members]
    if decoder is not None:
        out["physical"] = {**decoder.block(true, mean, last), "definition": PHYSICAL_DEFINITION}
    if K > 1:
        std = members.std(0, ddof=1)
        unc = {"ensemble": K, **spread_vs_error(std, mean - true, code_std, data.code_columns)}
        # the same histories with an action outside the training range: the spread should grow
        low, high = model.action_low, model.action_high
        beyond = np.full(len(te), high + 0.5 * (high - low))
        std_ood = model.predict_members(data.histories(te), beyond).std(0, ddof=1)
        unc["ood_action_std_ratio"] = float(np.mean(std_ood / code_std) / np.mean(std / code_std))
        unc["ood_action_definition"] = (
            "mean spread with every action set to action_high + 0.5 (action_high - action_low), over the "
            "mean spread with the logged actions, same held-out histories"
        )
    else:
        std = np.zeros_like(mean)
        unc = {"ensemble": 1, "note": "K = 1 (no ensemble): the spread is zero, nothing to relate"}
    total = np.sqrt(std**2 + model.residual_std**2)
    err = np.abs(mean - true)
    unc["with_residual"] = {
        "definition": (
            "std = sqrt(spread² + residual_std²), residual_std the per-element RMS error of the ensemble "
            "mean on training windows (DynamicsModel.predict(..., with_residual=True))"
        ),
        "residual_std": {c: float(v) for c, v in zip(data.code_columns, model.residual_std)},
        "spearman_pooled": _spearman((total / code_std).ravel(), (err / code_std).ravel()),
        "within_1sigma": float(np.mean(err <= total)),
        "within_2sigma": float(np.mean(err <= 2 * total)),
        "median_abs_z": float(np.median(err / np.maximum(total, 1e-12))),
    }
    return out, unc, mean


def spread_vs_error(std: np.ndarray, err: np.ndarray, code_std: np.ndarray, columns) -> dict:
    """How the ensemble spread (n, D) relates to the error of the ensemble mean (n, D)."""
    zs, ze = std / code_std, np.abs(err) / code_std
    s, e = zs.mean(1), ze.mean(1)  # per sample: mean over the code's elements, in training stds
    edges = np.quantile(s, np.linspace(0, 1, 6))
    q = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, 4)
    quintiles = [
        {
            "mean_std": float(s[q == i].mean()),
            "mean_abs_error": float(e[q == i].mean()),
            "n": int((q == i).sum()),
        }
        for i in range(5)
        if np.any(q == i)
    ]
    return {
        "definition": (
            "std: standard deviation (ddof 1) of the K members' one-step predictions; error: ensemble mean "
            "minus truth; per held-out window and code. spearman_pooled: over all (window, code) pairs, both "
            "divided by the code's training std; spearman_per_sample: of the per-window means over codes; "
            "within_1sigma/2sigma: share of |error| <= 1/2 std (a Gaussian would give 0.683/0.954); "
            "median_abs_z: median of |error|/std (0.674 if calibrated); by_std_quintile: mean |error| per "
            "quintile of the spread"
        ),
        "spearman_pooled": _spearman(zs.ravel(), ze.ravel()),
        "spearman_per_sample": _spearman(s, e),
        "spearman_per_code": {c: _spearman(std[:, i], np.abs(err[:, i])) for i, c in enumerate(columns)},
        "within_1sigma": float(np.mean(np.abs(err) <= std)),
        "within_2sigma": float(np.mean(np.abs(err) <= 2 * std)),
        "median_abs_z": float(np.median(np.abs(err) / np.maximum(std, 1e-12))),
        "mean_std_over_rmse": float(np.mean(std) / np.sqrt(np.mean(err**2))),
        "by_std_quintile": quintiles,
    }


ROLLOUT_DEFINITION = (
    "from n_starts evenly spaced held-out rows t0 (history and horizon inside one segment and the held-out "
    "part), the ensemble mean is fed back with the logged actions; scores compare the prediction h steps "
    "ahead with the codes at t0+h (eq. 25-28 over the starts); persistence holds the code at t0; spread_*: "
    "the members' spread at step h against the error at step h"
)


def rollouts(
    model: DynamicsModel, data: WindowData, horizons, n_starts: int, decoder: Decoder | None, log=None
) -> dict:
    """Open-loop rollout scores per horizon, keyed by ``str(h)``."""
    out: dict = {}
    code_std = data.stats["code_std"]
    for h in horizons:
        t0 = rollout_starts(data.frame, data.window, int(h), n_starts)
        if len(t0) < 3:
            if log is not None:
                log(
                    f"dynamics: too little held-out data in one segment for {h}-step rollouts "
                    f"({len(t0)} starts)"
                )
            out[str(h)] = {"n_starts": int(len(t0))}
            continue
        acts = data.actions[t0[:, None] + np.arange(h)[None, :]]
        traj, spread = model.rollout(data.histories(t0), acts)
        pred, true, last = traj[:, -1], data.codes[t0 + h], data.codes[t0]
        r = metric_block(true, pred)
        r["persistence"] = metric_block(true, last)
        if decoder is not None:
            p = decoder.block(true, pred, last)
            p["channels"] = {c: {"r2": v["r2"]} for c, v in p["channels"].items()}
            r["physical"] = p
        r["n_starts"] = int(len(t0))
        if model.ensemble_size > 1:
            err = np.abs(pred - true)
            r["spread_spearman_per_start"] = _spearman(
                (spread[:, -1] / code_std).mean(1), (err / code_std).mean(1)
            )
            r["spread_within_1sigma"] = float(np.mean(err <= spread[:, -1]))
        out[str(h)] = r
    out["definition"] = ROLLOUT_DEFINITION
    return out


LIMITS_DEFINITION = (
    "held-out rows: the logged safety channels against the same rows seen by the learned world, each judged "
    "by the reward's thresholds (pplc.reward.fidelity): 'decoded' the true codes decoded (the SDAE's "
    "ceiling), 'one_step' the ensemble mean's one-step prediction decoded, 'rollout_<h>' the prediction h "
    "steps ahead, fed back with the logged actions from evenly spaced held-out starts, decoded; two "
    "references for the one-step view: 'one_step_persistence' the code of the second before decoded "
    "(a model that predicts no change), 'logged_persistence' the logged channels of the second before "
    "(how far the logs' own second-to-second flicker across the thresholds lets one second foretell the "
    "next)"
)


def limits(
    model: DynamicsModel,
    data: WindowData,
    sdae,
    spec,
    logged: np.ndarray,
    horizons,
    n_starts: int,
    one_step_mean: np.ndarray,
) -> dict:
    """Violation recall and precision of the learned world, per concern (:func:`limit_fidelity`).

    ``logged`` (len(data.frame), 5): the logged safety channels of every codes
    row (NaN where the logs hold none), in ``spec.channels`` order. Rows
    without every logged channel are left out. ``one_step_mean``: the ensemble mean
    for the held-out windows, as :func:`one_step` returns it.
    """
    from pplc.reward.fidelity import limit_fidelity

    idx = [sdae.channels_.index(c) for c in spec.channels]
    te = data.test
    out: dict = {"definition": LIMITS_DEFINITION, "channels": list(spec.channels)}

    def judge(rows, pred_codes):
        keep = np.isfinite(logged[rows]).all(1)
        seen = sdae.decode(pred_codes[keep])[:, idx]
        return limit_fidelity(spec, logged[rows][keep], seen)

    out["decoded"] = judge(te + 1, data.codes[te + 1])
    out["one_step"] = judge(te + 1, one_step_mean)  # predicted once, by one_step
    out["one_step_persistence"] = judge(te + 1, data.codes[te])
    # the logs themselves, one second late: measurement noise makes violation-seconds flicker, which no
    # forecast of the state can foretell; rows need both seconds logged
    both = np.isfinite(logged[te]).all(1) & np.isfinite(logged[te + 1]).all(1)
    out["logged_persistence"] = limit_fidelity(spec, logged[te + 1][both], logged[te][both])
    for h in horizons:
        t0 = rollout_starts(data.frame, data.window, int(h), n_starts)
        if len(t0) < 3:
            continue
        traj, _ = model.rollout(data.histories(t0), data.actions[t0[:, None] + np.arange(h)[None, :]])
        out[f"rollout_{h}"] = judge(t0 + h, traj[:, -1])
        out[f"rollout_{h}"]["n_starts"] = int(len(t0))
    return out
