"""How far ahead the learned model can be trusted: step responses, learned vs plant (beyond the source).

From each start, the swing-speed setpoint is stepped to ``factor`` times the
one in force (0.7 and 1.3 by default) through the same rate limit, and held;
from the same start it is also held where it is (factor 1, the baseline).
After ``hold_s`` seconds (60, 120, 300, 600), for the concentration and each
safety channel (the mean over the last ``average_s`` seconds of the hold):

- the *change*: that mean minus the value at the start. Over minutes it is
  mostly what the dredger would have done anyway (the soil along the arc, the
  end of a swing), which a learned model cannot know from a start;
- the *response*: the stepped run's mean minus the baseline's. The plant
  replays the same disturbances in both runs (its tapes are drawn from the
  seed alone), so the response is the effect of the step itself: what the
  learned model must get right for an agent to learn what the swing speed does.

Each is compared, learned model against plant:

- ``sign_agreement`` / ``response_sign_agreement``: share of starts where both move the same way;
- ``correlation`` / ``response_correlation``: Pearson correlation over starts;
- ``ratio`` / ``response_ratio``: the learned mean over the plant's;
- ``noise_std``: the channel's measurement noise on the plant (the instruments' white noise; for the
  concentration, the densitometer's through eq. Cv = (ρm − ρw)/(ρs − ρw)), and ``moves``: the plant's
  mean response exceeds it. A response smaller than the noise is not one a user could see in the logs.

The learned model runs without transition noise (its mean response); the
plant with its disturbances. A start where the plant's procedure forced a
stop during the hold, in the stepped run or the baseline, is left out of that
hold's comparison (the learned model knows nothing of the procedure's
schedule), and so is a start whose setpoint in force is zero (no factor steps
it: ``left_out_no_step``): ``n`` says how many starts count.

The ``evaluate-validity`` stage runs this from the evaluation's held-out
starts (only when the logs are the embedded dredger's) and writes
``validity.csv`` and ``validity.png``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.envs.inputs import WORLD_INPUTS
from pplc.evaluate.plant import PlantStart, truth
from pplc.evaluate.stage import Params
from pplc.io import read_json, save_figure, write_csv
from pplc.stage import Input, Stage, StageResult

#: The baseline factor: the setpoint in force, held. A step's response is measured from it.
BASELINE = 1.0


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


def _compare(p: np.ndarray, q: np.ndarray) -> tuple[float, float, float, float, float]:
    """Plant and learned values over starts: (plant mean, learned mean, sign agreement, corr, ratio)."""
    n = len(p)
    if not n:
        return (float("nan"),) * 5
    pm, qm = float(p.mean()), float(q.mean())
    corr = float(np.corrcoef(p, q)[0, 1]) if n > 2 and p.std() > 0 and q.std() > 0 else float("nan")
    sign = float(np.mean(np.sign(p) == np.sign(q)))
    return pm, qm, sign, corr, qm / pm if pm != 0 else float("nan")


def validity_table(
    plant_out: dict, learned_out: dict, channels, noise_std=None, no_step=None
) -> pd.DataFrame:
    """Per (factor, hold, channel): change and response, plant against learned (module docstring).

    ``plant_out[(factor, hold)]`` = (changes (starts, C), forced-stop mask), ``learned_out[(factor,
    hold)]`` = changes (starts, C). The responses need the :data:`BASELINE` factor in both (else
    NaN); its own rows are not reported. ``noise_std`` (C,): the channels' measurement noise.
    ``no_step`` (starts,): starts whose setpoint in force is zero, so that no factor steps it (left out).
    """
    noise = np.full(len(channels), np.nan) if noise_std is None else np.asarray(noise_std, dtype=float)
    rows = []
    for (factor, hs), (plant_d, forced) in plant_out.items():
        if factor == BASELINE:
            continue
        base = plant_out.get((BASELINE, hs))
        if base is not None:
            forced = forced | base[1]
        idle = np.zeros(len(forced), dtype=bool) if no_step is None else np.asarray(no_step, dtype=bool)
        forced = forced & ~idle  # an idle start counts once, as no step
        keep = ~(forced | idle)
        learned_d, plant_d = learned_out[(factor, hs)][keep], plant_d[keep]
        if base is not None:
            plant_r = plant_d - base[0][keep]
            learned_r = learned_d - learned_out[(BASELINE, hs)][keep]
        for c, name in enumerate(channels):
            pm, qm, sign, corr, ratio = _compare(plant_d[:, c], learned_d[:, c])
            row = {
                "env_pair": "learned_vs_plant",
                "factor": factor,
                "hold_s": hs,
                "channel": name,
                "plant_change_mean": pm,
                "learned_change_mean": qm,
                "sign_agreement": sign,
                "correlation": corr,
                "ratio": ratio,
                "n": int(keep.sum()),
                "left_out_forced_stop": int(forced.sum()),
                "left_out_no_step": int(idle.sum()),
            }
            rp, rq, rsign, rcorr, rratio = (
                _compare(plant_r[:, c], learned_r[:, c]) if base is not None else (float("nan"),) * 5
            )
            row.update(
                plant_response_mean=rp,
                learned_response_mean=rq,
                response_sign_agreement=rsign,
                response_correlation=rcorr,
                response_ratio=rratio,
                noise_std=float(noise[c]),
                moves=bool(abs(rp) > noise[c]) if np.isfinite(rp) and np.isfinite(noise[c]) else False,
            )
            rows.append(row)
    return pd.DataFrame(rows)


def measurement_noise(plant_params, channels) -> np.ndarray:
    """The plant's white measurement noise std of ``["concentration", *safety channels]``, their units."""
    from pplc.plant.instruments import CHANNEL_INDEX, TARGET_CHANNEL, measurement_arrays

    sigma = measurement_arrays(plant_params)["sigma"]
    so = plant_params.soil
    # Cv is derived from the density: Cv = (rho_m - rho_w) / (rho_s - rho_w), in %
    rho_s, rho_w = so.solids_density_t_m3, so.water_density_t_m3
    cv = 100.0 * sigma[CHANNEL_INDEX["mixture_density_t_m3"]] / (rho_s - rho_w)
    out = []
    for name in channels:
        if name in ("concentration", TARGET_CHANNEL):
            out.append(cv)
        else:
            out.append(float(sigma[CHANNEL_INDEX[name]]) if name in CHANNEL_INDEX else float("nan"))
    return np.array(out)


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``evaluate-validity``: the step responses from the evaluation's starts, learned vs plant."""
    import torch

    from pplc.envs.inputs import load_world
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
    factors = sorted({*params.step_factors, BASELINE})  # the baseline: the responses are measured from it
    plant_out = plant_steps(plant, pstarts, amap, factors, holds, params.step_average_s)
    learned_out = learned_steps(envs, starts, amap, factors, holds, params.step_average_s)
    channels = ["concentration", *world.spec.channels]
    no_step = np.array([st.setpoint_m_min <= 0 for st in pstarts])
    noise = measurement_noise(params.plant, channels)
    table = validity_table(plant_out, learned_out, channels, noise, no_step)
    outdir = Path(outdir)
    write_csv(outdir / "validity.csv", table)
    save_figure(outdir / "validity.png", figures.plot_validity(table))
    longest = table[table["hold_s"] == max(holds)]
    metrics = {"wall_seconds": time.perf_counter() - t_start}
    metrics[f"sign_agreement_{max(holds)}s_mean"] = float(longest["sign_agreement"].mean())
    moving = longest[longest["moves"]]
    metrics[f"response_sign_agreement_{max(holds)}s_mean"] = float(moving["response_sign_agreement"].mean())
    metrics[f"response_sign_agreement_{max(holds)}s_min"] = float(moving["response_sign_agreement"].min())
    within = moving["response_ratio"].between(0.7, 1.3)
    metrics[f"response_ratio_within_30pct_{max(holds)}s_share"] = float(within.mean())
    log(f"evaluate-validity: {len(starts)} starts, {len(table)} rows; at {max(holds)} s sign agreement "
        f"{metrics[f'sign_agreement_{max(holds)}s_mean']:.2f} (change from the start) and "
        f"{metrics[f'response_sign_agreement_{max(holds)}s_mean']:.2f} (response to the step, the "
        f"{len(moving)} rows that move beyond the noise) on average, "
        f"{int(within.sum())}/{len(moving)} responses within ±30 % of the plant's")  # fmt: skip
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
