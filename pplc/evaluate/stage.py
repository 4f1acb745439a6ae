"""The ``evaluate`` stage: operator, PI, DDPG and TD3 on the learned model and the plant (§5.3, Fig. 13).

The source judged its controller only in its own learned model. This stage
does that too, and then judges every controller on the ground-truth plant
the logs came from, from the same held-out starts:

- **Starts**: ``starts`` evenly spaced rows of the held-out (test) split that
  end a window of the model's length inside one run, with the operator
  dredging and ``horizon_s`` rows of the run left (the operator's logged
  setpoints cover the learned rollout).
- **Learned env** (:mod:`pplc.evaluate.learned`): ``horizon_s`` steps with the
  agents' transition noise, the same noise seeds for every controller: the
  operator's logged setpoints replayed, the PI loop on the decoded channels,
  every policy of every algorithm and seed.
- **Plant** (:mod:`pplc.evaluate.plant`, only when the logs are the embedded
  dredger's): the operator model continuing, the PI loop and every policy
  through the deployable :class:`pplc.controller.Controller` on the raw rows
  (sensor faults included), for ``long_horizon_s``; the summary reports the
  first ``horizon_s`` and the whole.
- **Validity** (:mod:`pplc.evaluate.validity`): step responses of the
  learned model against the plant.

Writes ``summary.csv`` (long: controller, seed (−1: pooled or none), env,
horizon_s, metric, mean, lo, hi, n; the interval is a 95 % bootstrap over
starts, and over starts × seeds for the pooled rows), ``rollouts.parquet``
(every second of every rollout), ``validity.csv`` and the figures
``fig13_learned.png``, ``fig13_plant.png``, ``production_violations.png``,
``validity.png``. See ``docs/evaluation.md``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.agents.stage import WORLD_INPUTS, load_world
from pplc.evaluate.trajectory import ARRAYS, interval, measure
from pplc.io import UserInputError, read_json, save_figure, write_csv, write_parquet
from pplc.params import param, section
from pplc.plant.params import PlantParams
from pplc.stage import Input, Stage, StageResult

#: Noise seeds of the learned rollouts, one per start, the same for every controller.
NOISE_SEED_BASE = 20_000


@dataclass(frozen=True)
class Params:
    """Operator, PI, DDPG and TD3 from the same held-out starts, on the learned model and the plant."""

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
        (60, 120, 300), "Validity: the step is compared after these many seconds.", minimum=2
    )
    step_average_s: int = param(10, "Validity: the change is the mean of the hold's last seconds.", minimum=1)
    pipe_diameter_m: float | None = param(
        None,
        "Discharge pipe diameter for eq. 1 in the learned env; null: the plant's (unknown for own logs).",
        exclusive_minimum=0,
    )
    transition_noise: float = param(
        1.0, "The learned env's transition noise, as the agents trained.", config="agents.transition_noise"
    )
    sample_member: bool = param(False, "As the agents trained.", config="agents.sample_member")
    rate_limit_m_min_per_s: float | None = param(
        None, "As the agents trained.", exclusive_minimum=0, config="agents.rate_limit_m_min_per_s"
    )
    rate_limit_percentile: float = param(
        99.0,
        "As the agents trained.",
        exclusive_minimum=0,
        maximum=100,
        config="agents.rate_limit_percentile",
    )
    plant: PlantParams = section(PlantParams, "The embedded dredger (the plant: section).", config="plant")
    threads: int = param(
        2,
        "Processes of the plant rollouts (the rule's threads; one controller per task).",
        minimum=1,
        job=False,
    )


def heldout_starts(world, horizon: int, n: int) -> np.ndarray:
    """Up to ``n`` evenly spaced test rows ending a window in one run, dredging, ``horizon`` rows left."""
    from pplc.agents.fixed_starts import fixed_starts

    try:
        return fixed_starts(world, horizon, n, split="test")
    except ValueError as exc:
        raise UserInputError(f"{exc}; lower evaluate.horizon_s or hold out more logs") from None


def load_policies(paths) -> list[dict]:
    """Every policy file, in (algo, seed) order."""
    from pplc.controller.policy import load_policy

    return sorted((load_policy(p) for p in paths), key=lambda d: (d["algo"], d["seed"]))


def summarise(trajectories, spec, horizons: dict[str, list[int]]) -> pd.DataFrame:
    """Per controller × seed × env × horizon × metric: mean and 95 % interval over starts (long)."""
    per_run = []
    for tr in trajectories:
        for hz in horizons[tr.meta["env"]]:
            m = measure(tr.head(hz), spec)
            per_run.append(
                {**{k: tr.meta[k] for k in ("controller", "seed", "env", "start")}, "horizon_s": hz, **m}
            )
    runs = pd.DataFrame(per_run)
    metrics = [c for c in runs.columns if c not in ("controller", "seed", "env", "start", "horizon_s")]
    rows = []
    keys = ["controller", "env", "horizon_s"]
    for (ctrl, env, hz), g in runs.groupby(keys, sort=False):
        groups = [(-1, g)]
        seeds = sorted(s for s in g["seed"].unique() if s >= 0)
        if seeds:
            groups += [(s, g[g["seed"] == s]) for s in seeds]
        for seed, part in groups:
            for metric in metrics:
                mean, lo, hi, n = interval(part[metric])
                rows.append(
                    {"controller": ctrl, "seed": seed, "env": env, "horizon_s": hz, "metric": metric,
                     "mean": mean, "lo": lo, "hi": hi, "n": n}
                )  # fmt: skip
    return pd.DataFrame(rows)


def rollouts_frame(trajectories, concerns) -> pd.DataFrame:
    """Every second of every rollout (float32), for plotting and re-analysis."""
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
                    d[c] = v[:, i].astype(np.float32)
            else:
                d[key] = v.astype(np.float32) if v.dtype.kind == "f" else v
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


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``evaluate`` (see the module docstring)."""
    import torch

    from pplc.envs.vector import LearnedDredgerVectorEnv
    from pplc.evaluate import figures, learned

    torch.set_num_threads(1)  # the plant rollouts run in ``threads`` processes, one torch thread each
    t_start = time.perf_counter()
    outdir = Path(outdir)
    world = load_world(inputs)
    spec = world.spec
    policies = load_policies(inputs["policies"])
    starts = heldout_starts(world, params.horizon_s, params.starts)
    n = len(starts)
    on_plant = bool(inputs.get("summary"))
    plant_summary = read_json(inputs["summary"]) if on_plant else None
    diameter = params.pipe_diameter_m
    if diameter is None and on_plant:
        diameter = params.plant.vessel.pipeline.discharge_diameter_m
    pi_factory = _pi_factory(inputs, world, params)
    log(f"evaluate: {n} held-out starts, {len(policies)} policies, PI {'yes' if pi_factory else 'no'}, "
        f"plant {'yes' if on_plant else 'no (own logs)'}")  # fmt: skip

    # ---------------------------------------------------------------- learned env
    env_kw = dict(
        transition_noise=params.transition_noise,
        sample_member=params.sample_member,
        rate_limit_m_min_per_s=params.rate_limit_m_min_per_s,
        rate_limit_percentile=params.rate_limit_percentile,
    )
    envs = LearnedDredgerVectorEnv(n, world=world, horizon=params.horizon_s, **env_kw)
    amap = envs.action_map
    noise_seeds = [NOISE_SEED_BASE + i for i in range(n)]
    learned_ctrls = [("operator", -1, learned.operator_act(world, amap, starts))]
    if pi_factory:
        learned_ctrls.append(("pi", -1, learned.row_controller_act(pi_factory, world, amap, n)))
    learned_ctrls += [(p["algo"], int(p["seed"]), learned.policy_act(p["actor"])) for p in policies]
    trajectories = []
    for name, s, act in learned_ctrls:
        meta = {"controller": name, "seed": s, "env": "learned"}
        trajectories += learned.rollout(envs, starts, noise_seeds, act, params.horizon_s, diameter, meta)
    log(f"evaluate: learned env done ({time.perf_counter() - t_start:.0f} s)")

    horizons = {"learned": [params.horizon_s], "plant": sorted({params.horizon_s, params.long_horizon_s})}
    validity_df = None
    if on_plant:
        from pplc.evaluate.plant import replay

        plant, pstarts = replay(
            params.plant, int(plant_summary["seed"]), _plant_second(world, starts), params.warmup_s
        )
        log(f"evaluate: plant replayed to {len(pstarts)} starts ({time.perf_counter() - t_start:.0f} s)")
        trajectories += _plant_rollouts(
            inputs, params, plant, starts, pstarts, policies, pi_factory, log, workers=threads
        )
        log(f"evaluate: plant done ({time.perf_counter() - t_start:.0f} s)")
        validity_df = _validity(world, params, plant, starts, pstarts, amap, env_kw)
        log(f"evaluate: validity done ({time.perf_counter() - t_start:.0f} s)")

    summary = summarise(trajectories, spec, horizons)
    write_csv(outdir / "summary.csv", summary)
    write_parquet(outdir / "rollouts.parquet", rollouts_frame(trajectories, list(spec.concerns)))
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
    if validity_df is not None:
        write_csv(outdir / "validity.csv", validity_df)
        save_figure(outdir / "validity.png", figures.plot_validity(validity_df))
        artifacts += [outdir / "validity.csv", outdir / "validity.png"]
    metrics = _headline(summary, log)
    metrics["wall_seconds"] = time.perf_counter() - t_start
    return StageResult(metrics=metrics, params={"starts": [int(s) for s in starts]}, artifacts=artifacts)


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


def _pi_factory(inputs, world, params):
    """A factory of the fitted PI controller (``pi/controller.json``), or None when none is handed in."""
    if not inputs.get("pi"):
        return None
    from pplc.controller import PIController

    return lambda: PIController.load(inputs["pi"])


def _plant_second(world, rows) -> np.ndarray:
    """The plant second (log row of the raw logs) of codes rows: seconds since the log's start."""
    from pplc.plant.params import LOG_START

    ts = pd.to_datetime(world.frame["timestamp"].to_numpy()[np.asarray(rows)])
    return ((ts - pd.Timestamp(LOG_START)) // pd.Timedelta(seconds=1)).to_numpy().astype(int)


def _plant_rollouts(inputs, params, plant, starts, pstarts, policies, pi_factory, log, workers: int = 1):
    """Every controller from every start on the plant, controller by controller in ``workers`` processes.

    Each rollout restores the plant from its start's snapshot and resets its
    controller, so a controller's trajectories do not depend on which ran
    before it, nor in which process: the result is the same for any ``workers``.
    """
    from pplc.controller import Controller
    from pplc.evaluate import plant as P
    from pplc.plant.instruments import CHANNEL_NAMES

    max_sp = float(params.plant.vessel.swing.max_speed_m_min)
    ctrls = [("operator", -1, P.operator_controller)]
    if pi_factory:
        ctrls.append(("pi", -1, lambda st: P.row_controller(pi_factory(), st, CHANNEL_NAMES)))
    controllers = Controller.for_policies(
        policies, inputs["sdae"], inputs["channels"], inputs["ingest_report"], inputs["logs"]
    )
    for p, ctrl in zip(policies, controllers):
        ctrls.append((p["algo"], int(p["seed"]), lambda st, c=ctrl: P.row_controller(c, st, CHANNEL_NAMES)))

    def controller_rollouts(i: int):
        name, s, make = ctrls[i]
        t0, out = time.perf_counter(), []
        for row, st in zip(starts, pstarts):
            meta = {"controller": name, "seed": s, "env": "plant", "log_row": int(row)}
            tr = P.run_controller(plant, st, make(st), params.long_horizon_s, max_sp, meta)
            tr.meta["start"] = int(row)  # the codes row, as in the learned env
            out.append(tr)
        return out, time.perf_counter() - t0

    out = []
    for (name, s, _), (trs, secs) in zip(ctrls, map_forked(controller_rollouts, len(ctrls), workers)):
        log(f"evaluate: plant {name} seed {s}: {len(starts)} starts in {secs:.0f} s")
        out += trs
    return out


_TASK = None  # the function the forked workers of map_forked call (inherited, never pickled)


def _run_task(i: int):
    return _TASK(i)


def map_forked(fn, n: int, workers: int) -> list:
    """``[fn(0), ..., fn(n - 1)]``, in ``workers`` forked processes when more than one.

    Forked, the workers inherit ``fn`` with everything it closes over (the
    plant, its snapshots, the loaded controllers): nothing is pickled on the
    way in, only the results come back, in order.
    """
    global _TASK
    if workers <= 1 or n <= 1:
        return [fn(i) for i in range(n)]
    import multiprocessing

    _TASK = fn
    try:
        with multiprocessing.get_context("fork").Pool(min(workers, n)) as pool:
            return pool.map(_run_task, range(n), chunksize=1)
    finally:
        _TASK = None


def _validity(world, params, plant, starts, pstarts, amap, env_kw):
    from pplc.envs.vector import LearnedDredgerVectorEnv
    from pplc.evaluate import validity

    holds = sorted(params.step_holds_s)
    plant_out = validity.plant_steps(plant, pstarts, amap, params.step_factors, holds, params.step_average_s)
    envs = LearnedDredgerVectorEnv(
        len(starts), world=world, horizon=max(holds), **{**env_kw, "transition_noise": 0.0}
    )
    learned_out = validity.learned_steps(
        envs, starts, amap, params.step_factors, holds, params.step_average_s
    )
    channels = ["concentration", *world.spec.channels]
    return validity.validity_table(plant_out, learned_out, channels)


STAGE = Stage(
    name="evaluate",
    help="operator, PI, DDPG and TD3 from held-out starts on the learned model and the plant (source §5.3)",
    inputs={
        **WORLD_INPUTS,
        "policies": Input("agents/{algo}/seed{s}/policy.pt of every algorithm and seed", many=True),
        "ingest_report": Input("clean/report.json (ingest's repairs the controller applies online)"),
        "logs": Input("clean/logs.parquet (the training rows the controller's guard is fitted on)"),
        "pi": Input("pi/controller.json (the fitted PI loop)", optional=True),
        "summary": Input("raw/summary.json (the logs are the plant's: evaluate on it)", optional=True),
    },
    params=Params,
    run=run,
    config_section="evaluate",
)
