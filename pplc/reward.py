"""Safety-aware reward (source §4.3.2, eq. 14-19).

The codes the CNN predicts have no physical meaning; the learned environment
decodes them through the SDAE back to physical channels, and this module
judges those. The **evaluation vector** ``h`` holds one physical channel per
safety concern of the source, in the order of :data:`pplc.channels.SAFETY_CONCERNS`::

    h = (density, cutter motor current, underwater-pump motor current, suction vacuum, flow velocity)

The channels are found by their roles (``selected.json`` / ``report.json``
``"safety"``, cross-checked with ``channels.csv``) and confirmed by the SOM
ranking (``som/contributions.csv``); ``reward/spec.json`` says which and why.

**Concentration.** The source's first concern is the slurry concentration.
Here ``h[0]`` is the *density* channel, the one with the alarm
(ρ_m > 1.45 t/m³), and it serves both roles: its safety threshold protects
against over-concentration, and its goal is set from the rows of highest
*concentration* (the target channel, e.g. ``slurry_cv_pct``), so "close to the
goal" means "high concentration". Density is an affine function of the
volumetric concentration (ρ_m = ρ_w + Cv (ρ_s − ρ_w)), so after the min-max
normalisation of eq. 14 the two carry the same information.

Definitions (``x̂`` is normalised, all distances Euclidean in normalised units):

- eq. 14, min-max normalisation from the training rows:
  ``ĥ_i = (h_i − min_i) / (max_i − min_i)``.
- **Goal** ``ĥ_goal``: among training rows that are *safe* (no concern beyond
  its safety threshold), those in the top ``1 − goal_quantile`` of the target
  concentration (default the top decile); the goal is their per-channel
  median. So it is a state the operator actually reached, at high
  concentration, with the other channels at the levels that came with it.
- **Safety thresholds** ``h_safe``: the bound of the central Gaussian
  confidence interval at level ``confidence`` (default 0.95) of each channel's
  training distribution, on its alarm side: ``μ + z σ`` for an upper alarm,
  ``μ − z σ`` for a lower one, ``z = Φ⁻¹((1 + confidence) / 2)`` (1.96 at
  0.95); never beyond the alarm limit of ``channels.csv`` (clamped to it).
- eq. 15, the reward of a transition ``h_t → h_{t+1}``: ``r = r^j + w_s r^s``
  (``w_s`` = ``safety_weight``, default 1).
- eq. 16, the distance to the goal ``d_t = ‖ĥ_t − ĥ_goal‖``.
- eq. 17, the tendency term: ``r^j = 0`` if ``d_{t+1} ≤ d_t`` (moving towards
  the goal, or standing), else ``r^j = −(d_{t+1} − d_t)``.
- eq. 18, the safety term on the state reached: ``r^s = 0`` if ``h_{t+1}`` is
  safe, else ``r^s = −d^s_{t+1}``.
- eq. 19, the distance to the safety thresholds, over the *violated* concerns
  only: ``d^s = sqrt(Σ_{i violated} (ĥ_i − ĥ_safe,i)²)``. The concerns are
  directional: concern ``i`` is violated when ``h_i > h_safe,i`` for an upper
  limit (density, currents, vacuum) and when ``h_i < h_safe,i`` for the lower
  limit (flow velocity); a concern on its safe side adds nothing, however far
  from its threshold it is.

Everything is vectorised over leading axes: ``h`` may be ``(5,)``, ``(B, 5)``
or ``(B, T, 5)``, physical units, NumPy arrays (or anything ``np.asarray``
takes). ``RewardSpec.load("reward/spec.json")`` gives the learned env and the
agents ``.channels``, ``.evaluate(h_prev, h_next)``, ``.reward(...)`` and
``.violations(h)``.

Stage ``run_reward`` writes ``reward/spec.json`` and scores the operator's own
logged trajectory with it (``reward/operator_baseline.json``,
``reward/operator_reward.png``): the baseline the agents must beat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.channels import SAFETY_CONCERNS
from pplc.io import UserInputError, read_json, save_figure, write_json

FORMAT = "pplc.reward_spec"
FORMAT_VERSION = 1

#: Defaults of ``run_reward``'s ``params``.
DEFAULT_PARAMS: dict = {
    "confidence": 0.95,  # Gaussian confidence level of the safety thresholds
    "goal_quantile": 0.9,  # goal rows: safe rows with concentration ≥ this quantile
    "min_goal_rows": 10,  # fewer safe rows at the top: fall back to all top rows
    "safety_weight": 1.0,  # w_s in eq. 15
    "som_confirm_share": 1.0,  # SOM confirms a channel whose contribution ≥ this × uniform share
    "rolling_s": 60,  # smoothing window of the operator figure
    "episode_merge_s": 10,  # alarm runs fewer than this many seconds apart count as one episode
}

CONCERN_LABELS = {
    "density": "concentration / density",
    "cutter_current": "cutter motor current",
    "pump_current": "underwater-pump motor current",
    "vacuum": "suction vacuum",
    "velocity": "pipeline flow velocity",
}


def gaussian_z(confidence: float) -> float:
    """``z`` with ``P(|N(0,1)| ≤ z) = confidence`` (two-sided, 1.96 at 0.95)."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    from statistics import NormalDist

    return float(NormalDist().inv_cdf((1 + confidence) / 2))


def gaussian_thresholds(mean, std, sides, confidence: float, alarm) -> tuple[np.ndarray, np.ndarray]:
    """Safety thresholds ``μ ± z σ`` on the alarm side, clamped to the alarm limits.

    ``alarm`` holds the limit on each concern's side (NaN: none). Returns the
    thresholds and a bool array of where the clamp applied.
    """
    mean, std, alarm = (np.asarray(a, dtype=float) for a in (mean, std, alarm))
    high = np.array([s == "high" for s in sides])
    z = gaussian_z(confidence)
    raw = np.where(high, mean + z * std, mean - z * std)
    beyond = np.where(high, raw > alarm, raw < alarm) & np.isfinite(alarm)
    return np.where(beyond, alarm, raw), beyond


# --------------------------------------------------------------------------- #
# the spec and the reward (pure, vectorised)
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class RewardSpec:
    """Everything the reward needs, in physical units; ``meta`` is carried through save/load."""

    channels: tuple[str, ...]
    concerns: tuple[str, ...]
    sides: tuple[str, ...]
    minimum: np.ndarray
    maximum: np.ndarray
    goal: np.ndarray
    threshold: np.ndarray
    alarm: np.ndarray
    safety_weight: float = 1.0
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        for name in ("minimum", "maximum", "goal", "threshold", "alarm"):
            a = np.asarray(getattr(self, name), dtype=float).copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "concerns", tuple(self.concerns))
        object.__setattr__(self, "sides", tuple(self.sides))
        k = len(self.channels)
        if not (len(self.concerns) == len(self.sides) == k) or any(
            getattr(self, n).shape != (k,) for n in ("minimum", "maximum", "goal", "threshold", "alarm")
        ):
            raise ValueError("every field of a RewardSpec needs one entry per channel")
        if any(s not in ("high", "low") for s in self.sides):
            raise ValueError(f"sides must be 'high' or 'low', got {self.sides}")
        high = np.array([s == "high" for s in self.sides])
        object.__setattr__(self, "_high", high)
        span = self.maximum - self.minimum
        object.__setattr__(self, "_span", np.where(span > 0, span, 1.0))

    def __eq__(self, other) -> bool:
        if not isinstance(other, RewardSpec):
            return NotImplemented
        same = (self.channels, self.concerns, self.sides, self.safety_weight) == (
            other.channels,
            other.concerns,
            other.sides,
            other.safety_weight,
        )
        arrays = ("minimum", "maximum", "goal", "threshold", "alarm")
        return same and all(
            np.array_equal(getattr(self, a), getattr(other, a), equal_nan=True) for a in arrays
        )

    __hash__ = None

    # -- eq. 14 --------------------------------------------------------------
    def normalize(self, h) -> np.ndarray:
        h = np.asarray(h, dtype=float)
        if h.shape[-1:] != (len(self.channels),):
            raise ValueError(f"expected last axis of length {len(self.channels)}, got shape {h.shape}")
        return (h - self.minimum) / self._span

    @property
    def goal_normalized(self) -> np.ndarray:
        return self.normalize(self.goal)

    @property
    def threshold_normalized(self) -> np.ndarray:
        return self.normalize(self.threshold)

    # -- directional checks ----------------------------------------------------
    def violations(self, h) -> np.ndarray:
        """``(..., 5)`` bool: concern beyond its safety threshold on its alarm side."""
        h = np.asarray(h, dtype=float)
        self.normalize(h)  # shape check
        return np.where(self._high, h > self.threshold, h < self.threshold)

    def alarms(self, h) -> np.ndarray:
        """``(..., 5)`` bool: concern beyond its alarm limit (False where there is none)."""
        h = np.asarray(h, dtype=float)
        self.normalize(h)
        with np.errstate(invalid="ignore"):
            beyond = np.where(self._high, h > self.alarm, h < self.alarm)
        return beyond & np.isfinite(self.alarm)

    # -- eq. 15-19 -------------------------------------------------------------
    def evaluate(self, h_prev, h_next) -> dict[str, np.ndarray]:
        """Reward and components for transitions ``h_prev → h_next`` (:func:`reward_components`)."""
        return reward_components(h_prev, h_next, self)

    def reward(self, h_prev, h_next) -> np.ndarray:
        return reward(h_prev, h_next, self)

    # -- files -----------------------------------------------------------------
    def to_dict(self) -> dict:
        def opt(a):
            return [None if not math.isfinite(v) else float(v) for v in a]

        core = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "channels": list(self.channels),
            "concerns": list(self.concerns),
            "sides": list(self.sides),
            "min": self.minimum.tolist(),
            "max": self.maximum.tolist(),
            "goal": self.goal.tolist(),
            "goal_normalized": self.goal_normalized.tolist(),
            "threshold": self.threshold.tolist(),
            "threshold_normalized": self.threshold_normalized.tolist(),
            "alarm": opt(self.alarm),
            "safety_weight": float(self.safety_weight),
        }
        return {**core, **{k: v for k, v in self.meta.items() if k not in core}}

    @classmethod
    def from_dict(cls, d: dict) -> RewardSpec:
        if d.get("format") != FORMAT:
            raise ValueError(f"not a reward spec (format {d.get('format')!r}, expected {FORMAT!r})")
        if int(d.get("version", 0)) > FORMAT_VERSION:
            raise ValueError(f"reward spec version {d['version']} is newer than this code ({FORMAT_VERSION})")
        core = {"format", "version", "channels", "concerns", "sides", "min", "max", "goal", "threshold"}
        core |= {"alarm", "safety_weight", "goal_normalized", "threshold_normalized"}
        return cls(
            channels=d["channels"],
            concerns=d["concerns"],
            sides=d["sides"],
            minimum=d["min"],
            maximum=d["max"],
            goal=d["goal"],
            threshold=d["threshold"],
            alarm=[np.nan if v is None else v for v in d["alarm"]],
            safety_weight=float(d.get("safety_weight", 1.0)),
            meta={k: v for k, v in d.items() if k not in core},
        )

    def save(self, path) -> None:
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path) -> RewardSpec:
        return cls.from_dict(read_json(path))


def reward_components(h_prev, h_next, spec: RewardSpec) -> dict[str, np.ndarray]:
    """Eq. 15-19 for a batch of transitions, physical units in, shape ``(...)`` out.

    Returns ``reward`` (eq. 15), ``tendency`` (r^j, eq. 17), ``safety`` (r^s,
    eq. 18), ``distance_prev`` / ``distance_next`` (eq. 16),
    ``safety_distance`` (eq. 19, violated concerns only, of ``h_next``) and
    ``violations`` (``(..., 5)`` bool, of ``h_next``).
    """
    z_prev, z_next = spec.normalize(h_prev), spec.normalize(h_next)  # eq. 14
    goal = spec.goal_normalized
    d_prev = np.linalg.norm(z_prev - goal, axis=-1)  # eq. 16
    d_next = np.linalg.norm(z_next - goal, axis=-1)
    tendency = -np.maximum(d_next - d_prev, 0.0)  # eq. 17: 0 when closer (or equal), else −increase
    violated = spec.violations(h_next)
    gap = np.where(violated, z_next - spec.threshold_normalized, 0.0)
    d_safe = np.sqrt(np.sum(gap**2, axis=-1))  # eq. 19: only the violated concerns count
    safety = -d_safe  # eq. 18: 0 when safe
    return {
        "reward": tendency + spec.safety_weight * safety,  # eq. 15
        "tendency": tendency,
        "safety": safety,
        "distance_prev": d_prev,
        "distance_next": d_next,
        "safety_distance": d_safe,
        "violations": violated,
    }


def reward(h_prev, h_next, spec: RewardSpec) -> np.ndarray:
    """Eq. 15: ``r = r^j + w_s r^s`` for each transition, shape ``(...)`` for ``(..., 5)`` inputs."""
    return reward_components(h_prev, h_next, spec)["reward"]


# --------------------------------------------------------------------------- #
# building the spec from the logs
# --------------------------------------------------------------------------- #
def _channel_table(clean_dir: Path) -> pd.DataFrame:
    path = clean_dir / "channels.csv"
    if not path.exists():
        raise UserInputError("channels.csv not found (alarm limits come from it)", file=path)
    t = pd.read_csv(path)
    for col in ("alarm_low", "alarm_high"):
        t[col] = pd.to_numeric(t[col], errors="coerce")
    for col in ("role", "concern", "unit"):
        t[col] = t[col].fillna("").astype(str) if col in t.columns else ""
    return t.set_index("name")


def _safety_roles(clean_dir: Path, selected: dict, table: pd.DataFrame) -> dict[str, dict]:
    """Concern -> {channel, source}: selected.json first, then report.json, then channels.csv."""
    report_path = clean_dir / "report.json"
    report = (read_json(report_path).get("roles", {}) or {}).get("safety", {}) if report_path.exists() else {}
    from_table = {r["concern"]: str(n) for n, r in table.iterrows() if r["role"] == "safety" and r["concern"]}
    found = {}
    for concern in SAFETY_CONCERNS:
        for source, roles in (("selected.json", selected.get("safety") or {}), ("report.json", report)):
            if roles.get(concern):
                found[concern] = {"channel": roles[concern], "source": source}
                break
        else:
            if concern in from_table:
                found[concern] = {"channel": from_table[concern], "source": "channels.csv"}
        if concern not in found:
            raise UserInputError(f"no channel has the safety role '{concern}' (selected.json, report.json)")
        others = {
            "report.json": report.get(concern),
            "channels.csv": from_table.get(concern),
        }
        found[concern]["agrees"] = {k: v == found[concern]["channel"] for k, v in others.items() if v}
    return found


def _som_ranks(som_dir) -> pd.DataFrame | None:
    if som_dir is None:
        return None
    path = Path(som_dir) / "contributions.csv"
    if not path.exists():
        return None
    return pd.read_csv(path).set_index("channel")


def build_spec(
    train: pd.DataFrame,
    target: str,
    roles: dict[str, dict],
    table: pd.DataFrame,
    som: pd.DataFrame | None,
    params: dict,
    log=print,
) -> RewardSpec:
    """The reward spec from the training rows (physical units), with its provenance in ``meta``."""
    concerns = list(SAFETY_CONCERNS)
    channels = [roles[c]["channel"] for c in concerns]
    sides = [SAFETY_CONCERNS[c] for c in concerns]
    H = train[channels].to_numpy(dtype=float)
    lo, hi = H.min(axis=0), H.max(axis=0)
    mean, std = H.mean(axis=0), H.std(axis=0)

    def alarm_of(ch, side):
        if ch not in table.index:
            return np.nan
        v = table.loc[ch, "alarm_high" if side == "high" else "alarm_low"]
        return float(v) if pd.notna(v) else np.nan

    alarm = np.array([alarm_of(ch, s) for ch, s in zip(channels, sides)])
    thr, clamped = gaussian_thresholds(mean, std, sides, params["confidence"], alarm)
    gauss, _ = gaussian_thresholds(mean, std, sides, params["confidence"], np.full(len(alarm), np.nan))

    # goal: median of the safe rows at the top of the concentration
    proto = RewardSpec(channels, concerns, sides, lo, hi, mean, thr, alarm)
    safe = ~proto.violations(H).any(axis=1)
    y = train[target].to_numpy(dtype=float)
    q = float(params["goal_quantile"])
    cut = float(np.quantile(y[safe], q)) if safe.any() else float(np.quantile(y, q))
    rows = safe & (y >= cut)
    goal_basis = "safe rows with concentration at or above the quantile"
    if rows.sum() < int(params["min_goal_rows"]):
        cut = float(np.quantile(y, q))
        rows = y >= cut
        goal_basis = "too few safe top rows: all rows with concentration at or above the quantile"
        log(f"reward: warning: {goal_basis}")
    goal = np.median(H[rows], axis=0)
    spec = RewardSpec(channels, concerns, sides, lo, hi, goal, thr, alarm, float(params["safety_weight"]))

    n_som = len(som) if som is not None else 0
    per = []
    for i, (c, ch) in enumerate(zip(concerns, channels)):
        role = table.loc[ch, "role"] if ch in table.index else ""
        entry = {
            "concern": c,
            "label": CONCERN_LABELS[c],
            "channel": ch,
            "unit": table.loc[ch, "unit"] if ch in table.index else "",
            "side": sides[i],
            "role": role or "safety",
            "role_source": roles[c]["source"],
            "role_agrees_with": roles[c]["agrees"],
            "som_rank": None,
            "som_contribution": None,
            "som_n_channels": n_som,
            "som_confirms": None,
            "min": lo[i],
            "max": hi[i],
            "mean": mean[i],
            "std": std[i],
            "gaussian_threshold": gauss[i],
            "alarm": None if not np.isfinite(alarm[i]) else alarm[i],
            "threshold": thr[i],
            "threshold_normalized": spec.threshold_normalized[i],
            "threshold_clamped_to_alarm": bool(clamped[i]),
            "goal": goal[i],
            "goal_normalized": spec.goal_normalized[i],
        }
        if som is not None and ch in som.index:
            contrib = float(som.loc[ch, "contribution"])
            entry["som_rank"] = int(som.loc[ch, "rank"])
            entry["som_contribution"] = contrib
            entry["som_confirms"] = bool(contrib >= params["som_confirm_share"] / n_som)
        why = f"role 'safety', concern '{c}' ({roles[c]['source']})"
        if entry["som_rank"] is not None:
            verdict = "confirms" if entry["som_confirms"] else "does not confirm"
            why += (
                f"; SOM rank {entry['som_rank']} of {n_som}, "
                f"contribution {entry['som_contribution']:.4f} ({verdict})"
            )
            if not entry["som_confirms"]:
                log(
                    f"reward: note: the SOM ranks {ch} ({c}) low "
                    f"({entry['som_rank']} of {n_som}); kept by its role"
                )
        elif som is not None:
            why += "; not among the SOM's channels"
        entry["why"] = why
        per.append(entry)

    spec.meta.update(
        {
            "target": target,
            "concentration": {
                "goal": f"density channel {channels[0]!r}, goal from the rows of highest {target!r}",
                "safety": f"density channel {channels[0]!r} (alarm_high {entry_alarm(per[0])})",
                "why": "density carries the alarm; it is affine in the volumetric concentration, "
                "so a high-density goal is a high-concentration goal",
            },
            "goal_method": {
                "basis": goal_basis,
                "target": target,
                "quantile": q,
                "target_cut": cut,
                "n_rows": int(rows.sum()),
                "n_safe_rows": int(safe.sum()),
                "n_train": len(H),
                "statistic": "median per channel",
            },
            "threshold_method": {
                "kind": "central Gaussian confidence interval of the training rows, bound on the alarm side",
                "confidence": float(params["confidence"]),
                "z": gaussian_z(params["confidence"]),
                "formula": "mean + z*std (upper alarm), mean - z*std (lower alarm); "
                "clamped to the alarm limit",
            },
            "normalization": "min-max over the training rows (eq. 14)",
            "reward": {
                "eq15": "r = r_j + safety_weight * r_s",
                "eq16": "d = ||h_norm - goal_norm||_2",
                "eq17": "r_j = 0 if d_next <= d_prev else -(d_next - d_prev)",
                "eq18": "r_s = 0 if h_next safe else -d_s",
                "eq19": "d_s = sqrt(sum over violated concerns of (h_norm - threshold_norm)^2); "
                "violated: above threshold for side 'high', below for side 'low'",
            },
            "per_concern": per,
            "som_top": (
                [
                    {"channel": str(n), "rank": int(r["rank"]), "contribution": float(r["contribution"])}
                    for n, r in som.head(5).iterrows()
                ]
                if som is not None
                else None
            ),
            "params": dict(params),
        }
    )
    return spec


def entry_alarm(entry: dict) -> str:
    return "none" if entry["alarm"] is None else f"{entry['alarm']:g}"


# --------------------------------------------------------------------------- #
# the operator's own trajectory: the baseline
# --------------------------------------------------------------------------- #
def transitions(logs: pd.DataFrame) -> np.ndarray:
    """Indices ``t`` with ``t → t+1`` a 1-s step inside one segment."""
    ok = np.ones(max(len(logs) - 1, 0), dtype=bool)
    if "segment" in logs.columns:
        seg = logs["segment"].to_numpy()
        ok &= seg[1:] == seg[:-1]
    if "timestamp" in logs.columns:
        dt = np.diff(logs["timestamp"].to_numpy().astype("datetime64[ns]").astype(np.int64)) / 1e9
        ok &= np.isclose(dt, 1.0)
    return np.flatnonzero(ok)


def _episodes(mask: np.ndarray, seconds: np.ndarray, merge_s: float) -> np.ndarray:
    """Episodes per column: runs of True, runs fewer than ``merge_s`` seconds apart counted as one."""
    out = np.zeros(mask.shape[1], dtype=int)
    for j in range(mask.shape[1]):
        s = seconds[mask[:, j]]
        out[j] = 0 if len(s) == 0 else 1 + int(np.sum(np.diff(s) > max(float(merge_s), 1.0)))
    return out


def _summary(
    spec: RewardSpec, H: np.ndarray, rows: np.ndarray, steps: np.ndarray, comp: dict, seconds, merge_s
) -> dict:
    """Per-hour figures for the rows ``rows`` and transitions ``steps`` (indices into comp)."""
    hours_rows = len(rows) / 3600.0
    hours_steps = len(steps) / 3600.0
    viol = spec.violations(H[rows])
    alarm = spec.alarms(H[rows])
    out = {
        "rows": int(len(rows)),
        "transitions": int(len(steps)),
        "hours": hours_steps,
        "reward_mean_per_step": float(comp["reward"][steps].mean()) if len(steps) else None,
        "reward_per_hour": float(comp["reward"][steps].sum() / hours_steps) if len(steps) else None,
        "tendency_per_hour": float(comp["tendency"][steps].sum() / hours_steps) if len(steps) else None,
        "safety_per_hour": float(comp["safety"][steps].sum() / hours_steps) if len(steps) else None,
        "distance_to_goal_mean": float(comp["distance_next"][steps].mean()) if len(steps) else None,
    }
    if hours_rows > 0:
        out["violation_s_per_hour"] = dict(zip(spec.concerns, (viol.sum(axis=0) / hours_rows).tolist()))
        out["violation_s_per_hour_any"] = float(viol.any(axis=1).sum() / hours_rows)
        out["alarm_s_per_hour"] = dict(zip(spec.concerns, (alarm.sum(axis=0) / hours_rows).tolist()))
        out["alarm_episodes_per_hour"] = dict(
            zip(spec.concerns, (_episodes(alarm, seconds[rows], merge_s) / hours_rows).tolist())
        )
        out["alarm_s_per_hour_any"] = float(alarm.any(axis=1).sum() / hours_rows)
    return out


def operator_baseline(
    logs: pd.DataFrame, spec: RewardSpec, n_train: int, merge_s: float = 10
) -> tuple[dict, dict]:
    """Score the logged trajectory; returns the JSON summary and the per-transition series."""
    H = logs[list(spec.channels)].to_numpy(dtype=float)
    t = transitions(logs)
    comp = reward_components(H[t], H[t + 1], spec)
    if "timestamp" in logs.columns:
        ts = logs["timestamp"].to_numpy().astype("datetime64[ns]")
        seconds = (ts - ts[0]).astype(np.int64) / 1e9
    else:
        seconds = np.arange(len(logs), dtype=float)
    all_rows = np.arange(len(logs))
    in_train = t + 1 < n_train
    in_test = t >= n_train
    args = (comp, seconds, merge_s)
    summary = {
        "train": _summary(spec, H, all_rows[:n_train], np.flatnonzero(in_train), *args),
        "test": _summary(spec, H, all_rows[n_train:], np.flatnonzero(in_test), *args),
        "all": _summary(spec, H, all_rows, np.arange(len(t)), *args),
    }
    # hourly table over elapsed time
    elapsed = seconds / 3600.0
    hour = np.floor(elapsed).astype(int)
    viol_rows = spec.violations(H)
    alarm_rows = spec.alarms(H)
    hourly = []
    for h in np.unique(hour):
        r = np.flatnonzero(hour == h)
        s = np.flatnonzero(hour[t + 1] == h)
        split = "train" if r[-1] < n_train else ("test" if r[0] >= n_train else "train/test")
        hourly.append(
            {
                "hour": int(h),
                "split": split,
                "start_h": float(elapsed[r[0]]),
                "end_h": float(elapsed[r[-1]]),
                "rows": int(len(r)),
                "transitions": int(len(s)),
                "reward_sum": float(comp["reward"][s].sum()),
                "reward_mean_per_step": float(comp["reward"][s].mean()) if len(s) else None,
                "violation_s": dict(zip(spec.concerns, viol_rows[r].sum(axis=0).tolist())),
                "alarm_s": dict(zip(spec.concerns, alarm_rows[r].sum(axis=0).tolist())),
            }
        )
    summary["hourly"] = hourly
    series = {**comp, "elapsed_h": elapsed, "t": t, "row_violations": viol_rows, "row_alarms": alarm_rows}
    return summary, series


def plot_operator(spec: RewardSpec, series: dict, n_train: int, rolling_s: int, summary: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, el = series["t"], series["elapsed_h"]
    x = el[t + 1]
    k = max(1, int(rolling_s))
    fig, axes = plt.subplots(
        3, 1, figsize=(11, 7.5), sharex=True, gridspec_kw={"height_ratios": [2, 1.3, 1.6]}
    )
    ax = axes[0]
    for key, colour, label in (
        ("reward", "k", "reward r"),
        ("tendency", "tab:blue", "tendency r^j"),
        ("safety", "tab:red", "safety w_s·r^s"),
    ):
        v = series[key] * (spec.safety_weight if key == "safety" else 1.0)
        smooth = pd.Series(v).rolling(k, min_periods=1).mean().to_numpy()
        ax.plot(x, smooth, color=colour, lw=0.8 if key != "reward" else 1.0, label=f"{label}, {k}-s mean")
    for hrow in summary["hourly"]:
        if hrow["reward_mean_per_step"] is not None:
            ax.hlines(hrow["reward_mean_per_step"], hrow["start_h"], hrow["end_h"], color="tab:orange", lw=2)
    ax.plot([], [], color="tab:orange", lw=2, label="hourly mean reward per step")
    ax.set_ylabel("reward per step")
    ax.legend(fontsize=7, loc="best", ncol=2)
    ax = axes[1]
    ax.plot(x, pd.Series(series["distance_next"]).rolling(k, min_periods=1).mean(), color="tab:green", lw=0.9)
    ax.set_ylabel("distance to goal\n(normalised)")
    ax = axes[2]
    rows_x = el
    for i in range(len(spec.concerns)):
        for mask, colour in (
            (series["row_violations"][:, i], "tab:orange"),
            (series["row_alarms"][:, i], "tab:red"),
        ):
            if mask.any():
                ax.scatter(rows_x[mask], np.full(mask.sum(), i), marker="|", s=80, color=colour, lw=0.8)
    ax.scatter([], [], marker="|", color="tab:orange", label="beyond safety threshold")
    ax.scatter([], [], marker="|", color="tab:red", label="beyond alarm limit")
    ax.set_yticks(range(len(spec.concerns)))
    ax.set_yticklabels([f"{c} ({s})" for c, s in zip(spec.concerns, spec.sides)], fontsize=8)
    ax.set_ylim(-0.7, len(spec.concerns) - 0.3)
    ax.invert_yaxis()
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.set_xlabel("elapsed time [h]")
    if 0 < n_train < len(el):
        for a in axes:
            a.axvline(el[n_train], color="grey", ls="--", lw=1)
        axes[0].text(
            el[n_train], 1.0, " held out →", transform=axes[0].get_xaxis_transform(), fontsize=8, va="bottom"
        )
    for a in axes:
        a.grid(alpha=0.3)
    title = "Operator's logged trajectory under the safety-aware reward (eq. 15-19)"
    te, al = summary["test"], summary["all"]
    if te["reward_per_hour"] is not None and al["reward_per_hour"] is not None:
        title += f": {al['reward_per_hour']:.1f} per hour overall, {te['reward_per_hour']:.1f} held out"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def run_reward(
    clean_dir,
    selected_json,
    som_dir,
    outdir,
    params: dict | None = None,
    train_fraction: float = 0.8,
    log=print,
) -> dict:
    """Stage ``reward``: write ``spec.json``, score the operator's log (baseline) and plot it.

    ``params`` overrides :data:`DEFAULT_PARAMS`. ``som_dir`` may be None (no
    SOM confirmation). Returns ``{"metrics", "params", "artifacts"}``.
    """
    p = {**DEFAULT_PARAMS, **(params or {})}
    unknown = sorted(set(p) - set(DEFAULT_PARAMS))
    if unknown:
        raise UserInputError(f"unknown reward parameters {unknown}; known: {list(DEFAULT_PARAMS)}")
    if not 0 < train_fraction < 1:
        raise ValueError(f"train_fraction must lie in (0, 1), got {train_fraction}")
    if not 0 < p["goal_quantile"] < 1:
        raise UserInputError(f"goal_quantile must lie in (0, 1), got {p['goal_quantile']}")
    gaussian_z(p["confidence"])
    clean_dir, outdir = Path(clean_dir), Path(outdir)
    selected = read_json(selected_json)
    target = selected["target"]
    table = _channel_table(clean_dir)
    roles = _safety_roles(clean_dir, selected, table)
    logs = pd.read_parquet(clean_dir / "logs.parquet")
    if "timestamp" in logs.columns and not logs["timestamp"].is_monotonic_increasing:
        logs = logs.sort_values("timestamp", kind="stable")
    logs = logs.reset_index(drop=True)
    needed = [target, *(r["channel"] for r in roles.values())]
    missing = [c for c in needed if c not in logs.columns]
    if missing:
        raise UserInputError(
            f"channels missing from the clean logs: {missing}", file=clean_dir / "logs.parquet"
        )
    n_train = int(len(logs) * train_fraction)
    if n_train < 2 or len(logs) - n_train < 2:
        raise UserInputError(f"too few rows ({len(logs)}) for a {train_fraction:.0%} chronological split")
    som = _som_ranks(som_dir)
    if som is None:
        log("reward: no som/contributions.csv; channels matched by role only")
    spec = build_spec(logs.iloc[:n_train], target, roles, table, som, p, log=log)
    for e in spec.meta["per_concern"]:
        log(
            f"reward: {e['concern']:<15} {e['channel']:<32} {e['side']:<4} threshold {e['threshold']:.4g}"
            f"{' (= alarm)' if e['threshold_clamped_to_alarm'] else ''}, alarm {entry_alarm(e)}, "
            f"goal {e['goal']:.4g}"
        )
    spec.save(outdir / "spec.json")

    summary, series = operator_baseline(logs, spec, n_train, p["episode_merge_s"])
    baseline = {
        "spec": str(outdir / "spec.json"),
        "channels": list(spec.channels),
        "concerns": list(spec.concerns),
        "n_train": n_train,
        "definitions": {
            "reward_mean_per_step": "mean of eq. 15 over 1-s transitions within segments",
            "reward_per_hour": "sum of eq. 15 over the transitions / hours of transitions",
            "violation_s_per_hour": "seconds with the concern beyond its safety threshold / hours of rows",
            "alarm_s_per_hour": "seconds beyond the alarm limit of channels.csv / hours of rows",
            "alarm_episodes_per_hour": "runs of seconds beyond the alarm limit (runs fewer than "
            f"{p['episode_merge_s']} s apart merged) / hours of rows",
            "splits": "train: transitions within the first n_train rows; test: within the rest; "
            "all: every one",
        },
        **summary,
    }
    write_json(outdir / "operator_baseline.json", baseline)
    save_figure(outdir / "operator_reward.png", plot_operator(spec, series, n_train, p["rolling_s"], summary))
    te = summary["test"]
    log(
        f"reward: operator baseline, held out: {te['reward_mean_per_step']:.4f} per step, "
        f"{te['reward_per_hour']:.1f} per hour, {te['violation_s_per_hour_any']:.0f} s/h beyond a threshold, "
        f"{te['alarm_s_per_hour_any']:.0f} s/h beyond an alarm"
    )
    metrics = {}
    for split in ("test", "all"):
        s = summary[split]
        metrics[f"operator_reward_per_step_{split}"] = s["reward_mean_per_step"]
        metrics[f"operator_reward_per_hour_{split}"] = s["reward_per_hour"]
        metrics[f"operator_violation_s_per_hour_{split}"] = s["violation_s_per_hour_any"]
        metrics[f"operator_alarm_s_per_hour_{split}"] = s["alarm_s_per_hour_any"]
    for e in spec.meta["per_concern"]:
        metrics[f"threshold_{e['concern']}"] = e["threshold"]
        metrics[f"goal_{e['concern']}"] = e["goal"]
        metrics[f"violation_s_per_hour_test_{e['concern']}"] = te["violation_s_per_hour"][e["concern"]]
    return {
        "metrics": {k: float(v) for k, v in metrics.items() if v is not None},
        "params": {**p, "train_fraction": train_fraction, "channels": ",".join(spec.channels)},
        "artifacts": [
            outdir / "spec.json",
            outdir / "operator_baseline.json",
            outdir / "operator_reward.png",
        ],
    }
