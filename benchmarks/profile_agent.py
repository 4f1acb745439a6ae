"""Where an agent's training step goes: torch operators grouped by the ``pplc`` function that called them.

    .venv/bin/python benchmarks/profile_agent.py --results results
    .venv/bin/python benchmarks/profile_agent.py --results results --algo ddpg --episodes 3 --top 40

Trains ``--algo`` (3 seeds, one thread, the paper's settings but ``--episodes``
episodes and a 500-step warm-up) against the learned env of ``--results`` under
``torch.profiler`` with Python stacks, then prints the top-level torch
operators (those no other torch operator called) by total CPU time, each with
the innermost ``pplc`` function that called it. This is how the NaN fills of
deterministic mode and the strided im2col copy were found
(docs/performance.md). The profiler slows everything down; read shares, not
absolute times.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import collections  # noqa: E402

import torch  # noqa: E402
from torch.profiler import ProfilerActivity, profile  # noqa: E402

from pplc.agents.train import train  # noqa: E402
from pplc.envs import LearnedDredgerVectorEnv, LearnedWorld  # noqa: E402
from pplc.envs.options import WorldOptions  # noqa: E402


def caller(event) -> str:
    """The innermost ``pplc`` frame above a profiler event (``?`` when none)."""
    frame = event.cpu_parent
    while frame is not None and "pplc/" not in frame.name:
        frame = frame.cpu_parent
    return frame.name.split("pplc/")[-1] if frame is not None else "?"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results", help="a results root with the learned world")
    ap.add_argument("--algo", default="td3", choices=("td3", "ddpg"))
    ap.add_argument("--episodes", type=int, default=2, help="episodes of 500 steps (the first is warm-up)")
    ap.add_argument("--top", type=int, default=30, help="rows to print")
    args = ap.parse_args(argv)

    torch.set_num_threads(1)
    world = LearnedWorld.from_results(args.results, bounded=WorldOptions().bounded)  # the study's world
    envs = LearnedDredgerVectorEnv(3, world=world, horizon=500)
    params = {"episodes": args.episodes, "episode_steps": 500, "warmup_steps": 500, "checkpoint_every": 10**6}
    with profile(activities=[ProfilerActivity.CPU], with_stack=True) as prof:
        train(envs, params, args.algo, [0, 1, 2], log=None)

    calls, micros = collections.Counter(), collections.Counter()
    for e in prof.events():
        if not e.name.startswith("aten::"):
            continue
        if e.cpu_parent is not None and e.cpu_parent.name.startswith("aten::"):
            continue  # called by another operator: counted in its caller's total
        key = (e.name, caller(e))
        calls[key] += 1
        micros[key] += e.cpu_time_total
    total = sum(micros.values())
    steps = args.episodes * 500
    print(f"{args.algo}: {steps} steps of 3 seeds, top-level torch operators {total / 1e6:.2f} s CPU")
    print(f"{'share':>6} {'µs/step':>8} {'calls/step':>10}  operator  <- pplc caller")
    for key, us in micros.most_common(args.top):
        print(f"{us / total:6.1%} {us / steps:8.1f} {calls[key] / steps:10.1f}  {key[0]}  <- {key[1]}")


if __name__ == "__main__":
    main()
