"""How far ahead the learned model can be trusted: step responses, learned vs plant (beyond the source).

From each start, the swing-speed setpoint is stepped to ``factor`` times the
one in force (0.7 and 1.3 by default) through the same rate limit, and held.
After ``hold_s`` seconds (60, 120, 300) the change of the concentration and
of each safety channel (mean over the last ``average_s`` seconds of the hold
minus the value at the start) is compared, learned model against plant:

- ``sign_agreement``: share of starts where both change the same way;
- ``correlation``: Pearson correlation of the changes over starts;
- ``ratio``: the learned mean change over the plant's.

The learned model runs without transition noise (its mean response); the
plant with its disturbances. A start where the plant's procedure forced a
stop during the hold is left out of that hold's comparison (the learned model
knows nothing of the procedure's schedule): ``n`` says how many starts count.

The ``evaluate-validity`` stage runs this from the evaluation's held-out
starts (only when the logs are the embedded dredger's) and writes
``validity.csv`` and ``validity.png``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.agents.stage import WORLD_INPUTS
from pplc.evaluate.plant import PlantStart, truth
from pplc.evaluate.stage import Params
from pplc.io import read_json, save_figure, write_csv
from pplc.stage import Input, Stage, StageResult


def _changes(series: np.ndarray, start_value: np.ndarray, holds, average_s: int) -> dict[int, np.ndarray]:
    """``series`` (T, C) → per hold, the mean of the last ``average_s`` s minus ``start_value`` (C,)."""
    return {hs: series[max(hs - average_s, 0) : hs].mean(axis=0) - start_value for hs in holds}


def plant_steps(plant, starts: list[PlantStart], action_map, factors, holds, average_s: int) -> dict:
    """Per (factor, hold): the (starts, 6) changes of [Cv, 5 safety channels] and a forced-stop mask."""
    seconds = max(holds)
    out = {}
    for factor in factors:
        changes = {hs: [] for hs in holds}
        forced = {hs: [] for hs in holds}
        for st in starts:
            plant.restore(st.snapshot)
            h0, cv0, _, _ = truth(plant)
            series = np.zeros((seconds, 6))
            stopped = np.zeros(seconds, dtype=bool)
            target = factor * st.setpoint_m_min
            sp = st.setpoint_m_min
            for j in range(seconds):
                sp = float(action_map.to_setpoint(action_map.to_action(target), sp))
                plant.step(sp)
                h, cv, _, _ = truth(plant)
                series[j, 0], series[j, 1:] = cv, h
                stopped[j] = bool(plant.forced_stop)
            for hs, d in _changes(series, np.r_[cv0, h0], holds, average_s).items():
                changes[hs].append(d)
                forced[hs].append(bool(stopped[:hs].any()))
        for hs in holds:
            out[(factor, hs)] = (np.array(changes[hs]), np.array(forced[hs]))
    return out


def learned_steps(envs, starts, action_map, factors, holds, average_s: int) -> dict:
    """The same steps in the learned env (``envs``: one sub-env per start, no transition noise)."""
    seconds = max(holds)
    out = {}
    for factor in factors:
        _, info = envs.reset(seed=list(range(len(starts))), options={"start_row": np.asarray(starts)})
        sp0 = np.asarray(info["setpoint_m_min"], dtype=float)
        start_value = np.column_stack([info["concentration"], info["safety_channels"]])
        action = action_map.to_action(factor * sp0).reshape(-1, 1).astype(np.float32)
        series = np.zeros((seconds, len(starts), 6))
        for j in range(seconds):
            _, _, terminated, truncated, info = envs.step(action)
            step = info["final_info"] if (np.asarray(terminated) | np.asarray(truncated)).any() else info
            series[j] = np.column_stack([step["concentration"], step["safety_channels"]])
        for hs in holds:
            out[(factor, hs)] = series[max(hs - average_s, 0) : hs].mean(axis=0) - start_value
    return out


def validity_table(plant_out: dict, learned_out: dict, channels) -> pd.DataFrame:
    """Per (factor, hold, channel): the plant's and the learned mean change, sign, correlation, ratio."""
    rows = []
    for (factor, hs), (plant_d, forced) in plant_out.items():
        keep = ~forced
        learned_d = learned_out[(factor, hs)][keep]
        plant_d = plant_d[keep]
        for c, name in enumerate(channels):
            p, q = plant_d[:, c], learned_d[:, c]
            n = len(p)
            corr = float(np.corrcoef(p, q)[0, 1]) if n > 2 and p.std() > 0 and q.std() > 0 else float("nan")
            pm, qm = (float(p.mean()), float(q.mean())) if n else (float("nan"), float("nan"))
            rows.append(
                {
                    "env_pair": "learned_vs_plant",
                    "factor": factor,
                    "hold_s": hs,
                    "channel": name,
                    "plant_change_mean": pm,
                    "learned_change_mean": qm,
                    "sign_agreement": float(np.mean(np.sign(p) == np.sign(q))) if n else float("nan"),
                    "correlation": corr,
                    "ratio": qm / pm if n and pm != 0 else float("nan"),
                    "n": n,
                    "left_out_forced_stop": int(forced.sum()),
                }
            )
    return pd.DataFrame(rows)


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``evaluate-validity``: the step responses from the evaluation's starts, learned vs plant."""
    import torch

    from pplc.agents.stage import load_world
    from pplc.envs.vector import LearnedDredgerVectorEnv
    from pplc.evaluate import figures
    from pplc.evaluate.plant import replay
    from pplc.evaluate.rollouts import env_kwargs, heldout_starts, plant_second

    torch.set_num_threads(1)
    t_start = time.perf_counter()
    world = load_world(inputs, params.bounded)
    starts = heldout_starts(world, params.horizon_s, params.starts)
    plant_summary = read_json(inputs["summary"])
    rows = plant_second(world, starts)
    plant, pstarts = replay(params.plant, int(plant_summary["seed"]), rows, params.warmup_s)
    holds = sorted(params.step_holds_s)
    kw = {**env_kwargs(params), "transition_noise": 0.0}
    envs = LearnedDredgerVectorEnv(len(starts), world=world, horizon=max(holds), **kw)
    amap = envs.action_map
    plant_out = plant_steps(plant, pstarts, amap, params.step_factors, holds, params.step_average_s)
    learned_out = learned_steps(envs, starts, amap, params.step_factors, holds, params.step_average_s)
    table = validity_table(plant_out, learned_out, ["concentration", *world.spec.channels])
    outdir = Path(outdir)
    write_csv(outdir / "validity.csv", table)
    save_figure(outdir / "validity.png", figures.plot_validity(table))
    longest = table[table["hold_s"] == max(holds)]
    metrics = {"wall_seconds": time.perf_counter() - t_start}
    metrics[f"sign_agreement_{max(holds)}s_mean"] = float(longest["sign_agreement"].mean())
    log(f"evaluate-validity: {len(starts)} starts, {len(table)} rows; sign agreement at {max(holds)} s "
        f"{metrics[f'sign_agreement_{max(holds)}s_mean']:.2f} on average")  # fmt: skip
    return StageResult(
        metrics=metrics,
        params={"starts": [int(s) for s in starts]},
        artifacts=[outdir / "validity.csv", outdir / "validity.png"],
    )


STAGE = Stage(
    name="evaluate-validity",
    help="step responses of the learned model against the plant from the held-out starts",
    inputs={
        **WORLD_INPUTS,
        "summary": Input("raw/summary.json (the plant's seed: only the embedded dredger's logs have one)"),
    },
    params=Params,
    run=run,
    config_section="evaluate",
)
