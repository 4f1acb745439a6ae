"""Speed of learning control against the learned dredger: stable-baselines3's TD3 against ours, one thread.

    .venv/bin/python benchmarks/bench_agents.py --results results
    .venv/bin/python benchmarks/bench_agents.py --results results --steps 6000 --json bench_agents.json

All on the same learned env (``pplc.envs``, built from ``--results``), networks
(64, 64), batch 32, ``torch.set_num_threads(1)``, every step an env step and
one update (after a short warm-up of random actions that is not timed):

1. stable-baselines3's TD3 (``train_freq=1``, ``gradient_steps=1``,
   ``policy_delay=5``, ``learning_starts`` = the warm-up): env steps + updates
   per second;
2. ours, the same algorithm (PER and the softmax target off), one seed;
   the target: at least 3x SB3;
3. ours, the full variant (PER + softmax target, M = 10), three seeds in one
   job: seed-steps per second; the target: at least 2,000.

Each is timed over its whole run, the same short warm-up (500 random steps
without updates) included for all three; with the default 4,500 steps per
learner the warm-up is a ninth of them. Machines are shared: compare the
numbers of one invocation only.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

from pplc.agents.train import train  # noqa: E402
from pplc.envs import LearnedDredgerEnv, LearnedDredgerVectorEnv, LearnedWorld  # noqa: E402
from pplc.envs.options import WorldOptions  # noqa: E402

WARMUP = 500
TARGET_RATIO, TARGET_SEED_STEPS = 3.0, 2000.0


def bench_sb3(world: LearnedWorld, steps: int) -> float:
    """SB3 TD3: env steps (each with one update after the warm-up) per second."""
    from stable_baselines3 import TD3

    env = LearnedDredgerEnv(world=world, horizon=500)
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=100_000,
        learning_starts=WARMUP,
        batch_size=32,
        tau=0.001,
        gamma=0.99,
        train_freq=1,
        gradient_steps=1,
        policy_delay=5,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
        device="cpu",
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=WARMUP + steps)
    return (WARMUP + steps) / (time.perf_counter() - t0)


def bench_ours(world: LearnedWorld, seeds: list[int], steps: int, **switches) -> float:
    """Ours: seed-steps (env step + update, every seed) per second, the trainer's own count."""
    episode_steps = 500
    episodes = max(2, -(-(WARMUP + steps) // episode_steps))  # whole episodes: WARMUP + steps rounded up
    envs = LearnedDredgerVectorEnv(len(seeds), world=world, horizon=episode_steps)
    params = {
        "episodes": episodes,
        "episode_steps": episode_steps,
        "warmup_steps": WARMUP,
        "checkpoint_every": 10_000,
        "log_every": 10_000,
        **switches,
    }
    result = train(envs, params, "td3", seeds, log=None)
    return float(result.counters["seed_steps_per_s"])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default="results", help="results root of a full run")
    ap.add_argument("--steps", type=int, default=4000, help="steps per learner after the warm-up")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    world = LearnedWorld.from_results(args.results, bounded=WorldOptions().bounded)  # the study's world
    sb3 = bench_sb3(world, args.steps)
    plain = bench_ours(world, [0], args.steps, per=False, softmax=False)
    full = bench_ours(world, [0, 1, 2], args.steps)
    out = {
        "sb3_td3_steps_per_s": sb3,
        "ours_td3_plain_1seed_steps_per_s": plain,
        "ratio_plain_to_sb3": plain / sb3,
        "ours_td3_full_3seeds_seed_steps_per_s": full,
        "targets": {"ratio": TARGET_RATIO, "seed_steps_per_s": TARGET_SEED_STEPS},
    }
    print(f"SB3 TD3 (train_freq 1, gradient_steps 1, policy_delay 5), 1 env:  {sb3:8.0f} steps/s")
    print(
        f"ours, TD3 without PER and softmax, 1 seed:                      {plain:8.0f} steps/s "
        f"= {plain / sb3:.2f}x SB3 (target {TARGET_RATIO:g}x)"
    )
    print(
        f"ours, TD3 with PER and softmax (M=10), 3 seeds in one job:      {full:8.0f} seed-steps/s "
        f"(target {TARGET_SEED_STEPS:g})"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
