"""Per-row cost of the deployable controllers (pplc.controller) on raw log rows, one thread.

Run on a results root of a full run (a trained policy, the PI fit):

    .venv/bin/python benchmarks/bench_controller.py --results results
    .venv/bin/python benchmarks/bench_controller.py --results results --rows 5000 --algo ddpg

Feeds the first ``--rows`` rows of ``raw/logs.parquet`` (the embedded
dredger's raw logs: sensor faults included) to the TD3 (or ``--algo``)
controller and the PI controller, on the fast path (``act_array``) and
through a dict per row (``act``), and prints microseconds per row and the
share of rows per reason. The evaluation calls ``act_array`` once per plant
second for each policy (20 starts × 3,600 s per policy). Timings on a shared
machine vary by tens of percent: compare numbers of one invocation only.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import collections  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def measure(ctrl, names, values, t, fast: bool) -> tuple[float, collections.Counter]:
    ctrl.set_channel_names(names)
    ctrl.reset()
    reasons = collections.Counter()
    t0 = time.perf_counter()
    for i in range(len(values)):
        if fast:
            _, why = ctrl.act_array(values[i], t[i])
        else:
            _, why = ctrl.act(dict(zip(names, values[i].tolist())) | {"timestamp": t[i]})
        reasons[why.split(" ")[0].rstrip(":")] += 1
    return (time.perf_counter() - t0) / len(values) * 1e6, reasons


def main() -> None:
    import torch

    from pplc.controller import Controller, PIController

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--rows", type=int, default=3000)
    ap.add_argument("--algo", default="td3")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    raw = pd.read_parquet(args.results / "raw" / "logs.parquet").head(args.rows)
    names = [c for c in raw.columns if c != "timestamp"]
    values = raw[names].to_numpy(dtype=np.float64)
    t = ((raw["timestamp"] - raw["timestamp"].iloc[0]) / pd.Timedelta(seconds=1)).to_numpy(dtype=float)
    pi_path = args.results / "pi" / "controller.json"
    ctrls = {
        f"{args.algo} seed {args.seed}": Controller.load(args.results, args.algo, args.seed),
        "pi": PIController.load(pi_path),
    }
    print(f"{len(values)} raw rows of {args.results / 'raw' / 'logs.parquet'}, {len(names)} channels")
    for label, ctrl in ctrls.items():
        for fast in (True, False):
            us, reasons = measure(ctrl, names, values, t, fast)
            share = ", ".join(f"{k} {v / len(values):.1%}" for k, v in reasons.most_common())
            print(f"{label:>12} {'act_array' if fast else 'act (dict)':>10}: {us:7.1f} µs/row | {share}")


if __name__ == "__main__":
    main()
