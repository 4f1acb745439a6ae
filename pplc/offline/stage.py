"""The ``offline-agent`` stage ``{algo}``: TD3+BC or IQL (d3rlpy) for every seed on the logged transitions.

Input: ``offline-dataset``'s ``transitions.npz``; nothing else, so the
baselines never see the learned model or the plant. The seeds train one after
another in one job (:func:`pplc.offline.agent.train`), each from its own
``d3rlpy.seed``.

Writes per seed ``seed{s}/policy.pt`` in the format of
:mod:`pplc.envs.policy` (``pplc.policy``: the actor as a ReLU MLP + tanh
state dict, the observation window and statistics, the action map and rate
limit of the learned env), so :func:`pplc.controller.policy.load_policy` and
:meth:`pplc.controller.Controller.for_policies` wrap it unchanged;
``seed{s}/curve.csv`` (per ``log_interval`` steps: d3rlpy's losses, the
distance of the policy's actions from the operators', seconds) and
``seed{s}/metrics.json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from pplc.io import atomic_path, write_csv, write_json
from pplc.params import param
from pplc.stage import Input, Stage, StageResult

ALGOS = ("td3bc", "iql")
PROBE_ROWS = 2048  # logged observations on which actions are compared (curve, export check)


@dataclass(frozen=True)
class Params:
    """TD3+BC and IQL (d3rlpy's defaults) on the logged transitions only: the offline RL baselines."""

    algo: Literal["td3bc", "iql"] = param(
        "td3bc", "Algorithm of this job (the rule's wildcard).", config=None
    )
    algos: tuple[Literal["td3bc", "iql"], ...] = param(
        ALGOS, "Offline baselines trained.", min_items=1, unique_items=True, job=False
    )
    threads: int = param(1, "Torch threads per job.", minimum=1, job=False)
    seeds: tuple[int, ...] = param(
        (0, 1, 2), "Seeds, trained one after another in one job.", minimum=0, min_items=1
    )
    gradient_steps: int = param(
        2000,
        "Gradient steps per seed (batch 256, d3rlpy's default); ~10 ms each for TD3+BC, ~14 ms for IQL.",
        minimum=1,
    )
    log_interval: int = param(200, "Gradient steps per row of curve.csv.", minimum=1)


def probe(tr, n: int = PROBE_ROWS) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``n`` evenly spaced steps of the dataset: their observations and logged actions."""
    steps = np.flatnonzero(tr.timeouts == 0)
    pick = steps[np.unique(np.linspace(0, len(steps) - 1, min(n, len(steps))).round().astype(int))]
    return tr.observations[pick], tr.actions[pick]


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``offline-agent`` ``{algo}`` (see the module docstring)."""
    import torch

    from pplc.envs.policy import POLICY_FORMAT, POLICY_FORMAT_VERSION
    from pplc.offline.agent import import_d3rlpy, train
    from pplc.offline.data import Transitions

    d3rlpy = import_d3rlpy()

    outdir, algo = Path(outdir), params.algo
    tr = Transitions.load(inputs["transitions"])
    dataset = tr.mdp_dataset()
    probe_obs, probe_actions = probe(tr)
    log(
        f"offline {algo}: seeds {list(params.seeds)}, {params.gradient_steps} gradient steps each on "
        f"{tr.n_transitions} transitions ({tr.n_episodes} episodes), {threads} thread(s), "
        f"d3rlpy {d3rlpy.__version__}"
    )
    artifacts, metrics, curves, children, walls = [], {}, {}, {}, []
    for s in params.seeds:
        res = train(
            dataset,
            algo,
            s,
            params.gradient_steps,
            log_interval=params.log_interval,
            probe_obs=probe_obs,
            probe_actions=probe_actions,
            threads=threads,
            log=log,
        )
        folder = outdir / f"seed{s}"
        last = res.curve.iloc[-1]
        losses = [c for c in res.curve.columns if c not in ("step", "seconds")]
        m = {
            "algo": algo,
            "seed": s,
            "gradient_steps": res.steps,
            "batch_size": int(res.config["batch_size"]),
            **{f"final_{c}": float(last[c]) for c in losses},
            "export_max_abs_diff": res.export_max_abs_diff,
            "wall_seconds": res.seconds,
            "ms_per_gradient_step": 1000 * res.seconds / max(res.steps, 1),
            "transitions": tr.n_transitions,
            "episodes": tr.n_episodes,
            "threads": int(threads),
            "d3rlpy": d3rlpy.__version__,
            "config": res.config,
        }
        policy = {
            "format": POLICY_FORMAT,
            "version": POLICY_FORMAT_VERSION,
            "algo": algo,
            "seed": s,
            "actor": res.actor,
            "hidden": res.hidden,
            **tr.policy_fields(),
            "trainer": f"d3rlpy {d3rlpy.__version__}",
            "actor_output": "tanh(mean) of the Gaussian actor" if algo == "iql" else "tanh",
        }
        with atomic_path(folder / "policy.pt") as tmp:
            torch.save(policy, tmp)
        write_csv(folder / "curve.csv", res.curve)
        write_json(folder / "metrics.json", m)
        artifacts += [folder / "metrics.json", folder / "curve.csv"]
        scalar = {k: float(v) for k, v in m.items() if isinstance(v, int | float) and not isinstance(v, bool)}
        children[f"seed{s}"] = StageResult(
            metrics=scalar,
            params={"learner_seed": s, "algo": algo},
            curves={c: res.curve[c].tolist() for c in losses},
        )
        for c in losses:
            curves[f"seed{s}_{c}"] = res.curve[c].tolist()
        metrics[f"seed{s}_action_mse_to_logged"] = float(last["action_mse_to_logged"])
        walls.append(res.seconds)
        log(
            f"offline {algo} seed {s}: {res.steps} steps in {res.seconds:.1f} s "
            f"({m['ms_per_gradient_step']:.2f} ms/step), action MSE to the operators' "
            f"{last['action_mse_to_logged']:.4f}, export matches predict to {res.export_max_abs_diff:.1e}"
        )
    metrics.update(
        wall_seconds=float(sum(walls)),
        ms_per_gradient_step=1000 * float(sum(walls)) / (params.gradient_steps * len(walls)),
    )
    return StageResult(
        metrics=metrics,
        params={"d3rlpy": d3rlpy.__version__},
        artifacts=artifacts,
        curves=curves,
        children=children,
    )


STAGE = Stage(
    name="offline-agent",
    help="TD3+BC or IQL (d3rlpy) for every seed on the logged transitions only (offline RL baselines)",
    inputs={"transitions": Input("offline-dataset's transitions.npz")},
    params=Params,
    run=run,
    config_section="offline",
)
