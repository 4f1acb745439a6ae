"""Speed and 12 h statistics of the embedded dredger (pplc.plant).

Run on one core:

    .venv/bin/python benchmarks/bench_plant.py            # seeds 0-3
    .venv/bin/python benchmarks/bench_plant.py --seeds 0-7 --json bench.json

Measures (against the plant's speed targets): 12 h of logs in under 30 s on one core; the
environment at more than 2,000 steps per second. Then the 12 h statistics
per seed: alarm episodes per concern, blockages, stepping stops, anchor moves,
normal-range shares and the Cv distribution.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from pplc.channels import SAFETY_CONCERNS  # noqa: E402
from pplc.plant import CSDPlantEnv, run_simulation, simulate_logs, summarize  # noqa: E402

TARGET_12H_S = 30.0
TARGET_STEPS_S = 2000.0


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += list(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def bench_logs(hours: float) -> float:
    simulate_logs(0.01, 0)  # compile / load the numba cache first
    t0 = time.perf_counter()
    logs, _ = simulate_logs(hours, 0)
    dt = time.perf_counter() - t0
    assert len(logs) == round(hours * 3600)
    return dt


def bench_env(steps: int, horizon: int) -> tuple[float, float]:
    """(steps/s with resets every ``horizon`` steps, reset time in ms)."""
    env = CSDPlantEnv(horizon=horizon)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(0.0, 25.0, size=(steps, 1)).astype(np.float32)
    resets = 0
    reset_s = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, term, trunc, _ = env.step(actions[k])
        if term or trunc:
            r0 = time.perf_counter()
            env.reset(seed=k)
            reset_s += time.perf_counter() - r0
            resets += 1
    dt = time.perf_counter() - t0
    return steps / dt, 1000.0 * reset_s / max(resets, 1)


STAT_KEYS = (
    *(f"alarm_episodes_{c}" for c in SAFETY_CONCERNS),
    "alarm_episodes_total",
    "blockages",
    "stepping_stops",
    "anchor_moves",
    "attention_lapses",
    "swings",
    "share_dredging",
    "cv_p10_pct",
    "cv_p50_pct",
    "cv_p90_pct",
    "share_cv_10_20",
    "cv_oscillation_period_s",
    "share_normal_velocity",
    "share_normal_density_dredging",
    "share_normal_vacuum_dredging",
    "share_normal_swing_speed_dredging",
    "share_normal_insitu_production_dredging",
    "share_normal_pump_current_dredging",
    "share_normal_cutter_current_dredging",
    "production_total_m3",
    "mass_balance_rel_error",
    "nan_share",
    "operator_aggressiveness",
    "operator_attention",
    "seconds_simulate",
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=12.0)
    ap.add_argument("--seeds", default="0-3", help="seeds for the 12 h statistics, e.g. 0-7 or 0,3,5")
    ap.add_argument("--env-steps", type=int, default=20_000)
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args()

    t_logs = bench_logs(args.hours)
    print(f"simulate_logs({args.hours:g} h): {t_logs:.2f} s wall (target < {TARGET_12H_S:.0f} s)")
    sps, reset_ms = bench_env(args.env_steps, 500)
    sps_long, _ = bench_env(args.env_steps, args.env_steps + 1)
    print(f"CSDPlantEnv: {sps:,.0f} steps/s with a reset every 500 steps (reset {reset_ms:.1f} ms), "
          f"{sps_long:,.0f} steps/s without resets (target > {TARGET_STEPS_S:,.0f})")  # fmt: skip

    seeds = _seeds(args.seeds)
    stats = {}
    for seed in seeds:
        stats[seed] = summarize(run_simulation(args.hours, seed))
    print(f"\n{args.hours:g} h statistics with the default operator (rows: measure, columns: seeds)")
    print(f"{'':42s}" + "".join(f"{s:>10d}" for s in seeds))
    for key in STAT_KEYS:
        vals = [stats[s][key] for s in seeds]
        print(f"{key:42s}" + "".join(f"{v:10.4g}" for v in vals))
    all_five = [s for s in seeds if all(stats[s][f"alarm_episodes_{c}"] >= 1 for c in SAFETY_CONCERNS)]
    print(
        f"\nseeds with every one of the five alarms at least once: {all_five} ({len(all_five)}/{len(seeds)})"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "simulate_12h_s": t_logs,
                    "env_steps_per_s": sps,
                    "env_steps_per_s_no_reset": sps_long,
                    "env_reset_ms": reset_ms,
                    "stats": stats,
                },
                f,
                indent=1,
            )


if __name__ == "__main__":
    main()
