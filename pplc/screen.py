"""Screen: keep the channels related to slurry concentration (source §3.1.1, eq. 2-4, Fig. 10).

For every numeric channel except the target and the action, on the training
part of the clean logs (first ``train_fraction`` of rows, chronologically):

- eq. 2, Pearson's coefficient ``r = cov(x, y) / (σ_x σ_y)``;
- eq. 3-4, the Maximal Information Coefficient at the source's setting
  (minepy's ``mic_approx``, ``B = n^alpha`` with alpha 0.6, ``c = 15``),
  computed by :mod:`pplc.mic` (exact, faster) or by minepy itself.

A channel is kept when ``|r| ≥ pearson_threshold`` or ``MIC ≥ mic_threshold``,
unless it is a running total (:func:`is_counter`) or, beyond the source, it
drifts across the training part more than it moves within it
(:func:`drift_ratio` above ``max_drift``; ``None`` switches the check off).
The five safety channels are kept whatever their scores, because the reward
(source §4.3) decodes them from the codes; ``selected.json`` says which were
kept only for that reason. The action is never part of the state: it is the
controller's input and is carried alongside.

MIC is the expensive part, so it runs over the rule's threads and each
channel's value is cached in the scratch folder the rule hands in (``--cache``,
``results/cache/screen``), keyed by a hash of the data, the settings and the
backend: an interrupted run resumes where it stopped.

Roles (target, action, safety channels) come from the clean channel table
(:func:`pplc.channels.read_channel_table`), the training rows from the
``split`` column that ingest decided (:mod:`pplc.runs`).
"""

from __future__ import annotations

import hashlib
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from pplc.channels import read_channel_table
from pplc.io import UserInputError, read_json, save_figure, write_csv, write_json
from pplc.metrics import pearson
from pplc.params import param
from pplc.plots import subplots
from pplc.runs import FACT_COLUMNS, read_clean_logs, train_part
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, Input, Stage, StageResult


@dataclass(frozen=True)
class MicParams:
    """The MIC of eq. 3-4 and how its work is split: what the screen and each of its parts share."""

    mic_alpha: float = param(
        0.6, "Grid bound B = n^alpha (source setting 0.6).", exclusive_minimum=0, maximum=1
    )
    mic_c: int = param(15, "Clumps factor c of ApproxMaxMI (source setting 15).", minimum=1)
    mic_backend: Literal["pplc", "minepy"] = param(
        "pplc", "pplc.mic (exact, faster) or the minepy reference."
    )
    groups: int = param(
        4,
        "Groups of candidate channels whose MIC runs as separate jobs (screen-mic), merged by the screen: "
        "on a cluster they spread over nodes; the values do not depend on it.",
        minimum=1,
    )

    def scores(self, X, y, names, *, threads: int = 1, cache_dir=None, log=print) -> np.ndarray:
        """:func:`mic_scores` at these settings."""
        return mic_scores(
            X,
            y,
            names,
            alpha=self.mic_alpha,
            c=self.mic_c,
            backend=self.mic_backend,
            threads=threads,
            cache_dir=cache_dir,
            log=log,
        )


@dataclass(frozen=True)
class Params(MicParams):
    """Pearson + MIC screening of channels against the target (source §3.1.1)."""

    pearson_threshold: float = param(
        0.25, "Keep a channel when |Pearson r| (eq. 2) reaches this.", minimum=0, maximum=1
    )
    mic_threshold: float = param(
        0.25, "Keep a channel when its MIC (eq. 4) reaches this.", minimum=0, maximum=1
    )
    max_drift: float | None = param(
        1.0,
        "Beyond the source: reject channels whose block means over the training part vary more than this "
        "times their within-block std (slow wander: GPS, setpoints); null keeps them.",
        exclusive_minimum=0,
    )
    threads: int = param(2, "Cores the MIC computation uses (the rule's threads).", minimum=1, job=False)


def is_counter(X: np.ndarray, tolerance: float = 0.01) -> np.ndarray:
    """True for running totals (production total, total advance): they only ever grow.

    A column is a counter when it rises at least 10 times and all its falls
    together are at most ``tolerance`` of all its rises (sensor noise). A
    cumulative counter trends with time, so over a shift it correlates with
    anything else that drifts, and its held-out values lie outside the
    training range by construction. It is not a state of the excavation and is
    never selected, whatever its scores.
    """
    d = np.diff(X, axis=0)
    rise = np.where(d > 0, d, 0).sum(axis=0)
    fall = np.where(d < 0, -d, 0).sum(axis=0)
    return ((d > 0).sum(axis=0) >= 10) & (fall <= tolerance * rise)


def drift_ratio(X: np.ndarray, parts: int = 4) -> np.ndarray:
    """How much a channel drifts across the training part, relative to how much it moves within it.

    The training rows are cut into ``parts`` consecutive blocks; the ratio is
    the std of the block means over the mean within-block std. Stationary
    process channels stay well below 1 (on the embedded dredger's 12 h: at most
    0.6); slowly wandering ones (GPS position while the dredger advances, an
    engine-speed setting, the ladder-depth setpoint following the bank) lie
    above 2. Their correlation with the target is mostly a shared trend, and
    the held-out part finds them outside the training range, where no learned
    model holds.
    """
    blocks = np.array_split(X, parts, axis=0)
    means = np.stack([b.mean(axis=0) for b in blocks])
    within = np.mean([b.std(axis=0) for b in blocks], axis=0)
    return np.divide(means.std(axis=0), within, out=np.full(X.shape[1], np.inf), where=within > 0)


def _minepy_mic(args) -> float:
    x, y, alpha, c = args
    from minepy import MINE

    m = MINE(alpha=alpha, c=c, est="mic_approx")
    m.compute_score(x, y)
    return float(m.mic())


def _cache_key(x: np.ndarray, y: np.ndarray, alpha: float, c: int, backend: str) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(y, dtype=np.float64).tobytes())
    h.update(f"{alpha}:{c}:{backend}".encode())
    return h.hexdigest()[:20]


def mic_scores(
    X: np.ndarray,
    y: np.ndarray,
    names: list[str],
    *,
    alpha: float = 0.6,
    c: int = 15,
    backend: str = "pplc",
    threads: int = 1,
    cache_dir=None,
    log=print,
) -> np.ndarray:
    """MIC (eq. 4) of every column of ``X`` with ``y``, cached per channel, with progress lines.

    Both backends give the same values; ``pplc`` is the faster one.
    """
    cache = Path(cache_dir) if cache_dir else None
    if cache:
        cache.mkdir(parents=True, exist_ok=True)
    out = np.full(X.shape[1], np.nan)
    keys = [_cache_key(X[:, j], y, alpha, c, backend) for j in range(X.shape[1])]
    todo = []
    for j, key in enumerate(keys):
        f = cache / f"{key}.json" if cache else None
        if f and f.exists():
            out[j] = read_json(f)["mic"]
        else:
            todo.append(j)
    if len(todo) < X.shape[1]:
        log(f"screen: {X.shape[1] - len(todo)} MIC values from the cache, {len(todo)} to compute")
    start = time.perf_counter()

    def done(j, value, k):
        out[j] = value
        if cache:
            write_json(cache / f"{keys[j]}.json", {"channel": names[j], "mic": value, "backend": backend})
        rate = (time.perf_counter() - start) / k
        log(f"screen: MIC {k}/{len(todo)} {names[j]} = {value:.4f} ({rate:.1f} s per channel)")

    if backend == "minepy":
        with ProcessPoolExecutor(max_workers=max(1, threads)) as pool:
            jobs = ((X[:, j], y, alpha, c) for j in todo)
            for k, (j, value) in enumerate(zip(todo, pool.map(_minepy_mic, jobs)), start=1):
                done(j, value, k)
    elif backend == "pplc":
        from pplc.mic import mic_many

        chunk = max(1, threads) * 2
        for s in range(0, len(todo), chunk):
            cols = todo[s : s + chunk]
            values = mic_many(X[:, cols], y, alpha=alpha, c=c, n_jobs=threads)
            for k, (j, value) in enumerate(zip(cols, values), start=s + 1):
                done(j, float(value), k)
    else:
        raise ValueError(f"unknown MIC backend '{backend}' (pplc or minepy)")
    return out


def plot_fig10(scores: pd.DataFrame, pearson_threshold: float, mic_threshold: float, safety_only=()):
    """Fig. 10: |Pearson| and MIC of every channel with the slurry concentration, thresholds drawn.

    Blue: kept on its scores; orange: kept only because it is a safety channel; grey: rejected.
    """
    s = scores.assign(best=np.maximum(scores["pearson"].abs(), scores["mic"]))
    s = s.sort_values("best", ascending=False).reset_index(drop=True)
    n = len(s)
    fig, axes = subplots(2, 1, figsize=(max(8, 0.13 * n + 2), 7.5), sharex=True)
    x = np.arange(n)
    colors = np.where(s["kept"], "tab:blue", "lightgray").astype(object)
    colors[s["channel"].isin(list(safety_only)).to_numpy()] = "tab:orange"
    for ax, col, thr, label in (
        (axes[0], "pearson", pearson_threshold, "|Pearson r| (eq. 2)"),
        (axes[1], "mic", mic_threshold, "MIC (eq. 4)"),
    ):
        ax.bar(x, s[col].abs(), color=colors, width=0.8)
        ax.axhline(thr, color="tab:red", lw=1, ls="--", label=f"threshold {thr:g}")
        ax.set_ylabel(label)
        ax.set_ylim(0, 1.02)
        ax.legend(loc="upper right")
        ax.grid(axis="y", alpha=0.3)
    axes[1].set_xticks(x)
    axes[1].set_xticklabels(s["channel"], rotation=90, fontsize=6)
    axes[0].set_title(
        f"Correlation with the slurry concentration: {int(s['kept'].sum())} of {n} channels kept "
        "(blue: kept, orange: kept as a safety channel only, grey: rejected)"
    )
    fig.tight_layout()
    return fig


def training_rows(inputs) -> tuple[pd.DataFrame, object, list[str], np.ndarray, np.ndarray]:
    """The clean logs, their channel table, the candidate channels (every numeric one but the target
    and the action) and their training rows ``X`` with the target ``y``."""
    logs = read_clean_logs(inputs["logs"])
    table = read_channel_table(inputs["channels"])
    names = [c for c in logs.columns if c not in (*FACT_COLUMNS, table.target, table.action)]
    if not names:
        raise UserInputError("no channel besides the target and the action to screen", file=inputs["logs"])
    train = train_part(logs)
    X, y = train[names].to_numpy(dtype=np.float64), train[table.target].to_numpy(dtype=np.float64)
    return logs, table, names, X, y


def group(n: int, groups: int, index: int) -> np.ndarray:
    """The candidates (by position) of group ``index`` of ``groups``: contiguous, sizes within one."""
    return np.array_split(np.arange(n), groups)[index]


#: The columns of a ``screen-mic`` part: the channel, its MIC and the settings it was computed at.
PART_COLUMNS = ["channel", "mic", "mic_alpha", "mic_c", "mic_backend"]


def mic_part(names: list[str], mic: np.ndarray, params: MicParams) -> pd.DataFrame:
    """One ``screen-mic`` part (:data:`PART_COLUMNS`), as :func:`read_mic_parts` reads it."""
    settings = {"mic_alpha": params.mic_alpha, "mic_c": params.mic_c, "mic_backend": params.mic_backend}
    return pd.DataFrame({"channel": names, "mic": mic, **settings})[PART_COLUMNS]


def read_mic_parts(paths, names: list[str], params: MicParams) -> np.ndarray:
    """MIC of every candidate in ``names`` from the ``screen-mic`` parts, each found exactly once."""
    settings = (params.mic_alpha, params.mic_c, params.mic_backend)
    found: dict[str, float] = {}
    for path in paths:
        part = pd.read_csv(path)
        if list(part.columns) != PART_COLUMNS:
            raise UserInputError(f"columns {list(part.columns)}, expected {PART_COLUMNS}", file=path)
        for i, row in enumerate(part.itertuples(index=False), start=2):
            if (row.mic_alpha, row.mic_c, row.mic_backend) != settings:
                raise UserInputError(f"MIC computed at other settings than {settings}", file=path, row=i)
            if row.channel in found:
                raise UserInputError(f"channel {row.channel!r} is in two parts", file=path, row=i)
            found[row.channel] = float(row.mic)
    missing, extra = [c for c in names if c not in found], sorted(set(found) - set(names))
    if missing or extra:
        raise UserInputError(f"the MIC parts lack {missing[:5]} and hold channels not screened {extra[:5]}")
    return np.array([found[c] for c in names])


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``screen``: score and select the channels of the clean logs (``inputs["logs"]``).

    The MIC comes from the ``screen-mic`` parts where the rule hands them in (``inputs["mic"]``),
    else it is computed here."""
    p, outdir = params, Path(outdir)
    logs, table, candidates, X, y = training_rows(inputs)
    target, action, roles_safety = table.target, table.action, table.safety
    safety = [c for c in roles_safety.values() if c in logs.columns]
    n_train = len(X)
    log(f"screen: {len(candidates)} candidate channels, {n_train} training rows, MIC backend {p.mic_backend}")

    r = pearson(X, y)
    if inputs.get("mic"):
        m = read_mic_parts(inputs["mic"], candidates, p)
        log(f"screen: MIC of every channel from {len(inputs['mic'])} parts")
    else:
        m = p.scores(X, y, candidates, threads=threads, cache_dir=inputs.get("cache"), log=log)
    counter = is_counter(X)
    drift = drift_ratio(X)
    drifting = drift > p.max_drift if p.max_drift is not None else np.zeros(len(candidates), bool)
    related = (np.abs(r) >= p.pearson_threshold) | (m >= p.mic_threshold)
    scores = pd.DataFrame(
        {
            "channel": candidates,
            "pearson": r,
            "mic": m,
            "kept": related & ~counter & ~drifting,
            "counter": counter,
            "drift": drift,
        }
    )
    forced = [c for c in safety if not scores.loc[scores["channel"] == c, "kept"].any()]
    scores.loc[scores["channel"].isin(forced), "kept"] = True
    scores = scores.sort_values("mic", ascending=False).reset_index(drop=True)
    kept = list(scores.loc[scores["kept"], "channel"])
    selected = {
        "target": target,
        "action": action,
        "channels": [target, *kept],
        "safety": roles_safety,
        "kept_for_safety_only": forced,
        "rejected_counters": [c for c, k in zip(candidates, counter) if k],
        "rejected_drifting": [c for c, d, rel in zip(candidates, drifting, related) if d and rel],
        "n_candidates": len(candidates),
        "n_kept": len(kept),
        "n_train": n_train,
        "thresholds": {"pearson": p.pearson_threshold, "mic": p.mic_threshold},
        "mic": {"alpha": p.mic_alpha, "c": p.mic_c, "est": "mic_approx", "backend": p.mic_backend},
    }
    write_csv(outdir / "scores.csv", scores)
    write_json(outdir / "selected.json", selected)
    save_figure(outdir / "fig10.png", plot_fig10(scores, p.pearson_threshold, p.mic_threshold, forced))
    log(f"screen: kept {len(kept)} of {len(candidates)} channels ({len(forced)} only as safety channels)")
    return StageResult(
        metrics={
            "n_candidates": len(candidates),
            "n_kept": len(kept),
            "n_kept_for_safety_only": len(forced),
        },
        params={"selected": json.dumps(kept)},
        artifacts=[outdir / "scores.csv", outdir / "selected.json", outdir / "fig10.png"],
    )


STAGE = Stage(
    name="screen",
    help="Pearson + MIC screening of channels (source §3.1.1, Fig. 10)",
    inputs={
        "logs": CLEAN_LOGS,
        "channels": CHANNEL_TABLE,
        "mic": Input(
            "screen-mic's parts (every candidate's MIC); without them computed here", optional=True, many=True
        ),
        "cache": Input("folder of cached MIC values (resume)", scratch=True),
    },
    params=Params,
    run=run,
    threads=True,
)
