"""Does a learned view of the dredger see the safety limits? Violation recall and precision per concern.

The agents learn safety only through the reward (eq. 18-19), and the reward
sees the dredger only through what the SDAE decodes and the CNN predicts. A
view that smooths a peak away hides the violation from the reward. For the
same rows, the *logged* safety channels and the *seen* ones (decoded, or
predicted one or more steps ahead and decoded) are both judged by the reward's
thresholds (:meth:`RewardSpec.violations`); per concern:

- ``logged``: violation-seconds in the logs, ``seen``: in the view, ``hits``: both;
- ``recall = hits / logged`` (share of the logged violations the reward would see);
- ``precision = hits / seen`` (share of the seen ones that happened).

A concern with fewer than ``min_support`` logged violation-seconds is reported
but not ``scored``: its recall rests on too few seconds to judge (NaN where a
denominator is 0). ``any`` counts a second violated when any concern is.
"""

from __future__ import annotations

import numpy as np

from pplc.reward.spec import RewardSpec

#: Fewest logged violation-seconds held out for a concern's recall and precision to count.
MIN_SUPPORT = 20


def _counts(v: np.ndarray, s: np.ndarray) -> dict:
    logged, seen, hits = int(v.sum()), int(s.sum()), int((v & s).sum())
    return {
        "logged": logged,
        "seen": seen,
        "hits": hits,
        "recall": hits / logged if logged else float("nan"),
        "precision": hits / seen if seen else float("nan"),
    }


def limit_fidelity(spec: RewardSpec, logged, seen, min_support: int = MIN_SUPPORT) -> dict:
    """Recall and precision of the violations of ``logged`` (n, 5) as ``seen`` (n, 5), per concern.

    Both in physical units, rows aligned, channels in ``spec.channels`` order.
    ``recall_min`` / ``precision_min``: the lowest over the scored concerns
    (NaN when none is scored; a scored concern never seen counts 0 precision).
    """
    logged, seen = np.asarray(logged, dtype=float), np.asarray(seen, dtype=float)
    if logged.shape != seen.shape:
        raise ValueError(f"logged {logged.shape} and seen {seen.shape} must be the same rows and channels")
    v, s = spec.violations(logged), spec.violations(seen)
    out: dict = {"min_support": int(min_support), "rows": int(len(v))}
    scored = []
    for j, concern in enumerate(spec.concerns):
        c = _counts(v[:, j], s[:, j])
        c["scored"] = c["logged"] >= min_support
        out[concern] = c
        if c["scored"]:
            scored.append(c)
    out["any"] = _counts(v.any(-1), s.any(-1))
    out["recall_min"] = min((c["recall"] for c in scored), default=float("nan"))
    # a scored concern the view never flags has no precision; it counts as 0, it failed the concern
    out["precision_min"] = min((c["precision"] if c["seen"] else 0.0 for c in scored), default=float("nan"))
    return out


def flat_fidelity(fid: dict, prefix: str, concerns) -> dict[str, float]:
    """MLflow metrics of :func:`limit_fidelity`: ``{prefix}_recall_{concern}``, ..., ``{prefix}_recall_min``.

    Per concern and ``any``: recall, precision, logged and seen seconds.
    """
    flat = {}
    for c in [*concerns, "any"]:
        for k in ("recall", "precision", "logged", "seen"):
            flat[f"{prefix}_{k}_{c}"] = float(fid[c][k])
    flat[f"{prefix}_recall_min"] = float(fid["recall_min"])
    flat[f"{prefix}_precision_min"] = float(fid["precision_min"])
    return flat


def fidelity_line(fid: dict, concerns) -> str:
    """One log line: ``concern recall/precision (logged)`` per concern."""
    parts = []
    for c in concerns:
        d = fid[c]
        parts.append(f"{c} {d['recall']:.2f}/{d['precision']:.2f} ({d['logged']})")
    return ", ".join(parts)


def near_limits(spec: RewardSpec, h, center, band: float) -> np.ndarray:
    """``(n,)`` bool: rows where some concern is beyond ``band`` of the way from ``center`` to its threshold.

    ``h`` (n, 5) physical, ``center`` (5,) (e.g. the training mean); on each
    concern's alarm side, so ``band = 1`` is "violated" and ``band = 0.8`` the
    last fifth of the way there. The rows an SDAE loss weighs up to keep the
    peaks the reward judges.
    """
    h, center = np.asarray(h, dtype=float), np.asarray(center, dtype=float)
    edge = center + float(band) * (spec.threshold - center)
    high = np.array([s == "high" for s in spec.sides])
    return np.where(high, h > edge, h < edge).any(-1)
