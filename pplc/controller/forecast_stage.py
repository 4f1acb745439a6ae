"""The ``forecast`` stage: the predictive guard's line model, fitted and calibrated on the training split.

Inputs: ingest's clean logs, its channel table (the target and action roles)
and the reward spec (its safety channels, their sides). The training rows are
cut in time: the first ``1 - calibration_share`` fit the line model
(:meth:`pplc.controller.forecast.LineForecast.fit`); the rest calibrate its
margins and choose the (channel, lead) pairs the guard checks
(:meth:`~pplc.controller.forecast.LineForecast.calibrate`). The test split
only measures it. Writes ``forecast/model.json`` and ``forecast/metrics.json``.
Nothing here uses the plant: a vessel's own logs fit it the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pplc.io import UserInputError, write_json
from pplc.params import param
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, Input, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """The line model of the predictive guard (beyond the source)."""

    memory_candidates_s: tuple[int, ...] = param(
        (60, 120, 240, 360, 480, 600, 900),
        "Trailing windows (s) tried for the line's memory; the one that best explains the velocity is kept.",
        minimum=2,
    )
    leads_s: tuple[int, ...] = param((30, 60, 120, 180, 300), "Seconds ahead the guard looks.", minimum=1)
    coverage: float = param(
        0.95,
        "Share of the calibration rows whose unsafe-side error the margin covers (split conformal).",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )
    min_r2: float = param(
        0.5, "The guard checks a (channel, lead) whose calibration R² is at least this.", maximum=1
    )
    calibration_share: float = param(
        0.25,
        "The last share of the training rows, held back to calibrate.",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )
    yield_window_s: int = param(120, "Trailing window (s) of the soil's yield (Cv per m/min).", minimum=2)
    mix_s: float = param(
        15.0, "Lag (s) of the fresh concentration after a setpoint change.", exclusive_minimum=0
    )
    bias_window_s: int = param(30, "Trailing window (s) of the residual carried forward.", minimum=1)


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    import numpy as np

    from pplc.channels import read_channel_table
    from pplc.controller.forecast import CalibrationTooShort, LineForecast
    from pplc.reward.spec import RewardSpec
    from pplc.runs import read_clean_logs

    p, outdir = params, Path(outdir)
    logs = read_clean_logs(inputs["logs"])
    spec = RewardSpec.load(inputs["reward"])
    table = read_channel_table(inputs["channels"])
    target, action = table.target, table.action
    for col in (target, action, *spec.channels):
        if col not in logs.columns:
            raise UserInputError("column not found", file=inputs["logs"], column=col)
    train = logs[logs["split"].to_numpy() == "train"]
    cut = int(len(train) * (1.0 - p.calibration_share))
    fit_rows, cal_rows = train.iloc[:cut], train.iloc[cut:]
    try:
        model = LineForecast.fit(
            fit_rows, spec.channels, spec.concerns, spec.sides, target, action,
            memory_candidates_s=p.memory_candidates_s, leads_s=p.leads_s, yield_window_s=p.yield_window_s,
            mix_s=p.mix_s, bias_window_s=p.bias_window_s, coverage=p.coverage,
        ).calibrate(cal_rows, min_r2=p.min_r2)  # fmt: skip
    except CalibrationTooShort as exc:
        hint = "give longer logs, a larger forecast.calibration_share or shorter forecast.leads_s"
        raise UserInputError(f"{exc}; {hint}", file=inputs["logs"]) from None
    except ValueError as exc:
        raise UserInputError(str(exc), file=inputs["logs"]) from None
    test = logs[logs["split"].to_numpy() == "test"]
    held_out = model.score(test, every=1) if len(test) > model.memory_s + max(model.leads_s) else {}
    write_json(outdir / "model.json", model.to_dict())
    checked = [
        f"{c} {lead} s"
        for k, c in enumerate(model.concerns)
        for j, lead in enumerate(model.leads_s)
        if model.checked[k, j]
    ]
    iv = list(model.concerns).index("velocity")
    metrics = {
        "memory_s": float(model.memory_s),
        "memory_r2": float(model.meta["memory_r2"][model.memory_s]),
        "yield_cv_per_m_min": model.yield_default,
        "checked_pairs": float(len(checked)),
        **{f"margin_velocity_{lead}s": float(model.margin[iv, j]) for j, lead in enumerate(model.leads_s)},
        **{f"test_{k}": float(v) for k, v in held_out.items() if np.isfinite(v)},
    }
    write_json(outdir / "metrics.json", {"checked": checked, **metrics, "test": held_out})
    log(
        f"forecast: the line's memory {model.memory_s} s (velocity R² {metrics['memory_r2']:.3f}); "
        f"yield {model.yield_default:.3g} % Cv per m/min; checks {', '.join(checked) or 'nothing'}"
    )
    if held_out:
        r2 = ", ".join(f"{lead} s {held_out[f'r2_velocity_{lead}s']:.2f}" for lead in model.leads_s)
        cov = ", ".join(f"{lead} s {held_out[f'covered_velocity_{lead}s']:.2f}" for lead in model.leads_s)
        log(f"forecast: held out, velocity R² {r2}; covered by the margin {cov}")
    return StageResult(metrics=metrics, artifacts=[outdir / "model.json", outdir / "metrics.json"])


STAGE = Stage(
    name="forecast",
    help="fit the predictive guard's line model on the training split (beyond the source)",
    inputs={
        "logs": CLEAN_LOGS,
        "channels": CHANNEL_TABLE,
        "reward": Input("reward's spec.json (the safety channels and thresholds)"),
    },
    params=Params,
    run=run,
)
