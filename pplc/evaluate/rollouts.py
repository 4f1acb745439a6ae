"""The ``evaluate-rollouts`` stage: one controller from every held-out start, learned env and plant (§5.3).

One job per controller (the rule's ``{controller}`` wildcard): ``operator``
(its logged setpoints on the learned env, the operator model continuing on
the plant), ``pi`` (the fitted PI loop), or an algorithm (``td3``, ``ddpg``,
``td3bc``, ``iql``), whose every seed's policy is handed in. The jobs of the
operator, the PI loop, DDPG and the offline baselines run while TD3 is still
training; only TD3's waits for it (``docs/performance.md``).

What one job does, for its controller:

- **Starts** (:func:`heldout_starts`): ``evaluate.starts`` evenly spaced rows
  of the held-out (test) split that end a window of the model's length inside
  one run, with the operator dredging and ``horizon_s`` rows of the run left.
  Every job computes the same rows from the same files.
- **Learned env** (:mod:`pplc.evaluate.learned`): ``horizon_s`` steps with the
  agents' transition noise and the same noise seeds (``NOISE_SEED_BASE`` +
  start index) in every job, so each controller meets the same noise.
- **Plant** (:mod:`pplc.evaluate.plant`, only when the logs are the embedded
  dredger's): the plant is replayed to each start, then every (policy, start)
  rollout of ``long_horizon_s`` runs from the start's snapshot through the
  deployable :class:`pplc.controller.Controller` on the raw rows, in
  ``threads`` forked processes. Each rollout restores its snapshot and
  resets its controller, so the result does not depend on the order, the
  process, or which other controllers a job holds.

Writes ``<outdir>/<controller>.parquet``: every second of every rollout in
float64 (columns of ``eval/rollouts.parquet`` plus ``h0_<concern>``, the
safety channels at the start), which the ``evaluate`` stage merges.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.envs.inputs import WORLD_INPUTS, load_world
from pplc.envs.options import WorldOptions
from pplc.envs.policy import decision_interval
from pplc.evaluate.stage import Params as EvaluateParams
from pplc.evaluate.stage import rollouts_frame
from pplc.io import UserInputError, read_json, write_parquet
from pplc.params import param
from pplc.stage import Input, Stage, StageResult

#: Noise seeds of the learned rollouts, one per start, the same for every controller.
NOISE_SEED_BASE = 20_000


@dataclass(frozen=True)
class Params(EvaluateParams):
    """Every controller from the same held-out starts, on the learned model and the plant."""

    # The evaluation's keys (``evaluate:``, shared with ``evaluate`` and ``evaluate-validity``), and:

    controller: str = param(
        "operator",
        "Controller of this job (the rule's wildcard): operator, pi or an algorithm; NAME+guard wraps it in "
        "the predictive guard (plant only).",
        config=None,
    )
    guarded: tuple[str, ...] = param(
        ("pi", "td3"),
        "Controllers also evaluated inside the predictive guard (rows NAME+guard, on the plant only).",
        job=False,
    )


def heldout_starts(world, horizon: int, n: int) -> np.ndarray:
    """Up to ``n`` evenly spaced test rows ending a window in one run, dredging, ``horizon`` rows left."""
    from pplc.envs.starts import fixed_starts

    try:
        return fixed_starts(world, horizon, n, split="test")
    except ValueError as exc:
        raise UserInputError(f"{exc}; lower evaluate.horizon_s or hold out more logs") from None


def load_policies(paths) -> list[dict]:
    """Every policy file, in (algo, seed) order."""
    from pplc.controller.policy import load_policy

    return sorted((load_policy(p) for p in paths), key=lambda d: (d["algo"], d["seed"]))


def plant_second(world, rows) -> np.ndarray:
    """The plant second (log row of the raw logs) of codes rows: seconds since the log's start."""
    from pplc.plant.params import LOG_START

    ts = pd.to_datetime(world.frame["timestamp"].to_numpy()[np.asarray(rows)])
    return ((ts - pd.Timestamp(LOG_START)) // pd.Timedelta(seconds=1)).to_numpy().astype(int)


def env_kwargs(params) -> dict:
    """The learned env's settings, as the agents trained: the world's options (not the training's)."""
    return WorldOptions.of(params).env_kwargs()


GUARD_SUFFIX = "+guard"


def split_guard(name: str) -> tuple[str, bool]:
    """``"td3+guard"`` → ``("td3", True)``; ``"td3"`` → ``("td3", False)``."""
    if name.endswith(GUARD_SUFFIX):
        return name[: -len(GUARD_SUFFIX)], True
    return name, False


def _controllers(name: str, inputs, policies: list[dict]):
    """(name, seed, policy or None) per controller of this job (``name`` without the guard suffix)."""
    if name in ("operator", "pi"):
        if policies:
            raise UserInputError(f"evaluate-rollouts: controller {name!r} takes no --policies")
        if name == "pi" and not inputs.get("pi"):
            raise UserInputError("evaluate-rollouts: controller 'pi' needs --pi (pi/controller.json)")
        return [(name, -1, None)]
    if not policies:
        raise UserInputError(f"evaluate-rollouts: controller {name!r} needs its policies (--policies)")
    algos = sorted({p["algo"] for p in policies})
    if algos != [name]:
        handed = ", ".join(algos)
        raise UserInputError(f"evaluate-rollouts: controller {name!r} was handed policies of {handed}")
    return [(p["algo"], int(p["seed"]), p) for p in policies]


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``evaluate-rollouts`` (see the module docstring)."""
    import torch

    from pplc.envs.vector import LearnedDredgerVectorEnv
    from pplc.evaluate import learned

    torch.set_num_threads(1)  # the plant rollouts run in ``threads`` processes, one torch thread each
    t_start = time.perf_counter()
    world = load_world(inputs, params.bounded)
    base, guarded = split_guard(params.controller)
    if guarded and (base == "operator" or not inputs.get("forecast")):
        raise UserInputError(
            f"evaluate-rollouts: {params.controller!r} needs --forecast and a controller to guard"
        )
    ctrls = _controllers(base, inputs, load_policies(inputs.get("policies") or []))
    starts = heldout_starts(world, params.horizon_s, params.starts)
    n = len(starts)
    on_plant = bool(inputs.get("summary"))
    diameter = params.pipe_diameter_m
    if diameter is None and on_plant:
        diameter = params.plant.vessel.pipeline.discharge_diameter_m
    log(f"evaluate-rollouts {params.controller}: {n} held-out starts, {len(ctrls)} controller(s), "
        f"plant {'yes' if on_plant else 'no (own logs)'}")  # fmt: skip

    envs = LearnedDredgerVectorEnv(n, world=world, horizon=params.horizon_s, **env_kwargs(params))
    amap = envs.action_map
    noise_seeds = [NOISE_SEED_BASE + i for i in range(n)]
    trajectories = []
    # the guard acts on physical rows, which the learned world has only decoded: judged on the plant
    for name, s, policy in [] if guarded else ctrls:
        if name == "operator":
            act = learned.operator_act(world, amap, starts)
        elif name == "pi":
            act = learned.row_controller_act(_pi_factory(inputs), world, amap, n)
        else:
            act = learned.policy_act(policy["actor"], decision_interval(policy))
        meta = {"controller": name, "seed": s, "env": "learned"}
        trajectories += learned.rollout(envs, starts, noise_seeds, act, params.horizon_s, diameter, meta)
    log(f"evaluate-rollouts {params.controller}: learned env done ({time.perf_counter() - t_start:.0f} s)")

    if on_plant:
        from pplc.evaluate.plant import replay

        plant_summary = read_json(inputs["summary"])
        history = params.warmup_s
        if guarded:  # the guard's line model looks further back than a controller's warm-up
            history = max(history, _forecast(inputs).history_s)
        if world.line_memory is not None and any(p is not None for _, _, p in ctrls):
            history = max(history, world.line_memory.history_s)  # the policies' line memory (primed)
        rows = plant_second(world, starts)
        plant, pstarts = replay(params.plant, int(plant_summary["seed"]), rows, history)
        log(f"evaluate-rollouts {params.controller}: plant replayed to {len(pstarts)} starts "
            f"({time.perf_counter() - t_start:.0f} s)")  # fmt: skip
        trajectories += plant_rollouts(
            inputs, params, plant, starts, pstarts, ctrls, log, workers=threads, guarded=guarded
        )
        log(f"evaluate-rollouts {params.controller}: plant done ({time.perf_counter() - t_start:.0f} s)")

    outdir = Path(outdir)
    path = outdir / f"{params.controller}.parquet"
    write_parquet(path, part_frame(trajectories, list(world.spec.concerns)))
    wall = time.perf_counter() - t_start
    return StageResult(
        metrics={"wall_seconds": wall, "rollouts": float(len(trajectories))},
        params={"starts": [int(s) for s in starts], "controller": params.controller},
    )


def part_frame(trajectories, concerns) -> pd.DataFrame:
    """Every second of every rollout in float64, with the safety channels at its start (``h0_*``)."""
    frame = rollouts_frame(trajectories, concerns, dtype=np.float64)
    counts = [len(tr) for tr in trajectories]
    h0 = np.repeat(np.array([np.asarray(tr.h0, dtype=float) for tr in trajectories]), counts, axis=0)
    for i, c in enumerate(concerns):
        frame[f"h0_{c}"] = h0[:, i]
    return frame


def _pi_factory(inputs):
    """A factory of the fitted PI controller (``pi/controller.json``)."""
    from pplc.controller import PIController

    return lambda: PIController.load(inputs["pi"])


def _forecast(inputs):
    from pplc.controller.forecast import LineForecast

    return LineForecast.from_dict(read_json(inputs["forecast"]))


def _guard_factory(inputs, make):
    """``make()`` wrapped in the predictive guard (``forecast/model.json``, the reward's thresholds)."""
    from pplc.controller.predictive import PredictiveGuard
    from pplc.reward.spec import RewardSpec

    forecast, thresholds = _forecast(inputs), RewardSpec.load(inputs["reward"]).threshold
    return lambda: PredictiveGuard(make(), forecast, thresholds)


def plant_rollouts(inputs, params, plant, starts, pstarts, ctrls, log, workers: int = 1, guarded=False):
    """Every (controller, start) rollout on the plant, in ``workers`` forked processes.

    Each rollout restores the plant from its start's snapshot and resets its
    controller, so a trajectory does not depend on which rollout ran before
    it, nor in which process: the result is the same for any ``workers``.
    """
    from pplc.controller import Controller
    from pplc.evaluate import plant as P
    from pplc.plant.instruments import CHANNEL_NAMES

    max_sp = float(params.plant.vessel.swing.max_speed_m_min)
    policies = [p for _, _, p in ctrls if p is not None]
    deployed = {}
    if policies:
        loaded = Controller.for_policies(
            policies, inputs["sdae"], inputs["channels"], inputs["ingest_report"], inputs["logs"]
        )
        deployed = {(p["algo"], int(p["seed"])): c for p, c in zip(policies, loaded)}

    warmup = params.warmup_s

    def maker(name, s):
        if name == "operator":
            return P.operator_controller
        make = _pi_factory(inputs) if name == "pi" else (lambda: deployed[(name, s)])
        if guarded:
            make = _guard_factory(inputs, make)
        return lambda st: P.row_controller(make(), st, CHANNEL_NAMES, warmup)

    makers = [(name, s, maker(name, s)) for name, s, _ in ctrls]
    tasks = [(c, j) for c in range(len(makers)) for j in range(len(starts))]

    def one_rollout(i: int):
        c, j = tasks[i]
        name, s, make = makers[c]
        t0 = time.perf_counter()
        label = name + GUARD_SUFFIX if guarded else name
        meta = {"controller": label, "seed": s, "env": "plant", "log_row": int(starts[j])}
        tr = P.run_controller(plant, pstarts[j], make(pstarts[j]), params.long_horizon_s, max_sp, meta)
        tr.meta["start"] = int(starts[j])  # the codes row, as in the learned env
        return tr, time.perf_counter() - t0

    results = map_forked(one_rollout, len(tasks), workers)
    for c, (name, s, _) in enumerate(makers):
        secs = sum(t for (cc, _), (_, t) in zip(tasks, results) if cc == c)
        label = name + GUARD_SUFFIX if guarded else name
        log(f"evaluate-rollouts: plant {label} seed {s}: {len(starts)} starts in {secs:.0f} s (summed)")
    return [tr for tr, _ in results]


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


STAGE = Stage(
    name="evaluate-rollouts",
    help="one controller from the held-out starts on the learned model and the plant (source §5.3)",
    inputs={
        **WORLD_INPUTS,
        "policies": Input(
            "agents|offline/{algo}/seed{s}/policy.pt of this algorithm, every seed", many=True, optional=True
        ),  # fmt: skip
        "ingest_report": Input("clean/report.json (ingest's repairs the controller applies online)"),
        "logs": Input("clean/logs.parquet (the training rows the controller's guard is fitted on)"),
        "pi": Input("pi/controller.json (the fitted PI loop; controller pi)", optional=True),
        "forecast": Input(
            "forecast/model.json (the predictive guard's line model; controller NAME+guard)", optional=True
        ),
        "summary": Input("raw/summary.json (the logs are the plant's: evaluate on it)", optional=True),
    },
    params=Params,
    run=run,
    threads=True,
    config_section="evaluate",
)
