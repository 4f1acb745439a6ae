"""Does the instruction set change the agents, and what does pinning it cost? (``PPLC_CPU``, pplc.cpu)

    .venv/bin/python benchmarks/bench_cpu_pin.py --results results
    .venv/bin/python benchmarks/bench_cpu_pin.py --results results --steps 400 --repeat 2

Trains one TD3 seed for ``--steps`` steps in the study's learned world, once
per setting, each in a fresh process (the libraries read the variables when
they load): unpinned, ``PPLC_CPU=avx2``, two other code paths
(``ATEN_CPU_CAPABILITY=default``, ``MKL_CBWR=COMPATIBLE``) that stand for
two other machines, and ``PPLC_CPU=avx2`` on each of those. Prints each
run's wall time and a hash of the trained actor: equal hashes, equal agents.
The pinned runs' hashes agree when the pin holds whatever the libraries
would pick; run it on two machines and compare the ``avx2`` hashes too.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from pplc import cpu

#: Two other code paths stand for two other machines (each library's choice set by its variable).
OTHER_PATHS = {
    "aten default": {"ATEN_CPU_CAPABILITY": "default"},
    "mkl compatible": {"MKL_CBWR": "COMPATIBLE"},
}
SETTINGS = {
    "native": {},
    "avx2": {"PPLC_CPU": "avx2"},
    **OTHER_PATHS,
    **{f"avx2 over {name}": {**paths, "PPLC_CPU": "avx2"} for name, paths in OTHER_PATHS.items()},
}

PROBE = """
import hashlib, sys
from pplc import cpu
cpu.pin()
import torch
from pplc.agents.train import train
from pplc.envs import LearnedDredgerVectorEnv, LearnedWorld
from pplc.envs.options import WorldOptions
torch.set_num_threads(1)
world = LearnedWorld.from_results(sys.argv[1], bounded=WorldOptions().bounded)
steps = int(sys.argv[2])
envs = LearnedDredgerVectorEnv(1, world=world, horizon=steps // 2)
params = {"episodes": 2, "episode_steps": steps // 2, "warmup_steps": steps // 4, "checkpoint_every": 10**6}
res = train(envs, params, "td3", [0], log=None)
h = hashlib.sha256()
for name, t in sorted(res.actors[0].items()):
    h.update(name.encode() + t.detach().contiguous().numpy().tobytes())
print(torch.backends.cpu.get_cpu_capability(), h.hexdigest()[:16])
"""


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results", help="a results root with the learned world")
    ap.add_argument("--steps", type=int, default=400, help="training steps of the one seed")
    ap.add_argument("--repeat", type=int, default=1, help="runs per setting")
    args = ap.parse_args(argv)
    base = {k: v for k, v in os.environ.items() if k != "PPLC_CPU" and k not in cpu.AVX2}
    print(f"{'setting':26s} {'wall s':>7s}  capability  actor")
    for name, extra in SETTINGS.items():
        for _ in range(args.repeat):
            start = time.perf_counter()
            out = subprocess.run(
                [sys.executable, "-c", PROBE, args.results, str(args.steps)],
                env={**base, "OMP_NUM_THREADS": "1", **extra},
                capture_output=True,
                text=True,
                check=True,
            )
            wall = time.perf_counter() - start
            print(f"{name:26s} {wall:7.1f}  {out.stdout.strip()}")


if __name__ == "__main__":
    main()
