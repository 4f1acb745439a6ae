"""Speed of the learned dredger (pplc.envs) and of its ensemble forward (pplc.dynamics.model), one thread.

Run on a results root of a full run (its ``sdae/codes.parquet`` must carry the
``run`` column of the current ingest):

    .venv/bin/python benchmarks/bench_env.py --results results
    .venv/bin/python benchmarks/bench_env.py --results results --json bench_env.json

Measures, with ``torch.set_num_threads(1)``:

- ``members_torch`` for B = 1, 3, 64 windows: the K members one after another
  (``members_torch_sequential``, the code before the grouped network) and as
  one grouped network (``members_torch``), in alternating rounds so both see
  the same machine; the best round and the median round, ms per call;
- the env step: ``LearnedDredgerEnv`` steps/s, and ``LearnedDredgerVectorEnv``
  env-steps/s (N × vector steps per second) for N = 3 and N = 64, each with
  random actions, resets included (horizon 500); and, for comparison, the
  vector env for N = 1 and 3 with the members run one after another.

Target (the agents'): 2,000 seed-steps/s for 3 seeds including the learning
update, so a vector step for N = 3 well under 0.5 ms. Timings on a shared
machine vary by tens of percent from minute to minute: compare numbers of one
invocation only.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pplc.envs import LearnedDredgerEnv, LearnedDredgerVectorEnv, LearnedWorld  # noqa: E402
from pplc.envs.options import WorldOptions  # noqa: E402

TARGET_VECTOR3_STEP_MS = 0.5


def per_call_ms(f, calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - t0) / calls * 1e3


def bench_members(world: LearnedWorld, batch: int, rounds: int) -> dict:
    """ms per call of the sequential and the grouped ensemble forward on ``batch`` real windows."""
    model = world.model
    rng = np.random.default_rng(0)
    rows = world.starts[rng.integers(len(world.starts), size=batch)]
    h = world.windows(rows)
    a = torch.from_numpy(world.setpoints[rows].astype(np.float32))
    calls = max(5, 300 // batch)
    times = {"sequential": [], "grouped": []}
    with torch.inference_mode():
        err = float((model.members_torch(h, a) - model.members_torch_sequential(h, a)).abs().max())
        for f in (model.members_torch, model.members_torch_sequential):  # warm up
            per_call_ms(lambda f=f: f(h, a), calls)
        for _ in range(rounds):
            times["sequential"].append(per_call_ms(lambda: model.members_torch_sequential(h, a), calls))
            times["grouped"].append(per_call_ms(lambda: model.members_torch(h, a), calls))
    out = {k: {"best_ms": min(v), "median_ms": float(np.median(v))} for k, v in times.items()}
    out["speedup_best"] = out["sequential"]["best_ms"] / out["grouped"]["best_ms"]
    out["max_abs_difference"] = err
    return out


def bench_single(world: LearnedWorld, steps: int, rounds: int) -> dict:
    env = LearnedDredgerEnv(world=world)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 1)).astype(np.float32)

    def run():
        for a in actions:
            if any(env.step(a)[2:4]):
                env.reset()

    best = min(per_call_ms(run, 1) for _ in range(rounds)) / steps
    return {"step_ms": best, "steps_per_s": 1e3 / best}


def bench_vector(world: LearnedWorld, n: int, steps: int, rounds: int) -> dict:
    env = LearnedDredgerVectorEnv(n, world=world)  # SAME_STEP autoreset: no resets to call
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 1)).astype(np.float32)

    def run():
        for a in actions:
            env.step(a)

    best = min(per_call_ms(run, 1) for _ in range(rounds)) / steps
    return {"num_envs": n, "vector_step_ms": best, "env_steps_per_s": n * 1e3 / best}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default="results", help="results root of a full run")
    ap.add_argument("--rounds", type=int, default=7, help="timing rounds (the best and median are kept)")
    ap.add_argument("--steps", type=int, default=1000, help="env steps per round")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    world = LearnedWorld.from_results(args.results, bounded=WorldOptions().bounded)  # the study's world
    print(f"{world.model!r}; {len(world.starts)} start windows; torch threads {torch.get_num_threads()}")
    out = {"model": repr(world.model), "members_torch": {}, "env": {}}
    for b in (1, 3, 64):
        r = bench_members(world, b, args.rounds)
        out["members_torch"][str(b)] = r
        print(
            f"members_torch B={b:>2}: sequential {r['sequential']['best_ms']:.3f} ms "
            f"(median {r['sequential']['median_ms']:.3f}), grouped {r['grouped']['best_ms']:.3f} ms "
            f"(median {r['grouped']['median_ms']:.3f}), x{r['speedup_best']:.1f}, "
            f"max |diff| {r['max_abs_difference']:.1e}"
        )
    s = bench_single(world, args.steps, args.rounds)
    out["env"]["single"] = s
    print(f"LearnedDredgerEnv: {s['steps_per_s']:.0f} steps/s ({s['step_ms']:.3f} ms a step)")
    for n in (3, 64):
        v = bench_vector(world, n, max(50, args.steps // n), args.rounds)
        out["env"][f"vector_{n}"] = v
        print(
            f"LearnedDredgerVectorEnv N={n}: {v['env_steps_per_s']:.0f} env-steps/s "
            f"({v['vector_step_ms']:.3f} ms a vector step)"
        )
    # the same env with the members run one after another (the forward before the grouped network)
    world.model.members_torch = world.model.members_torch_sequential
    for n in (1, 3):
        v = bench_vector(world, n, max(50, args.steps // n), args.rounds)
        out["env"][f"vector_{n}_sequential_members"] = v
        print(
            f"  (with the sequential members, N={n}: {v['env_steps_per_s']:.0f} env-steps/s, "
            f"{v['vector_step_ms']:.3f} ms a vector step)"
        )
    del world.model.members_torch
    ok = out["env"]["vector_3"]["vector_step_ms"] < TARGET_VECTOR3_STEP_MS
    print(f"vector step N=3 under {TARGET_VECTOR3_STEP_MS} ms: {'yes' if ok else 'no'}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
