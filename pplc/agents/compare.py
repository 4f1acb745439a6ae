"""The ``agents-compare`` stage: the operator in the same learned world, and Fig. 12 (source §4.4).

The operator's logged setpoints are replayed in the learned env from the
fixed starts (:mod:`pplc.agents.fixed_starts`) with the same options and
noise seeds the policies were scored with: the return a learned policy must
beat (``agents/operator.json``). ``agents/fig12.png`` draws, like the source's
Fig. 12, the return per episode of every algorithm (mean over seeds and the
band between the lowest and highest seed), the operator's replayed return,
and each final policy's return from the same starts; ``agents/summary.csv``
has one row per algorithm and seed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pplc.agents.params import Params
from pplc.envs.inputs import WORLD_INPUTS, load_world
from pplc.io import UserInputError, read_json, save_figure, write_csv, write_json
from pplc.plots import subplots
from pplc.stage import Input, Stage, StageResult

COLORS = {"td3": "tab:blue", "ddpg": "tab:orange"}


def plot_fig12(
    curves: dict[str, list[pd.DataFrame]], finals: dict[str, list[float]], operator: dict, smooth: int
):
    """Return per episode (mean over seeds, band min-max), the operator's line, the final policies' scores."""
    fig, ax = subplots(1, 1, figsize=(10, 5))
    last_episode = 1
    for algo, frames in curves.items():
        returns = np.stack([f["return"].to_numpy() for f in frames])  # (seeds, episodes)
        k = max(1, min(smooth, returns.shape[1]))
        kernel = np.ones(k) / k
        sm = np.stack([np.convolve(r, kernel, mode="valid") for r in returns])
        ep = frames[0]["episode"].to_numpy()[k - 1 :]
        last_episode = max(last_episode, int(frames[0]["episode"].max()))
        color = COLORS.get(algo, "tab:green")
        label = (
            f"{algo.upper()}: mean of {len(frames)} seeds ({k}-episode mean), band: lowest to highest seed"
        )
        ax.plot(ep, sm.mean(0), color=color, lw=1.6, label=label)
        ax.fill_between(ep, sm.min(0), sm.max(0), color=color, alpha=0.2, lw=0)
        f = np.asarray(finals[algo])
        ax.errorbar(
            last_episode * 1.02 + (0 if algo == "td3" else last_episode * 0.02),
            f.mean(),
            yerr=[[f.mean() - f.min()], [f.max() - f.mean()]],
            fmt="D",
            color=color,
            capsize=3,
            label=f"{algo.upper()} final policies from the fixed starts: {f.mean():.3f}",
        )
    op = operator["reward"]
    ax.axhline(
        op["mean"],
        color="k",
        ls="--",
        lw=1.2,
        label=f"operator replayed from the fixed starts: {op['mean']:.3f} (std over starts {op['std']:.3f})",
    )
    ax.set_xlabel("episode")
    ax.set_ylabel("return per episode (eq. 15, learned env)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(
        "Training return, TD3 vs DDPG, against the operator in the same learned world (cf. source Fig. 12)"
    )
    fig.tight_layout()
    return fig


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``agents-compare`` (see the module docstring)."""
    from pplc.agents.fixed_starts import fixed_start_scorer, summarise
    from pplc.envs.starts import operator_actions

    outdir = Path(outdir)
    world = load_world(inputs, params.bounded)
    starts, score = fixed_start_scorer(world, params)
    scores = score(lambda s, amap: operator_actions(world, amap, s))
    operator = summarise(scores, list(world.spec.concerns))
    operator.update(
        starts=starts.tolist(),
        horizon=params.episode_steps,
        definition="the logged setpoints from each start row on, through the same action map and rate limit, "
        "in the learned env with the policies' options and noise seeds",
    )
    write_json(outdir / "operator.json", operator)

    curves: dict[str, list[pd.DataFrame]] = {}
    finals: dict[str, list[float]] = {}
    rows = []
    curve_of = {Path(p).parent: p for p in inputs["curves"]}
    for path in inputs["metrics"]:
        m = read_json(path)
        if Path(path).parent not in curve_of:
            raise UserInputError("no curve.csv handed in beside this metrics.json", file=path)
        curve = pd.read_csv(curve_of[Path(path).parent])
        curves.setdefault(m["algo"], []).append(curve)
        finals.setdefault(m["algo"], []).append(m["fixed_starts_return"])
        rows.append(
            {
                "algo": m["algo"],
                "seed": m["seed"],
                "return_last50": m["return_last50"],
                "violation_steps_per_episode_last50": m["violation_steps_per_episode_last50"],
                "fixed_starts_return": m["fixed_starts_return"],
                "fixed_starts_violation_steps": m["fixed_starts_violation_steps"],
                "operator_fixed_starts_return": operator["reward"]["mean"],
                "operator_fixed_starts_violation_steps": operator["violation_steps"]["mean"],
                "wall_seconds": m["wall_seconds"],
                "seed_steps_per_second": m["seed_steps_per_second"],
            }
        )
    summary = pd.DataFrame(rows).sort_values(["algo", "seed"]).reset_index(drop=True)
    write_csv(outdir / "summary.csv", summary)
    save_figure(
        outdir / "fig12.png", plot_fig12(curves, finals, operator, smooth=max(1, params.episodes // 50))
    )
    metrics = {"operator_fixed_starts_return": operator["reward"]["mean"]}
    for algo, g in summary.groupby("algo"):
        metrics[f"{algo}_return_last50_mean"] = float(g["return_last50"].mean())
        metrics[f"{algo}_return_last50_std"] = float(g["return_last50"].std(ddof=0))
        metrics[f"{algo}_fixed_starts_return_mean"] = float(g["fixed_starts_return"].mean())
        log(
            f"agents: {algo} return (last 50) {metrics[f'{algo}_return_last50_mean']:.3f} "
            f"± {metrics[f'{algo}_return_last50_std']:.3f} over {len(g)} seeds; from the fixed starts "
            f"{metrics[f'{algo}_fixed_starts_return_mean']:.3f}, operator {operator['reward']['mean']:.3f}"
        )
    return StageResult(
        metrics=metrics,
        artifacts=[outdir / "operator.json", outdir / "summary.csv", outdir / "fig12.png"],
    )


STAGE = Stage(
    name="agents-compare",
    help="the operator replayed in the learned env, and Fig. 12: TD3 vs DDPG (source §4.4)",
    inputs={
        **WORLD_INPUTS,
        "metrics": Input("agents/{algo}/seed{s}/metrics.json of every algorithm and seed", many=True),
        "curves": Input("agents/{algo}/seed{s}/curve.csv of every algorithm and seed", many=True),
    },
    params=Params,
    run=run,
    config_section="agents",
)
