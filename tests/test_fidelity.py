"""Violation recall and precision of a learned view of the dredger (pplc/reward/fidelity.py).

``spec`` (conftest): thresholds 8 on the four upper concerns, 2 on the lower one (velocity).
"""

from __future__ import annotations

import numpy as np
import pytest

from pplc.reward.fidelity import flat_fidelity, limit_fidelity, near_limits


def test_counts_recall_and_precision_per_concern(spec):
    n = 100
    logged, seen = np.full((n, 5), 5.0), np.full((n, 5), 5.0)
    logged[:30, 0] = 9.0  # density violated for 30 s in the logs ...
    seen[:15, 0] = 9.0  # ... seen in 15 of them
    seen[50:55, 0] = 8.5  # and 5 false alarms
    logged[:25, 4] = 1.0  # velocity: the lower side counts
    seen[:25, 4] = 1.5
    logged[:5, 1] = 9.0  # cutter current: only 5 s, not scored
    fid = limit_fidelity(spec, logged, seen, min_support=20)
    d = fid["density"]
    assert (d["logged"], d["seen"], d["hits"]) == (30, 20, 15)
    assert d["recall"] == pytest.approx(0.5) and d["precision"] == pytest.approx(0.75)
    assert d["scored"] and fid["velocity"]["recall"] == 1.0 and fid["velocity"]["precision"] == 1.0
    c = fid["cutter_current"]
    assert not c["scored"] and c["recall"] == 0.0 and np.isnan(c["precision"])
    assert np.isnan(fid["vacuum"]["recall"])  # nothing logged, nothing seen
    assert fid["recall_min"] == pytest.approx(0.5)  # density's; cutter's 0 is not scored
    assert fid["precision_min"] == pytest.approx(0.75)
    assert fid["any"]["logged"] == 30  # rows 0-29: density, velocity, cutter overlap
    flat = flat_fidelity(fid, "x", spec.concerns)
    assert flat["x_recall_density"] == pytest.approx(0.5)
    assert flat["x_seen_any"] == 30.0  # rows 0-24 and the 5 false ones


def test_a_scored_concern_never_seen_has_zero_precision_in_the_minimum(spec):
    logged = np.full((40, 5), 5.0)
    logged[:, 3] = 9.0
    fid = limit_fidelity(spec, logged, np.full((40, 5), 5.0))
    assert fid["vacuum"]["recall"] == 0.0 and np.isnan(fid["vacuum"]["precision"])
    assert fid["precision_min"] == 0.0 and fid["recall_min"] == 0.0


def test_shapes_must_match(spec):
    with pytest.raises(ValueError, match="same rows"):
        limit_fidelity(spec, np.zeros((3, 5)), np.zeros((4, 5)))


def test_near_limits_follows_each_concerns_side(spec):
    center = np.full(5, 5.0)
    h = np.full((4, 5), 5.0)
    h[1, 0] = 7.5  # past 80 % of the way from 5 to 8 (7.4)
    h[2, 0] = 7.3  # not yet
    h[3, 4] = 2.5  # velocity: 80 % of the way down from 5 to 2 is 2.6
    assert near_limits(spec, h, center, 0.8).tolist() == [False, True, False, True]
    assert near_limits(spec, h, center, 1.0).tolist() == [False, False, False, False]
