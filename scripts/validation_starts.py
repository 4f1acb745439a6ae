"""Controllers on *validation starts*: plant starts on the training split of the logs, for design choices.

The evaluation's held-out starts lie on the test split and are run once, at
the end. A design choice (a goal, the guard, a setting) is tried here instead,
on ``--starts`` plant starts evenly spaced over the training split, each
``--horizon-s`` long, through the same code the evaluation uses
(:mod:`pplc.evaluate.plant`, :func:`pplc.evaluate.trajectory.measure`)::

    python scripts/validation_starts.py --results results \\
        --controllers operator,pi,pi+guard,td3:0,td3:0+guard --starts 8 --horizon-s 3600 --out val.csv

A controller is ``operator``, ``pi`` (``results/pi/controller.json``, else
fitted on the spot from the results' training logs and ``reward/spec.json``),
or ``ALGO:SEED`` (``agents/ALGO/seedSEED/policy.pt``); ``+guard`` wraps it in
the predictive guard (``results/forecast/model.json`` or ``--forecast``).
Prints the mean over starts per controller; ``--out`` writes one row per
(controller, start).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.io import UserInputError, read_json, write_csv
from pplc.sdae.estimator import SDAE

COLUMNS = ["production_m3_h", "violation_s_any", "violation_s_velocity", "violation_s_cutter_current",
           "violation_s_density", "violation_s_vacuum", "violation_s_pump_current", "blockages",
           "mean_setpoint_m_min"]  # fmt: skip


def validation_rows(setpoints: np.ndarray, train_fraction: float, n: int, horizon: int) -> list[int]:
    """``n`` plant seconds evenly over the training split, each the first dredging second of its stretch."""
    last = int(train_fraction * len(setpoints)) - horizon - 1
    if last <= 1200:
        raise UserInputError(f"the training split is too short for {horizon}-s validation rollouts")
    rows = []
    for r in np.linspace(1200, last, n).round().astype(int):
        ahead = np.flatnonzero(setpoints[r : min(r + 600, last)] > 0)
        rows.append(int(r + ahead[0]) if len(ahead) else int(r))
    return rows


def make_controller(name: str, results: Path, forecast, spec, warmup: int, names):
    """``(act(obs, t), controller or None)`` for one start, from the controller's name."""
    from pplc.controller.pi import PIController
    from pplc.controller.policy import Controller
    from pplc.controller.predictive import PredictiveGuard
    from pplc.evaluate import plant as P

    base, guarded = (name[: -len("+guard")], True) if name.endswith("+guard") else (name, False)

    if base == "operator":
        if guarded:
            raise UserInputError("the operator model is not a deployable controller: it cannot be guarded")
        return lambda start: (P.operator_controller(start), None)
    # loaded (or fitted) once; each start resets it, as the evaluation does
    if base == "pi":
        path = results / "pi/controller.json"
        ctrl = PIController.load(path) if path.is_file() else PIController.fit_results(results)
    else:
        algo, seed = base.split(":")
        ctrl = Controller.load(results, algo, int(seed))
    if guarded:
        ctrl = PredictiveGuard(ctrl, forecast, spec.threshold)
    return lambda start: (P.row_controller(ctrl, start, names, warmup), ctrl)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", type=Path, required=True)
    ap.add_argument("--controllers", default="operator,pi,pi+guard")
    ap.add_argument("--forecast", type=Path, help="line model (default RESULTS/forecast/model.json)")
    ap.add_argument("--starts", type=int, default=8)
    ap.add_argument("--horizon-s", type=int, default=3600)
    ap.add_argument("--warmup-s", type=int, default=30, help="rows a controller sees before it acts")
    ap.add_argument("--train-fraction", type=float, default=0.8)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)

    from pplc.controller.forecast import LineForecast
    from pplc.evaluate import plant as P
    from pplc.evaluate.trajectory import measure
    from pplc.plant.instruments import CHANNEL_NAMES
    from pplc.plant.params import PlantParams
    from pplc.reward.spec import RewardSpec

    R = args.results
    for rel in ("raw/logs.parquet", "raw/summary.json", "reward/spec.json"):
        if not (R / rel).is_file():
            raise UserInputError("not found", file=R / rel)
    spec = RewardSpec.load(R / "reward/spec.json")
    names = args.controllers.split(",")
    forecast = None
    if any(n.endswith("+guard") for n in names):
        path = args.forecast or R / "forecast/model.json"
        if not path.is_file():
            raise UserInputError("not found; it is written by the 'forecast' stage", file=path)
        forecast = LineForecast.from_dict(read_json(path))
    action = "swing_speed_setpoint_m_min"
    setpoints = pd.read_parquet(R / "raw/logs.parquet", columns=[action])[action].to_numpy()
    rows = validation_rows(setpoints, args.train_fraction, args.starts, args.horizon_s)
    params = PlantParams()
    history = max(args.warmup_s, forecast.history_s if forecast else 0)
    memory = SDAE.load(R / "sdae/model.pt").line_memory_  # a learned controller's line memory, primed
    history = max(history, memory.history_s if memory is not None else 0)
    t0 = time.perf_counter()
    plant, starts = P.replay(params, int(read_json(R / "raw/summary.json")["seed"]), rows, history)
    took = time.perf_counter() - t0
    print(f"replayed the plant to {len(starts)} validation starts ({took:.0f} s)", flush=True)
    max_sp = float(params.vessel.swing.max_speed_m_min)
    out = []
    for name in names:
        build = make_controller(name, R, forecast, spec, args.warmup_s, CHANNEL_NAMES)
        for st in starts:
            act, ctrl = build(st)
            before = getattr(ctrl, "seconds_acted", 0)  # the guard counts over its life: this start's share
            m = measure(P.run_controller(plant, st, act, args.horizon_s, max_sp, {"controller": name}), spec)
            acted = getattr(ctrl, "seconds_acted", 0) - before
            out.append({"controller": name, "start": st.row, "guard_s": acted, **m})
    frame = pd.DataFrame(out)
    print(frame.groupby("controller", sort=False)[[*COLUMNS, "guard_s"]].mean().round(1).to_string())
    if args.out:
        write_csv(args.out, frame)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UserInputError as exc:
        print(f"validation_starts: {exc}", file=sys.stderr)
        sys.exit(2)
