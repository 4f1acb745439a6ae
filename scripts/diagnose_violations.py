"""What precedes a controller's low flow velocity on the plant, and whether the learned world foresaw it.

    .venv/bin/python scripts/diagnose_violations.py --results results
    .venv/bin/python scripts/diagnose_violations.py --results results --controller td3 \\
        --config config.yaml --out diagnosis.json

Only for a run on the embedded dredger's logs (``data: plant``), after its ``evaluate`` stage. It reads
``eval/rollouts.parquet`` (every second of every rollout), the reward's thresholds and the learned world,
and reports for the controller's rollouts on the plant over the long horizon (the hour), every seed and
start pooled, beside the operator's from the same starts:

- **violations**: the seconds beyond each concern's safety threshold and with the line blocked, mean
  per rollout (and per seed);
- **before a low-velocity second**: the mean setpoint over the preceding 60 s and 300 s, the Cv at that
  second, and the *line mean*, the mean Cv over the preceding transit time of the discharge line
  (``--transit-s``, 490 s on the default plant: the mixture that fills the line, whose mean density
  sets its resistance); for the controller's low-velocity seconds and all its seconds, the operator's
  seconds and the operator's low-velocity seconds; the controller's low-velocity seconds also without
  those of a blocked line (the velocity near zero). Only seconds with every window inside the rollout
  count (from ``max(300, transit)`` s on); the low-velocity seconds before are counted as left out;
- **lead**: a level of the line mean (``--level``; default the median line mean at the onsets of the
  operator's low-velocity episodes) and, per low-velocity episode of the controller, the seconds from
  the line mean's crossing above that level (the start of the stretch above it that holds at the onset)
  to the onset; the median over the episodes, and how many onsets came with the line mean below it;
- **what the learned world predicted**: the controller's plant setpoints from each held-out start,
  replayed open-loop for the learned env's horizon (``evaluate.horizon_s``) in the learned env built as
  the evaluation builds it (same world, env settings and noise seeds; setpoints through the env's
  action map, rate limit included), and the same for the operator's. Reported: the share of the plant's
  low-velocity seconds in that horizon the learned world also has below the threshold (at the same
  second, and within ±60 s), the share of the learned world's that the plant has, and the mean
  velocity and Cv of both at 60, 300 and 500 s.

The results root is only read; ``--out`` writes the same numbers as JSON (atomically).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.evaluate.figures import LINE_TRANSIT_S as TRANSIT_S  # the line mean's window, as the figure's
from pplc.evaluate.figures import preceding_mean
from pplc.io import UserInputError, write_json

WINDOWS_S = (60, 300)  # the setpoint's preceding means
NEAR_S = 60  # "within ±60 s" of a plant second
AT_S = (60, 300, 500)  # seconds of the learned replay compared with the plant


def feature_names(windows=WINDOWS_S) -> list[str]:
    """The statistics of a second, in the report's order."""
    return [*(f"setpoint_{w}s_m_min" for w in windows), "cv_pct", "line_cv_pct"]


def _inputs(root: Path, replay: bool = True) -> dict[str, Path]:
    """The files read (the learned world's only for the replay); a missing one is one line."""
    paths = {"rollouts": root / "eval/rollouts.parquet", "reward": root / "reward/spec.json"}
    if replay:
        paths.update(
            codes=root / "sdae/codes.parquet",
            sdae=root / "sdae/model.pt",
            dynamics=root / "dynamics/improved/model.pt",
            channels=root / "clean/channels.csv",
        )
    for path in paths.values():
        if not path.is_file():
            raise UserInputError(
                "not found; run the workflow on the plant's logs up to evaluate first", file=path
            )
    return paths


# --------------------------------------------------------------------------- the statistics


def features(setpoint, cv, transit_s: int = TRANSIT_S, windows=WINDOWS_S) -> dict[str, np.ndarray]:
    """Per second of one rollout: the setpoint's preceding means, the Cv, and the line mean (see above)."""
    out = {f"setpoint_{w}s_m_min": preceding_mean(setpoint, w) for w in windows}
    out["cv_pct"] = np.asarray(cv, dtype=float)
    out["line_cv_pct"] = preceding_mean(cv, transit_s)
    return out


def onsets(mask) -> np.ndarray:
    """The indices where a stretch of ``mask`` begins (index 0 included when it holds there)."""
    m = np.asarray(mask, dtype=bool)
    return np.flatnonzero(m & ~np.concatenate([[False], m[:-1]]))


def rollouts_of(frame: pd.DataFrame, spec, controller: str, transit_s: int, windows=WINDOWS_S) -> list[dict]:
    """Per plant rollout of ``controller`` (by seed, then start): its arrays, low-velocity mask, features."""
    i_vel = list(spec.concerns).index("velocity")
    part = frame[frame["controller"] == controller]
    out = []
    for (seed, start), g in part.groupby(["seed", "start"], sort=True, observed=True):
        g = g.sort_values("t_s")
        h = g[list(spec.concerns)].to_numpy(dtype=float)
        viol = spec.violations(h)
        sp, cv = g["setpoint_m_min"].to_numpy(dtype=float), g["concentration_pct"].to_numpy(dtype=float)
        out.append(
            {
                "seed": int(seed),
                "start": int(start),
                "setpoint": sp,
                "cv": cv,
                "velocity": h[:, i_vel],
                "violations": viol,
                "low": viol[:, i_vel],
                "blocked": g["blocked"].to_numpy(dtype=bool) if "blocked" in g else np.zeros(len(g), bool),
                "features": features(sp, cv, transit_s, windows),
            }
        )
    return out


def _summary(values: np.ndarray) -> dict:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {"n": 0, "mean": None, "median": None}
    return {"n": int(len(v)), "mean": float(v.mean()), "median": float(np.median(v))}


def _kept(run: dict, which: str, first: int) -> np.ndarray:
    """The seconds of ``run`` a statistic counts, from ``first`` on: its low-velocity ones (``which="low"``),
    those with the line not blocked (``"low_unblocked"``), or all (``"all"``)."""
    keep = run["low"].copy() if which.startswith("low") else np.ones(len(run["low"]), dtype=bool)
    if which == "low_unblocked":
        keep &= ~run["blocked"]
    keep[:first] = False
    return keep


def preceding(runs: list[dict], which: str, first: int) -> dict:
    """The features' mean and median over the seconds ``t >= first`` of ``runs`` that :func:`_kept` keeps;
    with the low-velocity seconds before ``first`` counted as left out."""
    picked = {k: [] for k in runs[0]["features"]} if runs else {}
    left_out = 0
    for r in runs:
        left_out += int(_kept(r, which, 0)[:first].sum()) if which != "all" else 0
        keep = _kept(r, which, first)
        for k in picked:
            picked[k].append(r["features"][k][keep])
    out = {k: _summary(np.concatenate(v)) for k, v in picked.items()}
    out["seconds"] = int(sum(len(v) for v in picked.get("cv_pct", [])))
    out["blocked_seconds"] = int(sum((r["blocked"] & _kept(r, which, first)).sum() for r in runs))
    if which != "all":
        out["left_out_before_full_windows"] = left_out
    return out


def operator_level(runs: list[dict], first: int) -> tuple[float, str]:
    """The median line mean at the onsets (from ``first`` on) of the operator's low-velocity episodes;
    without one, the 95th percentile of the operator's line mean."""
    at = [r["features"]["line_cv_pct"][t] for r in runs for t in onsets(r["low"]) if t >= first]
    at = np.asarray(at, dtype=float)
    at = at[np.isfinite(at)]
    if len(at):
        return float(np.median(at)), f"median line mean at the operator's {len(at)} low-velocity onsets"
    line = np.concatenate([r["features"]["line_cv_pct"][first:] for r in runs] or [np.array([])])
    line = line[np.isfinite(line)]
    if not len(line):
        return float("nan"), "no second with a full line window"
    why = "95th percentile of the operator's line mean (no low-velocity onset)"
    return float(np.percentile(line, 95)), why


def leads(runs: list[dict], level: float, first: int) -> dict:
    """Per low-velocity onset (from ``first`` on): seconds since the line mean rose above ``level``."""
    values, censored, below, n = [], 0, 0, 0
    for r in runs:
        line = r["features"]["line_cv_pct"]
        above = np.isfinite(line) & (line >= level)
        above[:first] = False
        t = np.arange(len(above))
        since = np.maximum.accumulate(np.where(above, -1, t)) + 1  # where the stretch above at t began
        for t0 in onsets(r["low"]):
            if t0 < first:
                continue
            n += 1
            if not above[t0]:
                below += 1
                continue
            censored += int(since[t0] == first)  # above since the first full window: a lower bound
            values.append(t0 - since[t0])
    v = np.asarray(values, dtype=float)
    q = np.percentile(v, [25, 50, 75]).tolist() if len(v) else [None] * 3
    return {
        "onsets": n,
        "line_below_level_at_onset": below,
        "line_above_level_at_onset": len(values),
        "lead_s_median": q[1],
        "lead_s_quartiles": [q[0], q[2]],
        "censored": censored,
    }


def violation_seconds(runs: list[dict], concerns) -> dict:
    """Mean seconds per rollout beyond each concern's threshold (and any), pooled and per seed."""
    per = pd.DataFrame(
        [
            {
                "seed": r["seed"],
                **dict(zip(concerns, r["violations"].sum(axis=0))),
                "any": r["violations"].any(axis=1).sum(),
                "blocked": r["blocked"].sum(),
            }
            for r in runs
        ]
    )
    cols = [*concerns, "any", "blocked"]
    out = {"rollouts": len(per), "mean": {c: float(per[c].mean()) for c in cols}}
    seeds = sorted(per["seed"].unique())
    if len(seeds) > 1 or seeds[0] >= 0:
        out["per_seed"] = {
            int(s): {c: float(per.loc[per["seed"] == s, c].mean()) for c in cols} for s in seeds
        }
    return out


# --------------------------------------------------------------------------- the learned world's replay


def replay_in_learned(paths, params, runs: list[dict], horizon: int) -> list[np.ndarray]:
    """The learned world's (velocity, Cv, setpoint) of each run's first ``horizon`` plant setpoints,
    open-loop, from its start with the evaluation's noise seed; arrays (horizon, 3) in the runs' order."""
    import torch

    from pplc.envs.inputs import load_world
    from pplc.envs.vector import LearnedDredgerVectorEnv
    from pplc.evaluate import learned
    from pplc.evaluate.rollouts import NOISE_SEED_BASE, env_kwargs, heldout_starts

    torch.set_num_threads(1)
    world = load_world(paths, params.bounded)
    order = {int(s): i for i, s in enumerate(heldout_starts(world, params.horizon_s, params.starts))}
    missing = sorted({r["start"] for r in runs} - set(order))
    if missing:
        raise UserInputError(
            f"start row(s) {missing[:5]} of the rollouts are not the config's held-out starts; "
            "pass the --config the run used"
        )
    short = [r for r in runs if len(r["setpoint"]) < horizon]
    if short:
        raise UserInputError(f"a plant rollout is shorter than the learned horizon ({horizon} s)")
    starts = np.array([r["start"] for r in runs])
    seeds = [NOISE_SEED_BASE + order[r["start"]] for r in runs]
    envs = LearnedDredgerVectorEnv(len(runs), world=world, horizon=horizon, **env_kwargs(params))
    plan = np.stack([r["setpoint"][:horizon] for r in runs], axis=1)  # (horizon, N)
    amap = envs.action_map

    def act(k, obs, info):
        return amap.to_action(plan[k]).reshape(-1, 1).astype(np.float32)

    trs = learned.rollout(envs, starts, seeds, act, horizon)
    i_vel = list(world.spec.concerns).index("velocity")
    return [np.column_stack([tr.h[:, i_vel], tr.concentration_pct, tr.setpoint_m_min]) for tr in trs]


def _share(mask, of) -> float | None:
    """The share of the seconds ``of`` where ``mask`` holds; None without any."""
    n = int(of.sum())
    return float((mask & of).sum() / n) if n else None


def _near(mask: np.ndarray, s: int = NEAR_S) -> np.ndarray:
    """Per row: the seconds within ±``s`` of one where ``mask`` holds."""
    return np.stack([np.convolve(m.astype(float), np.ones(2 * s + 1), mode="same") > 0 for m in mask])


def compare_replay(runs: list[dict], replayed: list[np.ndarray], threshold: float, horizon: int) -> dict:
    """The plant's low-velocity seconds in ``horizon`` against the learned world's, and the means at AT_S
    (the velocity's threshold is a lower one)."""
    plant = {
        "velocity": np.stack([r["velocity"][:horizon] for r in runs]),
        "cv": np.stack([r["cv"][:horizon] for r in runs]),
        "setpoint": np.stack([r["setpoint"][:horizon] for r in runs]),
    }
    model = {
        key: np.stack([x[:, j] for x in replayed]) for j, key in enumerate(("velocity", "cv", "setpoint"))
    }
    plant_low, model_low = np.stack([r["low"][:horizon] for r in runs]), model["velocity"] < threshold
    at = sorted({s for s in AT_S if s <= horizon} | {horizon})

    def means(key):
        pairs = {"plant": plant[key], "learned": model[key]}
        return {int(s): {k: float(v[:, s - 1].mean()) for k, v in pairs.items()} for s in at}

    return {
        "rollouts": len(runs),
        "horizon_s": horizon,
        "plant_low_s": int(plant_low.sum()),
        "learned_low_s": int(model_low.sum()),
        "plant_low_also_learned_same_s": _share(model_low, plant_low),
        "plant_low_also_learned_within_60s": _share(_near(model_low), plant_low),
        "learned_low_also_plant_within_60s": _share(_near(plant_low), model_low),
        "velocity_m_s": means("velocity"),
        "cv_pct": means("cv"),
        "setpoint_abs_diff_m_min": float(np.mean(np.abs(model["setpoint"] - plant["setpoint"]))),
    }


# --------------------------------------------------------------------------- the report


def diagnose(
    root: Path,
    controller: str,
    params,
    transit_s: int = TRANSIT_S,
    level: float | None = None,
    replay: bool = True,
    windows=WINDOWS_S,
) -> dict:
    """Everything the script prints, as a JSON-able dict."""
    from pplc.reward.spec import RewardSpec

    paths = _inputs(root, replay)
    spec = RewardSpec.load(paths["reward"])
    if "velocity" not in spec.concerns:
        raise UserInputError("the reward has no 'velocity' concern", file=paths["reward"])
    columns = [
        "controller",
        "seed",
        "env",
        "start",
        "t_s",
        "setpoint_m_min",
        "concentration_pct",
        *spec.concerns,
    ]
    import pyarrow.parquet as pq

    if "blocked" in pq.read_schema(paths["rollouts"]).names:  # the plant's blockages (their seconds)
        columns.append("blocked")
    try:
        frame = pd.read_parquet(paths["rollouts"], columns=columns, filters=[("env", "==", "plant")])
    except (KeyError, ValueError) as exc:  # a column the file lacks
        raise UserInputError(f"not the evaluate stage's rollouts ({exc})", file=paths["rollouts"]) from None
    frame["controller"] = frame["controller"].astype(str)
    names = sorted(frame["controller"].unique())
    if not len(frame):
        raise UserInputError(
            "no plant rows (own logs?): the diagnosis needs the embedded dredger's", file=paths["rollouts"]
        )
    for name in {controller, "operator"}:
        if name not in names:
            raise UserInputError(
                f"no plant rows of {name!r} (there are: {', '.join(names)})", file=paths["rollouts"]
            )
    ctrl = rollouts_of(frame, spec, controller, transit_s, windows)
    oper = rollouts_of(frame, spec, "operator", transit_s, windows)
    hour = int(max(len(r["low"]) for r in ctrl))
    first = max(*windows, transit_s)
    threshold = float(spec.threshold[list(spec.concerns).index("velocity")])
    if level is None:
        level, level_source = operator_level(oper, first)
    else:
        level_source = "--level"
    out = {
        "results": str(root),
        "controller": controller,
        "hour_s": hour,
        "velocity_threshold_m_s": threshold,
        "transit_s": transit_s,
        "windows_s": [int(w) for w in windows],
        "first_full_window_s": first + 1,
        "violation_s": {
            controller: violation_seconds(ctrl, spec.concerns),
            "operator": violation_seconds(oper, spec.concerns),
        },
        "preceding": {
            f"{controller}_low": preceding(ctrl, "low", first),
            f"{controller}_low_unblocked": preceding(ctrl, "low_unblocked", first),
            f"{controller}_all": preceding(ctrl, "all", first),
            "operator_all": preceding(oper, "all", first),
            "operator_low": preceding(oper, "low", first),
        },
        "lead": {
            "level_line_cv_pct": level,
            "level_from": level_source,
            controller: leads(ctrl, level, first),
            "operator": leads(oper, level, first),
        },
    }
    if replay:
        horizon = int(params.horizon_s)
        out["learned_replay"] = {
            name: compare_replay(runs, replay_in_learned(paths, params, runs, horizon), threshold, horizon)
            for name, runs in ((controller, ctrl), ("operator", oper))
        }
    return out


def _f(x, fmt=".2f") -> str:
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


def lines(d: dict) -> list[str]:
    """The report, line by line."""
    c = d["controller"]
    out = [f"{c} against the operator on the plant, {d['hour_s']} s from each start ({d['results']})", ""]
    out.append("seconds beyond the safety threshold (and with the line blocked), mean per rollout:")
    concerns = list(d["violation_s"][c]["mean"])
    out.append("  " + " " * 22 + "".join(f"{k:>16}" for k in concerns))
    rows = [(f"{c} (n={d['violation_s'][c]['rollouts']})", d["violation_s"][c]["mean"])]
    rows += [(f"  seed {s}", v) for s, v in d["violation_s"][c].get("per_seed", {}).items()]
    rows.append(
        (f"operator (n={d['violation_s']['operator']['rollouts']})", d["violation_s"]["operator"]["mean"])
    )
    out += ["  " + f"{name:<22}" + "".join(f"{_f(v[k], '.0f'):>16}" for k in concerns) for name, v in rows]
    out += [
        "",
        f"before a second (from {d['first_full_window_s']} s on; line = mean Cv over the preceding "
        f"{d['transit_s']} s), mean [median]:",
    ]
    names = feature_names(d["windows_s"])
    heads = ("seconds", *(f"setpoint {w} s" for w in d["windows_s"]), "Cv", "line Cv")
    out.append("  " + " " * 26 + "".join(f"{h:>17}" for h in heads))
    for name, p in d["preceding"].items():
        cells = [f"{p['seconds']:>17}"]
        cells += [f"{_f(p[k]['mean'], '.2f') + ' [' + _f(p[k]['median'], '.1f') + ']':>17}" for k in names]
        extra = f"  ({p['blocked_seconds']} of them blocked"
        if "left_out_before_full_windows" in p:
            extra += f"; {p['left_out_before_full_windows']} earlier left out"
        extra += ")"
        out.append("  " + f"{name.replace('_', ' '):<26}" + "".join(cells) + extra)
    lead = d["lead"]
    out += ["", f"lead: line Cv level {_f(lead['level_line_cv_pct'])} % ({lead['level_from']})"]
    for name in (c, "operator"):
        x = lead[name]
        q = x["lead_s_quartiles"]
        out.append(
            f"  {name:<10} {x['onsets']} low-velocity onsets, {x['line_above_level_at_onset']} with the line "
            f"above the level ({x['line_below_level_at_onset']} below)"
        )
        if x["line_above_level_at_onset"]:
            out.append(
                f"  {'':<10} the line crossed it a median {_f(x['lead_s_median'], '.0f')} s before the onset "
                f"(quartiles {_f(q[0], '.0f')}-{_f(q[1], '.0f')}; {x['censored']} above since the first full "
                "window: a lower bound)"
            )
    if "learned_replay" in d:
        out += ["", "the plant's setpoints replayed open-loop in the learned world from the same starts:"]
        thr = d["velocity_threshold_m_s"]
        for name, r in d["learned_replay"].items():
            same, near = r["plant_low_also_learned_same_s"], r["plant_low_also_learned_within_60s"]
            back = r["learned_low_also_plant_within_60s"]
            out += [
                f"  {name:<10} {r['rollouts']} rollouts × {r['horizon_s']} s: below {thr:.2f} m/s the plant "
                f"{r['plant_low_s']} s, the learned world {r['learned_low_s']} s;",
                f"  {'':<10} of the plant's, the learned world has {_f(same, '.0%')} at the same second, "
                f"{_f(near, '.0%')} within ±60 s; of the learned world's, the plant {_f(back, '.0%')} "
                "within ±60 s",
            ]
            vel = ", ".join(
                f"{s} s {v['plant']:.2f}/{v['learned']:.2f}" for s, v in r["velocity_m_s"].items()
            )
            cv = ", ".join(f"{s} s {v['plant']:.1f}/{v['learned']:.1f}" for s, v in r["cv_pct"].items())
            out += [
                f"  {'':<10} mean velocity plant/learned (m/s): {vel}",
                f"  {'':<10} mean Cv plant/learned (%): {cv}",
                f"  {'':<10} mean |setpoint learned - plant|: {r['setpoint_abs_diff_m_min']:.2f} m/min "
                "(the env's rate limit)",
            ]
    return out


def evaluate_params(config_paths):
    """The ``evaluate`` stage's parameters from the run's config files (later ones override)."""
    import yaml

    from pplc import params as P
    from pplc.config import job_params, validate_config
    from pplc.evaluate.stage import Params

    config: dict = {}
    for path in config_paths:
        try:
            extra = yaml.safe_load(Path(path).read_text()) or {}
        except FileNotFoundError:
            raise UserInputError("config file not found", file=path) from None
        except (OSError, yaml.YAMLError) as exc:
            raise UserInputError(f"not a readable YAML file ({exc.__class__.__name__})", file=path) from None
        if not isinstance(extra, dict):
            raise UserInputError("config must be a mapping", file=path)
        config = _merge(config, extra)
    config = validate_config(config, source=config_paths[-1])
    if config.get("data", "plant") != "plant":
        raise UserInputError(
            "data: is not plant; only the embedded dredger's logs have a plant", file=config_paths[-1]
        )
    return P.parse(Params, job_params(config, "evaluate"), "evaluate")


def _merge(base: dict, extra: dict) -> dict:
    """``extra`` over ``base``, mappings merged key by key (as Snakemake merges config files)."""
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--results", required=True, help="results root of a run on the plant's logs, after evaluate"
    )
    ap.add_argument("--controller", default="td3", help="the controller diagnosed (default td3)")
    ap.add_argument(
        "--config",
        action="append",
        help="the run's config file(s), later ones override (default config.yaml)",
    )
    ap.add_argument(
        "--transit-s", type=int, default=TRANSIT_S, help=f"the line's transit time (default {TRANSIT_S} s)"
    )
    ap.add_argument(
        "--level", type=float, help="the line-mean Cv level of the lead (%%; default: the operator's)"
    )
    ap.add_argument(
        "--windows-s",
        type=int,
        nargs="+",
        default=list(WINDOWS_S),
        help="the setpoint's preceding windows (s)",
    )
    ap.add_argument("--no-replay", action="store_true", help="skip the learned world's replay")
    ap.add_argument("--out", help="also write the result here as JSON")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        if min(args.transit_s, *args.windows_s) < 1:
            raise UserInputError("--transit-s and --windows-s must be at least 1 s")
        params = None if args.no_replay else evaluate_params(args.config or ["config.yaml"])
        root, replay, windows = Path(args.results), not args.no_replay, tuple(args.windows_s)
        result = diagnose(root, args.controller, params, args.transit_s, args.level, replay, windows)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result["wall_s"] = time.perf_counter() - t0
    print("\n".join(lines(result)))
    if args.out:
        write_json(args.out, _finite(result))
    return 0


def _finite(x):
    """NaN and infinities as null (JSON has none), recursively."""
    if isinstance(x, dict):
        return {str(k): _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float | np.floating) and not np.isfinite(x):
        return None
    return x


if __name__ == "__main__":
    sys.exit(main())
