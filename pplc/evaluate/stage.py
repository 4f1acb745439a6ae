"""The ``evaluate`` stage: operator, PI, DDPG, TD3 and the offline baselines compared (§5.3, Fig. 13).

The source judged its controller only in its own learned model. The
evaluation does that too, and then judges every controller on the
ground-truth plant the logs came from, from the same held-out starts. It is
three kinds of job:

- ``evaluate-rollouts`` (:mod:`pplc.evaluate.rollouts`), one per controller:
  its rollouts on the learned env and on the plant;
- ``evaluate-validity`` (:mod:`pplc.evaluate.validity`): step responses of the
  learned model against the plant;
- ``evaluate`` (this module): merges the controllers' rollouts into the
  comparison.

This stage writes ``summary.csv``, ``rollouts.parquet`` (every second of
every rollout, float32) and the figures ``fig13_learned.png``,
``fig13_plant.png``, ``production_violations.png`` and, on the plant,
``hour_plant.png`` (one start over the long horizon:
:func:`~pplc.evaluate.figures.plot_hour_plant`). ``summary.csv`` is
long: controller, seed (−1: pooled or none), env, horizon_s, metric, mean,
lo, hi, n, worst_seed, worst. ``lo``–``hi`` is a 95 % percentile bootstrap
of the mean: over starts for one seed's row and for a controller without
seeds; for an algorithm's pooled row, hierarchical (the seeds with
replacement, then each drawn seed's starts:
:func:`~pplc.evaluate.trajectory.seeds_interval`), so that it carries the
spread between seeds, which a bootstrap over (seed, start) pairs hides. The
pooled row also names the worst seed and that seed's mean (``worst_seed``,
``worst``; worse as :func:`~pplc.evaluate.trajectory.worse_when_higher`
says), blank for a metric without a direction and on every other row.
See ``docs/evaluation.md``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.envs.options import option
from pplc.evaluate.trajectory import ARRAYS, interval, measure, seeds_interval, worse_when_higher
from pplc.io import UserInputError, save_figure, write_csv, write_parquet
from pplc.params import param, section
from pplc.plant.params import PlantParams
from pplc.stage import Input, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """Every controller from the same held-out starts, on the learned model and the plant."""

    starts: int = param(20, "Held-out start rows (evenly spaced over the test split).", minimum=1)
    horizon_s: int = param(500, "Horizon on the learned env and the short one on the plant (s).", minimum=10)
    long_horizon_s: int = param(3600, "The long horizon on the plant (s).", minimum=10)
    warmup_s: int = param(
        30, "Raw rows before a start that a deployed controller has seen (its history).", minimum=1
    )
    step_factors: tuple[float, ...] = param(
        (0.7, 1.3), "Validity: the setpoint is stepped to these multiples of the one in force.", minimum=0
    )
    step_holds_s: tuple[int, ...] = param(
        (60, 120, 300, 600), "Validity: the step is compared after these many seconds.", minimum=2
    )
    step_average_s: int = param(10, "Validity: the change is the mean of the hold's last seconds.", minimum=1)
    pipe_diameter_m: float | None = param(
        None,
        "Discharge pipe diameter for eq. 1 in the learned env; null: the plant's (unknown for own logs).",
        exclusive_minimum=0,
    )
    # the learned world, as the agents trained in it (pplc.envs.options.WorldOptions)
    transition_noise: float = option("transition_noise")
    bounded: bool | None = option("bounded")
    rate_limit_m_min_per_s: float | None = option("rate_limit_m_min_per_s")
    rate_limit_percentile: float = option("rate_limit_percentile")
    plant: PlantParams = section(PlantParams, "The embedded dredger (the plant: section).", config="plant")
    threads: int = param(
        1,
        "Processes of each evaluate-rollouts job's plant rollouts (the rule's threads; one (policy, start) "
        "per task). 1 on 2 cores, where the jobs run beside TD3's training; more on a cluster.",
        minimum=1,
        job=False,
    )


#: The columns of ``summary.csv``: the long format, then the worst seed on a learned controller's pooled rows.
SUMMARY_COLUMNS = ["controller", "seed", "env", "horizon_s", "metric", "mean", "lo", "hi", "n",
                   "worst_seed", "worst"]  # fmt: skip


def summarise(trajectories, spec, horizons: dict[str, list[int]]) -> pd.DataFrame:
    """Per controller × seed × env × horizon × metric: mean, 95 % interval, worst seed (long; see above)."""
    runs = _per_run(trajectories, spec, horizons)
    metrics = [c for c in runs.columns if c not in ("controller", "seed", "env", "start", "horizon_s")]
    rows = []
    for (ctrl, env, hz), g in runs.groupby(["controller", "env", "horizon_s"], sort=False):
        parts = {s: g[g["seed"] == s] for s in sorted(s for s in g["seed"].unique() if s >= 0)}
        pooled, per_seed = [], []
        for metric in metrics:
            key = {"controller": ctrl, "env": env, "horizon_s": hz, "metric": metric}
            own = {s: interval(part[metric]) for s, part in parts.items()}
            per_seed += [_row(key, s, own[s]) for s in parts]
            if parts:
                mean_lo_hi_n = seeds_interval([part[metric] for part in parts.values()])
                worst = _worst_seed({s: v[0] for s, v in own.items()}, metric)
                pooled.append({**_row(key, -1, mean_lo_hi_n), **worst})
            else:
                pooled.append(_row(key, -1, interval(g[metric])))
        rows += pooled + sorted(per_seed, key=lambda r: r["seed"])  # stable: metrics in order per seed
    out = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
    out["worst_seed"] = out["worst_seed"].astype("Int64")  # blank where there is none, not 0.0
    return out


def _per_run(trajectories, spec, horizons) -> pd.DataFrame:
    """One row per rollout and horizon: its key and every metric of :func:`measure`."""
    per_run = []
    for tr in trajectories:
        for hz in horizons[tr.meta["env"]]:
            m = measure(tr.head(hz), spec)
            per_run.append(
                {**{k: tr.meta[k] for k in ("controller", "seed", "env", "start")}, "horizon_s": hz, **m}
            )
    return pd.DataFrame(per_run)


def _row(key: dict, seed: int, mean_lo_hi_n) -> dict:
    mean, lo, hi, n = mean_lo_hi_n
    return {**key, "seed": seed, "mean": mean, "lo": lo, "hi": hi, "n": n}


def _worst_seed(means: dict[int, float], metric: str) -> dict:
    """The seed whose mean is worst for ``metric`` (the lowest seed of a tie); none for a metric without a
    direction or when no seed has a mean."""
    higher = worse_when_higher(metric)
    finite = {s: m for s, m in means.items() if np.isfinite(m)}
    if higher is None or not finite:
        return {}
    seed = (max if higher else min)(finite, key=finite.get)
    return {"worst_seed": seed, "worst": finite[seed]}


def rollouts_frame(trajectories, concerns, dtype=np.float32) -> pd.DataFrame:
    """Every second of every rollout (float32 by default), for plotting and re-analysis."""
    frames = []
    for tr in trajectories:
        n = len(tr)
        d = {
            "controller": tr.meta["controller"],
            "seed": np.int16(tr.meta["seed"]),
            "env": tr.meta["env"],
            "start": np.int32(tr.meta["start"]),
            "t_s": np.arange(1, n + 1, dtype=np.int32),
        }
        for key in ARRAYS:
            v = getattr(tr, key)
            if key == "h":
                for i, c in enumerate(concerns):
                    d[c] = v[:, i].astype(dtype)
            else:
                d[key] = v.astype(dtype) if v.dtype.kind == "f" else v
        frames.append(pd.DataFrame(d))
    out = pd.concat(frames, ignore_index=True)
    for c in ("controller", "env"):
        out[c] = out[c].astype("category")
    return out


def _headline(summary: pd.DataFrame, log) -> dict:
    """MLflow metrics and a log line per controller: production and violations, pooled over seeds."""
    metrics = {}
    pooled = summary[summary["seed"] == -1]
    for (ctrl, env, hz), g in pooled.groupby(["controller", "env", "horizon_s"], sort=False):
        g = g.set_index("metric")
        for key in ("production_m3_h", "violation_s_any", "concentration_pct", "reward"):
            if key in g.index:
                metrics[f"{env}_{hz}s_{ctrl}_{key}"] = float(g.loc[key, "mean"])
        p, v = g.loc["production_m3_h"], g.loc["violation_s_any"]
        log(
            f"evaluate {env} {hz} s {ctrl}: production {p['mean']:.1f} [{p['lo']:.1f}, {p['hi']:.1f}] m³/h, "
            f"violations {v['mean']:.1f} [{v['lo']:.1f}, {v['hi']:.1f}] s (n={int(p['n'])})"
        )
    return metrics


#: The order of the controllers in the outputs: the operator, the PI loop, then the algorithms by name.
_FIRST = {"operator": 0, "pi": 1}


def read_parts(paths, concerns) -> list:
    """The trajectories of every ``evaluate-rollouts`` part, learned env first, in the controllers' order."""
    from pplc.evaluate.trajectory import Trajectory

    need = ["controller", "seed", "env", "start", "t_s", *ARRAYS[:1], *concerns, *ARRAYS[2:]]
    need += [f"h0_{c}" for c in concerns]
    trajectories = []
    for path in paths:
        frame = pd.read_parquet(path)
        missing = [c for c in need if c not in frame.columns]
        if missing:
            names = ", ".join(missing)
            raise UserInputError(f"{path}: missing column(s) {names} of an evaluate-rollouts part")
        cols = {c: frame[c].to_numpy() for c in frame.columns}
        bounds = [*np.flatnonzero(cols["t_s"] == 1), len(frame)]
        if not len(frame) or bounds[0] != 0:
            raise UserInputError(f"{path}: column t_s, row 0: a part's rollouts start at t_s = 1")
        for a, b in zip(bounds[:-1], bounds[1:]):
            arrays = {key: cols[key][a:b] for key in ARRAYS if key != "h"}
            arrays["h"] = np.column_stack([cols[c][a:b] for c in concerns])
            meta = {"controller": str(cols["controller"][a]), "seed": int(cols["seed"][a]),
                    "env": str(cols["env"][a]), "start": int(cols["start"][a])}  # fmt: skip
            h0 = np.array([cols[f"h0_{c}"][a] for c in concerns], dtype=float)
            trajectories.append(Trajectory(**arrays, h0=h0, meta=meta))
    envs = {"learned": 0, "plant": 1}
    order = sorted(
        range(len(trajectories)),
        key=lambda i: (envs.get(trajectories[i].meta["env"], 2),
                       _FIRST.get(trajectories[i].meta["controller"], 2), trajectories[i].meta["controller"],
                       trajectories[i].meta["seed"], i),
    )  # fmt: skip
    trajectories = [trajectories[i] for i in order]
    _check_same_starts(trajectories, paths)
    return trajectories


def _check_same_starts(trajectories, paths) -> None:
    """Every controller was run from the same starts in each env (parts of one evaluation)."""
    seen: dict = {}
    for tr in trajectories:
        key = (tr.meta["controller"], tr.meta["seed"], tr.meta["env"])
        seen.setdefault(tr.meta["env"], {}).setdefault(key, []).append(tr.meta["start"])
    for env, per in seen.items():
        sets = {tuple(v) for v in per.values()}
        if len(sets) > 1:
            raise UserInputError(
                f"{', '.join(map(str, paths))}: the parts were run from different starts on the {env} env "
                "(parts of different evaluations)"
            )


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``evaluate`` (see the module docstring)."""
    from pplc.evaluate import figures
    from pplc.reward.spec import RewardSpec

    t_start = time.perf_counter()
    outdir = Path(outdir)
    spec = RewardSpec.load(inputs["reward"])
    trajectories = read_parts(inputs["parts"], list(spec.concerns))
    starts = sorted({tr.meta["start"] for tr in trajectories if tr.meta["env"] == "learned"})
    on_plant = any(tr.meta["env"] == "plant" for tr in trajectories)
    controllers = list(dict.fromkeys((tr.meta["controller"], tr.meta["seed"]) for tr in trajectories))
    log(f"evaluate: {len(starts)} held-out starts, {len(controllers)} controllers × seeds, "
        f"plant {'yes' if on_plant else 'no (own logs)'}")  # fmt: skip
    horizons = {"learned": [params.horizon_s], "plant": sorted({params.horizon_s, params.long_horizon_s})}
    summary = summarise(trajectories, spec, horizons)
    write_csv(outdir / "summary.csv", summary)
    frame = rollouts_frame(trajectories, list(spec.concerns))
    write_parquet(outdir / "rollouts.parquet", frame)
    artifacts = [outdir / "summary.csv"]
    first = int(starts[0])
    shown = _one_start(trajectories, first)
    for env in ("learned", "plant"):
        path = outdir / f"fig13_{env}.png"
        if env in shown:
            where = "learned model" if env == "learned" else "ground-truth plant"
            title = f"From held-out row {first} ({where}), {params.horizon_s} s (cf. source Fig. 13)"
            save_figure(path, figures.plot_fig13(shown[env], spec, title, params.horizon_s))
            artifacts.append(path)
    save_figure(
        outdir / "production_violations.png",
        figures.plot_production_violations(summary, "plant" if on_plant else "learned"),
    )
    artifacts.append(outdir / "production_violations.png")
    hour = figures.plot_hour_plant(frame, spec) if on_plant else None
    if hour is not None:
        save_figure(outdir / "hour_plant.png", hour)
        artifacts.append(outdir / "hour_plant.png")
    metrics = _headline(summary, log)
    metrics["wall_seconds"] = time.perf_counter() - t_start
    return StageResult(metrics=metrics, params={"starts": starts}, artifacts=artifacts)


def _one_start(trajectories, start: int) -> dict:
    """Per env, controller → trajectory from ``start`` (seed 0 or the lowest seed of each algorithm)."""
    shown: dict = {}
    for tr in trajectories:
        if tr.meta["start"] != start:
            continue
        d = shown.setdefault(tr.meta["env"], {})
        if tr.meta["controller"] not in d:
            d[tr.meta["controller"]] = tr
    return shown


STAGE = Stage(
    name="evaluate",
    help="every controller's rollouts compared on the learned model and the plant (source §5.3, Fig. 13)",
    inputs={
        "parts": Input("eval/parts/{controller}.parquet of every controller (evaluate-rollouts)", many=True),
        "reward": Input("reward's spec.json (eq. 14-19: what is measured)"),
    },
    params=Params,
    run=run,
    config_section="evaluate",
)
