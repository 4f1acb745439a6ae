"""How far the logs let any model see the safety limits: the learned views against the plant's own state.

    .venv/bin/python scripts/limits_vs_plant.py --results results
    .venv/bin/python scripts/limits_vs_plant.py --results results --config config.yaml --json limits.json

Only for logs of the embedded dredger (``data: plant``). The ``dynamics`` stage
judges the learned world's views of the held-out rows (``limits`` in
``dynamics/improved/metrics.json``) against the *logged* safety channels,
which carry measurement noise, and the plant's cutter current carries a white
torque ripple that no history foretells. This script re-runs the plant that
wrote ``raw/logs.parquet`` (seed and hours from ``raw/summary.json``, the
``plant:`` section of ``--config``; it refuses when the re-run's logs differ),
takes its noise-free measurements (what the plant's alarms judge) at the same
rows, and judges every view by the reward's thresholds
(:func:`pplc.reward.fidelity.limit_fidelity`) twice: against the logs and
against the plant's state. Views:

- ``logs``: the logged channels (against the state only);
- ``state``: the plant's noise-free state of the same second (against the logs only): what the logs'
  measurement noise alone costs a perfect observer;
- ``decoded``, ``one_step``, ``one_step_persistence``: the learned views of the ``dynamics`` stage
  (the true codes decoded; the ensemble mean's one-step prediction; the code of the second before);
- ``state_second_before``: the exact state one second late, a forecaster that knows the state and
  holds it;
- ``state_without_ripple``: the next second's state with the cutter's white torque ripple divided out
  of its current, a forecaster that knows everything but the ripple of the second it forecasts (the
  best a one-step forecast of the cutter current can do on this plant; other channels as the state).

The results root is only read.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.io import UserInputError

VIEWS_VS_LOGS = ("state", "decoded", "one_step", "one_step_persistence", "state_second_before")
VIEWS_VS_STATE = ("logs", "decoded", "one_step", "one_step_persistence", "state_second_before")
VIEWS_VS_STATE += ("state_without_ripple",)


def _inputs(root: Path) -> dict[str, Path]:
    paths = {
        "summary": root / "raw/summary.json",
        "raw": root / "raw/logs.parquet",
        "logs": root / "clean/logs.parquet",
        "channels": root / "clean/channels.csv",
        "codes": root / "sdae/codes.parquet",
        "sdae": root / "sdae/model.pt",
        "spec": root / "reward/spec.json",
        "model": root / "dynamics/improved/model.pt",
    }
    for path in paths.values():
        if not path.is_file():
            raise UserInputError(
                "not found; run the workflow on the plant's logs up to dynamics first", file=path
            )
    return paths


def plant_state(paths: dict[str, Path], plant_section: dict):
    """Re-run the plant that wrote the raw logs; (simulation, its PlantParams, the logs' first timestamp).

    Refuses logs the re-run does not write."""
    from pplc import params as P
    from pplc.plant.params import PlantParams
    from pplc.plant.simulate import run_simulation

    summary = json.loads(paths["summary"].read_text())
    params = P.parse(PlantParams, plant_section, "plant")
    sim = run_simulation(float(summary["hours"]), int(summary["seed"]), params)
    raw = pd.read_parquet(paths["raw"])
    same = raw.shape == sim.logs.shape and all(
        np.array_equal(raw[c].to_numpy(), sim.logs[c].to_numpy(), equal_nan=True) for c in raw.columns[1:]
    )
    if not same:
        raise UserInputError(
            "these logs are not what the config's plant writes at the summary's seed and hours; "
            "pass the --config the run used",
            file=paths["raw"],
        )
    return sim, params, raw["timestamp"].iloc[0]


def views(paths: dict[str, Path], plant_section: dict, window: int) -> dict:
    """The views of the held-out rows (module docstring), judged against the logs and the plant's state."""
    from pplc.channels import read_channel_table
    from pplc.dynamics.data import WindowData
    from pplc.dynamics.model import DynamicsModel
    from pplc.dynamics.stage import logged_channels
    from pplc.plant.core import ALARM_OUTPUTS
    from pplc.plant.layout import X
    from pplc.reward.fidelity import limit_fidelity
    from pplc.reward.spec import RewardSpec
    from pplc.sdae import SDAE

    sim, params, t0 = plant_state(paths, plant_section)
    action = read_channel_table(paths["channels"]).action
    data = WindowData(pd.read_parquet(paths["codes"]), window=window, action=action, log=lambda _: None)
    spec = RewardSpec.load(paths["spec"])
    logged = logged_channels(paths["logs"], data.frame, spec.channels)
    # the plant's row of every codes row: the raw logs are 1 Hz from their first timestamp
    sec = ((pd.to_datetime(data.frame["timestamp"]) - t0).dt.total_seconds()).round().astype(int).to_numpy()
    state = sim.truth[sec][:, [ALARM_OUTPUTS[c] for c in spec.concerns]]
    te = data.test
    rows = te + 1
    # the ripple tape of the held-out seconds only (one lookup per second)
    ripple = np.array([sim.plant.dist.rows(int(s))[0][X.RIPPLE] for s in sec[rows]])
    without_ripple = state[rows].copy()
    j = list(spec.concerns).index("cutter_current")
    without_ripple[:, j] /= 1.0 + params.vessel.cutter.torque_ripple * ripple

    sdae = SDAE.load(paths["sdae"])
    model = DynamicsModel.load(paths["model"])
    idx = [sdae.channels_.index(c) for c in spec.channels]
    mean = model.predict_members(data.histories(te), data.actions[te]).mean(0)
    seen = {
        "logs": logged[rows],
        "state": state[rows],
        "decoded": sdae.decode(data.codes[rows])[:, idx],
        "one_step": sdae.decode(mean)[:, idx],
        "one_step_persistence": sdae.decode(data.codes[te])[:, idx],
        "state_second_before": state[te],
        "state_without_ripple": without_ripple,
    }
    keep = np.isfinite(logged[rows]).all(1)  # as the dynamics stage: rows with every channel logged
    out = {"rows": int(keep.sum()), "concerns": list(spec.concerns), "against_logs": {}, "against_state": {}}
    for name in VIEWS_VS_LOGS:
        out["against_logs"][name] = limit_fidelity(spec, logged[rows][keep], seen[name][keep])
    for name in VIEWS_VS_STATE:
        out["against_state"][name] = limit_fidelity(spec, state[rows][keep], seen[name][keep])
    return out


def lines(result: dict) -> list[str]:
    """One line per view and judge: recall / precision of each scored concern."""
    out = []
    for judge in ("against_logs", "against_state"):
        for name, fid in result[judge].items():
            scored = [c for c in result["concerns"] if fid[c]["scored"]]
            cells = "; ".join(
                f"{c} {fid[c]['recall']:.2f}/{fid[c]['precision']:.2f} ({fid[c]['logged']} s)" for c in scored
            )
            out.append(f"{judge:14s} {name:22s} {cells or 'no concern with enough violation-seconds'}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results", help="results root of a run on the plant's logs")
    ap.add_argument(
        "--config",
        action="append",
        help="the run's config file(s), later ones override (default config.yaml)",
    )
    ap.add_argument("--json", help="also write the result here")
    args = ap.parse_args(argv)
    import yaml

    from pplc.config import validate_config

    try:
        config: dict = {}
        for path in args.config or ["config.yaml"]:
            try:
                extra = yaml.safe_load(Path(path).read_text()) or {}
            except (OSError, yaml.YAMLError) as exc:
                raise UserInputError(
                    f"not a readable YAML file ({exc.__class__.__name__})", file=path
                ) from None
            if not isinstance(extra, dict):
                raise UserInputError("config must be a mapping", file=path)
            config = _merge(config, extra)
        config = validate_config(config, source=path)
        if config.get("data", "plant") != "plant":
            raise UserInputError(
                "data: is not plant; only the embedded dredger's logs have a state to compare", file=path
            )
        result = views(_inputs(Path(args.results)), config.get("plant") or {}, int(config.get("window", 7)))
    except UserInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print("\n".join(lines(result)))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, default=float))
    return 0


def _merge(base: dict, extra: dict) -> dict:
    """``extra`` over ``base``, mappings merged key by key (as Snakemake merges config files)."""
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


if __name__ == "__main__":
    sys.exit(main())
