"""Is the plant fair? The operator against a constant setpoint, from the same log states.

The issue "A fair plant first": on a plant that imposes no procedure stops,
a controller that simply never stops gains the operator's stop time for
free. This repeats that measurement:

    .venv/bin/python benchmarks/bench_fairness.py            # seed 0, 12 h, 6 starts, 30 min
    .venv/bin/python benchmarks/bench_fairness.py --speed 12 --starts 4

The 12 h log of the plant seed is replayed once on ``CSDPlantEnv`` (with the
log's sensor faults, so the replay is the log); at each start row (evenly
spread over the last 20 % of the shift, moved on to a row where the operator
is dredging) the plant is snapshot with a deep copy of the operator. From each
start, (a) the operator continues and (b) a constant setpoint holds, for
``--horizon`` seconds each, on the same disturbances. Printed per controller:
solids production (m³/h, mean of ``info["production_m3_h"]``), the share of
time swinging, production per hour of swinging, the seconds of forced stops
(where the plant has a procedure) and the alarm seconds per concern.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from pplc.channels import SAFETY_CONCERNS  # noqa: E402
from pplc.plant import CSDPlantEnv  # noqa: E402
from pplc.plant.physics import Y  # noqa: E402

LAST_SHARE = 0.2  # starts lie in the last 20 % of the shift


def start_rows(rows: int, horizon: int, n: int) -> list[int]:
    """``n`` candidate rows evenly spread over the last LAST_SHARE of the shift, each leaving a horizon."""
    lo, hi = int(rows * (1.0 - LAST_SHARE)), rows - horizon - 1
    return [int(t) for t in np.linspace(lo, hi, n + 2)[1:-1]]


def replay(env: CSDPlantEnv, seed: int, rows: int, candidates: list[int]) -> list[tuple[int, dict, object]]:
    """Replay the log; snapshot plant + operator at each candidate (moved on to dredging rows)."""
    env.reset(options={"log_seed": seed, "start_s": 0})
    plant, op = env.unwrapped.plant, env.unwrapped.operator
    plant.sensor_faults = True  # the log's displays, so the replay is the log
    obs = plant.observation
    todo, out = sorted(candidates), []
    for t in range(rows):
        if todo and t >= todo[0]:
            dredging = plant.setpoint_m_min > 0.0 and plant.y[Y.SWING_SPEED_M_MIN] > 0.0
            if dredging and getattr(plant, "forced_stop", "") == "":
                out.append((t, plant.snapshot(), copy.deepcopy(op)))
                todo.pop(0)
        if not todo:
            break
        obs = plant.step(op.act(obs, t)[0])
    return out


def run_from(env: CSDPlantEnv, snap: dict, op, t0: int, horizon: int, speed: float | None) -> dict:
    """One controller from a snapshot: the operator (``speed`` None) or a constant setpoint."""
    plant = env.unwrapped.plant
    plant.restore(snap)
    plant.sensor_faults = env.unwrapped.sensor_faults
    op = copy.deepcopy(op)
    obs = plant.observation.astype(np.float32)
    prod, swinging, forced, blocked = [], [], 0, 0
    alarms = dict.fromkeys(SAFETY_CONCERNS, 0)
    for k in range(horizon):
        a = op.act(obs, t0 + k) if speed is None else np.array([speed], np.float32)
        obs, _, _, _, info = env.step(a)  # keep going after a blockage: the plant flushes it
        prod.append(info["production_m3_h"])
        swinging.append(info.get("swinging", plant.y[Y.SWING_SPEED_M_MIN] > 0.0))
        forced += bool(info.get("forced_stop", ""))
        blocked += bool(info["blockage"])
        for c, on in info["alarms"].items():
            alarms[c] += bool(on)
    share = float(np.mean(swinging))
    mean = float(np.mean(prod))
    return {
        "production_m3_h": mean,
        "share_swinging": share,
        "production_per_swing_h_m3": mean / share if share > 0 else float("nan"),
        "forced_stop_s": forced,
        "blocked_s": blocked,
        "alarm_s": alarms,
    }


def _mean(runs: list[dict], key: str) -> float:
    return float(np.mean([r[key] for r in runs]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hours", type=float, default=12.0)
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--horizon", type=int, default=1800, help="seconds per run")
    ap.add_argument("--speed", type=float, default=14.0, help="the constant setpoint, m/min")
    args = ap.parse_args()

    t_wall = time.perf_counter()
    rows = int(round(args.hours * 3600))
    env = CSDPlantEnv(horizon=args.horizon)
    starts = replay(env, args.seed, rows, start_rows(rows, args.horizon, args.starts))
    results = {"operator": [], f"constant {args.speed:g} m/min": []}
    for t0, snap, op in starts:
        results["operator"].append(run_from(env, snap, op, t0, args.horizon, None))
        results[f"constant {args.speed:g} m/min"].append(
            run_from(env, snap, op, t0, args.horizon, args.speed)
        )

    print(f"plant seed {args.seed}, {args.hours:g} h log, starts {[t for t, _, _ in starts]}, "
          f"{args.horizon} s each")  # fmt: skip
    head = f"{'controller':22s}{'m3/h':>9s}{'swinging':>10s}{'m3/swing-h':>12s}"
    head += f"{'forced s':>10s}{'blocked s':>10s}"
    print(head + "".join(f"{c[:12]:>14s}" for c in SAFETY_CONCERNS))
    for name, runs in results.items():
        alarm = {c: sum(r["alarm_s"][c] for r in runs) for c in SAFETY_CONCERNS}
        print(
            f"{name:22s}{_mean(runs, 'production_m3_h'):9.1f}{_mean(runs, 'share_swinging'):10.3f}"
            f"{_mean(runs, 'production_m3_h') / _mean(runs, 'share_swinging'):12.1f}"
            f"{sum(r['forced_stop_s'] for r in runs):10d}{sum(r['blocked_s'] for r in runs):10d}"
            + "".join(f"{alarm[c]:14d}" for c in SAFETY_CONCERNS)
        )
    op_runs, c_runs = results.values()
    gain = _mean(c_runs, "production_m3_h") / _mean(op_runs, "production_m3_h") - 1.0
    per = (_mean(c_runs, "production_m3_h") / _mean(c_runs, "share_swinging")) / (
        _mean(op_runs, "production_m3_h") / _mean(op_runs, "share_swinging")
    ) - 1.0
    print(f"\nconstant over operator: solids {100 * gain:+.1f} %, per hour of swinging {100 * per:+.1f} %")
    print(f"({time.perf_counter() - t_wall:.1f} s wall)")


if __name__ == "__main__":
    main()
