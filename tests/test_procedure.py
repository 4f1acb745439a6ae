"""The dredging procedure (pplc.plant.procedure): stops the plant imposes whoever holds the lever.

Short runs: a plant whose first anchor move is due early and short
(:data:`EARLY`), so that a few simulated minutes cover a carriage reset and an
anchor move.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from pplc.plant import CSDPlantEnv, Operator, Plant, PlantParams, run_simulation, summarize
from pplc.plant.instruments import CHANNEL_INDEX, CHANNEL_NAMES
from pplc.plant.layout import Y
from pplc.plant.procedure import (
    ANCHOR_MOVE,
    CARRIAGE_RESET,
    anchor_moves,
    carriage_reset_duration_s,
)

#: Anchor moves every 36 min on average, the first exactly then (2160 s), 2-3 min long.
EARLY = PlantParams.from_config(
    {
        "procedure": {
            "anchor_moves_per_12h": 20.0,
            "anchor_first_min_share": 1.0,
            "anchor_move_min_s": 120.0,
            "anchor_move_max_s": 180.0,
        }
    }
)
SEED = 0
I_SP = CHANNEL_INDEX["swing_speed_setpoint_m_min"]
I_RESET = CHANNEL_INDEX["carriage_reset_flag"]
I_ANCHOR = CHANNEL_INDEX["anchor_move_flag"]


@pytest.fixture(scope="module")
def sim():
    return run_simulation(0.75, SEED, EARLY)


def test_schedule_and_durations_come_from_the_seed_alone():
    params = PlantParams()
    d = [carriage_reset_duration_s(params, 0, k) for k in range(40)]
    assert d == [carriage_reset_duration_s(params, 0, k) for k in range(40)]
    pr = params.procedure
    assert all(pr.carriage_reset_min_s <= x <= pr.carriage_reset_max_s for x in d) and len(set(d)) > 10
    assert d != [carriage_reset_duration_s(params, 1, k) for k in range(40)]
    moves = anchor_moves(params, 0, 12 * 3600)
    assert 1 <= len(moves) <= 3 and moves == anchor_moves(params, 0, 12 * 3600)
    assert all(600 <= dur <= 1200 for _, dur in moves)
    assert anchor_moves(EARLY, 0, 3600)[0] == (2160, anchor_moves(EARLY, 0, 2200)[0][1])
    off = PlantParams.from_config({"procedure": {"anchor_moves_per_12h": 0.0}})
    assert anchor_moves(off, 0, 1e6) == []


def test_logs_hold_the_swing_during_forced_stops(sim):
    """Flags on the rows before held seconds; the logged setpoint is the interlock's 0; seeded durations."""
    proc = sim.plant.procedure
    kinds = [k for k, _, _ in proc.events]
    assert ANCHOR_MOVE in kinds and CARRIAGE_RESET in kinds
    resets = [(a, b) for k, a, b in proc.events if k == CARRIAGE_RESET]
    assert [b - a for a, b in resets] == [
        carriage_reset_duration_s(EARLY, SEED, k) for k in range(len(resets))
    ]
    (a0, b0) = next((a, b) for k, a, b in proc.events if k == ANCHOR_MOVE)
    assert a0 == 2160 or any(a < 2160 <= b and b == a0 for a, b in resets)  # on time, or after a reset
    logs = sim.logs[list(CHANNEL_NAMES)].to_numpy()
    held = np.zeros(len(logs), bool)
    for _, a, b in proc.events:
        held[a:b] = True
    assert np.all(logs[held, I_SP] == 0.0)  # whatever the operator's lever said
    flag = sim.truth[:, Y.CARRIAGE_RESET_FLAG] + sim.truth[:, Y.ANCHOR_MOVE_FLAG]
    np.testing.assert_array_equal(flag[:-1] > 0.5, held[1:])  # row k says: second k + 1 is held
    for i, yi in ((I_RESET, Y.CARRIAGE_RESET_FLAG), (I_ANCHOR, Y.ANCHOR_MOVE_FLAG)):
        shown = ~np.isnan(logs[:, i])  # a plain flag: exact where the display did not drop out
        np.testing.assert_array_equal(logs[shown, i], sim.truth[shown, yi])
    assert np.all(sim.truth[b0 - 30 : b0, Y.SWING_SPEED_M_MIN] == 0.0)  # standing still in the move
    s = summarize(sim)
    assert s["forced_stops_anchor_move"] >= 1 and s["forced_stops_carriage_reset"] == len(resets)
    assert s["forced_stop_seconds_total"] == int(held.sum())
    assert s["stepping_stops"] == sim.operator.counts()["step_stop"]


def test_same_seed_same_logs_with_forced_stops(sim):
    again = run_simulation(0.75, SEED, EARLY)
    assert again.logs.equals(sim.logs)
    assert again.plant.procedure.events == sim.plant.procedure.events


def test_operator_waits_out_a_forced_stop_and_resumes(sim):
    op = sim.operator
    seen = [(k, a, b) for k, a, b in op.events if k in (ANCHOR_MOVE, CARRIAGE_RESET)]
    assert len(seen) == len(sim.plant.procedure.events)
    assert op.counts()[ANCHOR_MOVE] >= 1
    sp = sim.truth[:, Y.SETPOINT_M_MIN]
    starts = {a for _, a, _ in sim.plant.procedure.events}
    for kind, a, b in sim.plant.procedure.events:
        if b < len(sp) and b not in starts:  # the first second free again: the lever is back
            before = sp[a - 1]
            assert sp[b] > 0.0, kind
            if before > 0.0:
                assert 0.8 * before <= sp[b] <= before + 1e-6, kind  # about the former speed


def test_constant_setpoint_meets_the_same_anchor_move():
    """From a log replay, a controller that never stops is held as long as the operator in an anchor move."""
    env = CSDPlantEnv(EARLY, horizon=900)
    t0 = 1800
    env.reset(options={"log_seed": SEED, "start_s": t0})
    snap, op = env.plant.snapshot(), copy.deepcopy(env.operator)

    def run(controller):
        env.plant.restore(snap)
        obs = env.plant.observation.astype(np.float32)
        infos, obs_rows = [], []
        for k in range(900):
            obs, _, _, _, info = env.step(controller(obs, t0 + k))
            infos.append(info)
            obs_rows.append(obs)
        return infos, np.array(obs_rows), list(env.plant.procedure.events)

    opr = copy.deepcopy(op)
    by_op = run(opr.act)
    by_const = run(lambda obs, t: np.array([14.0], np.float32))
    for infos, obs, events in (by_op, by_const):
        anchor = [(a, b) for k, a, b in events if k == ANCHOR_MOVE]
        assert len(anchor) == 1 and t0 < anchor[0][0] and anchor[0][1] < t0 + 900
        n_anchor = sum(i["forced_stop"] == ANCHOR_MOVE for i in infos)
        assert n_anchor == anchor[0][1] - anchor[0][0]
        forced = np.array([i["forced_stop"] != "" for i in infos])
        sp = np.array([i["setpoint_m_min"] for i in infos])
        assert np.all(sp[1:][forced[:-1]] == 0.0)  # the interlock's 0 is in force
        flags = obs[:, I_RESET] + obs[:, I_ANCHOR]  # the displays show it
        np.testing.assert_array_equal(flags > 0.5, forced)
        resets = [(a, b) for k, a, b in events if k == CARRIAGE_RESET]
        k0 = sum(1 for k, a, _ in snap["procedure"]["events"] if k == CARRIAGE_RESET)
        for j, (a, b) in enumerate(r for r in resets if r[0] >= t0):
            assert b - a == carriage_reset_duration_s(EARLY, SEED, k0 + j)
        assert all(isinstance(i["swinging"], bool) for i in infos)
    d_op = [b - a for k, a, b in by_op[2] if k == ANCHOR_MOVE]
    d_const = [b - a for k, a, b in by_const[2] if k == ANCHOR_MOVE]
    assert d_op == d_const
    assert np.mean([i["swinging"] for i in by_const[0]]) < 0.9  # even it stands still


def test_snapshot_restore_across_a_forced_stop():
    plant = Plant(EARLY, SEED, sensor_faults=True)
    op = Operator(EARLY, SEED)
    obs = plant.observation
    for t in range(2100):
        obs = plant.step(op.act(obs, t)[0])
    snap, op_snap = plant.snapshot(), copy.deepcopy(op)

    def rollout():
        plant.restore(snap)
        o = copy.deepcopy(op_snap)
        obs = plant.observation
        rows, stops = [], []
        for t in range(2100, 2450):
            rows.append(plant.step(o.act(obs, t)[0]).copy())
            obs = rows[-1]
            stops.append((plant.forced_stop, plant.forced_stop_remaining_s))
        return np.array(rows), stops

    a, sa = rollout()
    b, sb = rollout()
    np.testing.assert_array_equal(a, b)
    assert sa == sb and any(k == ANCHOR_MOVE for k, _ in sa)
    remaining = [r for k, r in sa if k == ANCHOR_MOVE]
    assert remaining == sorted(remaining, reverse=True) and remaining[-1] == 1
