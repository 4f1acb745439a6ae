"""What the SDAE's levers trade: the reward channels' R² against the mean R², on a results root's logs.

    .venv/bin/python scripts/sdae_tradeoff.py --results results
    .venv/bin/python scripts/sdae_tradeoff.py --results results \\
        --try focus_weight=1,tail_weight=0 --try focus_weight=20 --try hidden=128x64 --json tradeoff.json

Each ``--try`` is one setting of the ``sdae:`` keys (``key=value`` pairs, comma-separated;
``hidden`` as ``64x32``), on top of ``config.yaml``'s ``sdae:`` section. For each
setting, the ``sdae`` stage itself (``pplc.sdae.stage.run``) fits on the clean logs,
the screened channels, the channel table and the reward spec under ``--results``,
into a temporary folder, with the stage's seed and threads. The table shows the
held-out scores the SDAE's fidelity targets are set on:

- the mean R² over every standardised channel (target 0.95), and over the channels that vary in the
  held-out rows (R² is undefined on a constant one: ``constant_held_out``),
- the lowest R² of the six channels the reward reads (target 0.97 each),
- the worst-reconstructed channel of those that vary,
- the decoded violation recall and precision of each concern with enough
  held-out violation-seconds to score (target 0.9).

Without ``--try``, a small default grid is used: the source's plain loss, the defaults,
and the focus weight at 5 and 50. The results root is only read.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import yaml

from pplc import params as P
from pplc.io import UserInputError
from pplc.sdae import stage as sdae_stage

DEFAULT_GRID = (
    "focus_weight=1,tail_weight=0",
    "focus_weight=5",
    "focus_weight=20",
    "focus_weight=50",
)


def parse_try(text: str) -> dict:
    """``"focus_weight=5,hidden=128x64"`` → ``{"focus_weight": 5.0, "hidden": [128, 64]}``."""
    out: dict = {}
    for item in filter(None, text.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise UserInputError(f"--try {text!r}: expected key=value pairs, got {item!r}")
        key = key.strip()
        if key == "hidden":
            out[key] = [int(v) for v in value.split("x")]
        elif value.lower() in ("true", "false"):
            out[key] = value.lower() == "true"
        else:
            out[key] = yaml.safe_load(value)
    return out


def score(metrics: dict) -> dict:
    """The table's row from a ``sdae/metrics.json``."""
    constant = set(metrics.get("constant_held_out", []))
    physical = {
        c: v["r2"] for c, v in metrics["physical"].items() if isinstance(v, dict) and c not in constant
    }
    worst = min(physical, key=physical.get)
    limits = metrics.get("limits") or {}
    decoded = {
        concern: (v["recall"], v["precision"])
        for concern, v in (limits.get("decoded") or {}).items()
        if isinstance(v, dict) and v.get("scored")
    }
    return {
        "mean_r2": metrics["r2"],
        "mean_r2_varying": metrics.get("r2_varying", metrics["r2"]),
        "constant_held_out": sorted(constant),
        "focus_r2_min": limits.get("r2_min"),
        "worst_channel": worst,
        "worst_r2": physical[worst],
        "decoded": decoded,
        "fit_seconds": metrics["fit_seconds"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results", help="results root with clean/, screen/ and reward/")
    ap.add_argument("--config", default="config.yaml", help="the config whose sdae: section is the base")
    ap.add_argument("--try", dest="tries", action="append", help="one setting, key=value[,key=value]")
    ap.add_argument("--seed", type=int, default=None, help="the stage's seed (default: the config's)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", help="also write the rows here")
    args = ap.parse_args(argv)
    try:
        root = Path(args.results)
        inputs = {
            "logs": root / "clean/logs.parquet",
            "selected": root / "screen/selected.json",
            "channels": root / "clean/channels.csv",
            "reward": root / "reward/spec.json",
        }
        for path in inputs.values():
            if not path.is_file():
                raise UserInputError("not found; run the workflow up to the reward stage first", file=path)
        with open(args.config) as f:
            config = yaml.safe_load(f) or {}
        base = dict(config.get("sdae") or {})
        seed = int(config.get("seed", 0) if args.seed is None else args.seed)
        rows = []
        for text in args.tries or DEFAULT_GRID:
            setting = {**base, **parse_try(text)}
            params = P.parse(sdae_stage.Params, setting, "sdae")
            with tempfile.TemporaryDirectory(prefix="pplc-sdae-") as tmp:
                sdae_stage.run(inputs, tmp, params, seed=seed, threads=args.threads, log=lambda _: None)
                metrics = json.loads((Path(tmp) / "metrics.json").read_text())
            row = {"setting": text, **score(metrics)}
            rows.append(row)
            decoded = "; ".join(f"{c} {r:.2f}/{p:.2f}" for c, (r, p) in row["decoded"].items())
            focus = "n/a" if row["focus_r2_min"] is None else f"{row['focus_r2_min']:.4f}"
            print(
                f"{text:40s} mean R² {row['mean_r2']:.4f} ({row['mean_r2_varying']:.4f} varying) | "
                f"reward channels min {focus} | "
                f"worst {row['worst_channel']} {row['worst_r2']:.3f} | decoded recall/precision "
                f"{decoded or 'none scored'} | {row['fit_seconds']:.0f} s",
                flush=True,
            )
    except UserInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
