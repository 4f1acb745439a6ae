"""The offline RL baselines (issue 15): the logs as a Minari / d3rlpy dataset, TD3+BC and IQL, their policies.

A tiny results root is built here with the real stages' code (SDAE, reward
spec, and a one-epoch improved ensemble only to check that the offline MDP is
the learned env's), from the synthetic dredging logs of ``test_envs``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import write_clean
from test_envs import ACTION, SAFETY, TARGET, dredging_logs

from pplc.agents.networks import policy_network
from pplc.channels import read_channel_table
from pplc.controller import Controller
from pplc.controller.guard import CleaningParams
from pplc.controller.policy import load_policy
from pplc.dynamics import fit_dynamics
from pplc.envs import LearnedWorld
from pplc.io import UserInputError, write_json
from pplc.offline import dataset as dataset_stage
from pplc.offline import stage as agent_stage
from pplc.offline.agent import train
from pplc.offline.data import DATASET_ID, Transitions, build_transitions, write_minari
from pplc.reward.build import build_spec
from pplc.reward.spec import RewardSpec
from pplc.reward.stage import Params as RewardParams
from pplc.runs import window_ends
from pplc.sdae import SDAE

W = 7


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """clean/{logs.parquet,channels.csv,report.json}, sdae/{model.pt,codes.parquet}, reward/spec.json,
    dynamics/improved/model.pt: 1,200 s of logs in two segments."""
    d = tmp_path_factory.mktemp("results")
    write_clean(d / "clean", dredging_logs(1200), TARGET, ACTION, SAFETY)
    write_json(
        d / "clean/report.json",
        {
            "roles": {"timestamp": "timestamp", "target": TARGET, "action": ACTION, "safety": SAFETY},
            "params": {**dataclasses.asdict(CleaningParams()), "window": W, "train_fraction": 0.8},
        },
    )
    logs = pd.read_parquet(d / "clean/logs.parquet")
    channels = [c for c in logs.columns if c not in ("timestamp", "segment", "split", "run", ACTION)]
    train_rows = logs[logs["split"] == "train"]
    sdae = SDAE(hidden=(16, 8), code_dim=7, pretrain_epochs=0, finetune_epochs=2, batch_size=64, seed=0)
    sdae.fit(train_rows[channels]).save(d / "sdae/model.pt")
    codes = logs[["timestamp", "segment", "split", "run"]].copy()
    codes[[f"code_{i}" for i in range(sdae.n_codes)]] = sdae.encode(logs[channels])
    codes[ACTION] = logs[ACTION]
    codes.to_parquet(d / "sdae/codes.parquet", index=False)
    table = read_channel_table(d / "clean/channels.csv")
    spec = build_spec(train_rows, table, None, RewardParams(), log=lambda _: None)
    # thresholds inside the data (70th percentile on the alarm side): the safety term (eq. 18-19) counts
    h = train_rows[list(spec.channels)].to_numpy()
    high = np.array([s == "high" for s in spec.sides])
    threshold = np.where(high, np.percentile(h, 70, axis=0), np.percentile(h, 30, axis=0))
    dataclasses.replace(spec, threshold=threshold).save(d / "reward/spec.json")
    hp = {"epochs": 1, "ensemble": 2, "channels": [4, 4], "hidden": 8, "batch_size": 128}
    fit_dynamics(codes, "improved", hp, seed=0)[0].save(d / "dynamics/improved/model.pt")
    return d


def inputs_of(root) -> dict:
    return {
        "logs": root / "clean/logs.parquet",
        "codes": root / "sdae/codes.parquet",
        "reward": root / "reward/spec.json",
        "channels": root / "clean/channels.csv",
    }


@pytest.fixture(scope="module")
def built(root):
    """The ``offline-dataset`` stage's outputs under ``root/offline/dataset``."""
    out = root / "offline/dataset"
    dataset_stage.run(inputs_of(root), out, dataset_stage.Params(), log=lambda _: None)
    return out


@pytest.fixture(scope="module")
def tr(built) -> Transitions:
    return Transitions.load(built / "transitions.npz")


def build(root, logs=None) -> Transitions:
    codes = pd.read_parquet(root / "sdae/codes.parquet")
    logs = pd.read_parquet(root / "clean/logs.parquet") if logs is None else logs
    return build_transitions(codes, logs, RewardSpec.load(root / "reward/spec.json"), ACTION, W)


# --------------------------------------------------------------------------- the dataset
def test_transitions_are_the_learned_envs_mdp_on_the_logged_channels(root, tr):
    world = LearnedWorld.from_results(root)
    amap = world.action_map()
    logs = pd.read_parquet(root / "clean/logs.parquet")  # the SDAE dropped no row: codes row = log row
    spec = RewardSpec.load(root / "reward/spec.json")
    steps = tr.timeouts == 0
    t = tr.row[steps]
    # every training window with its successor in one run is one step, and nothing else
    np.testing.assert_array_equal(t, window_ends(world.frame, W, 1)["train"])
    # observation: the env's; action: the env's map of the logged setpoint; the policy fields: the env's
    np.testing.assert_array_equal(tr.observations, world.observe(world.windows(tr.row)))
    np.testing.assert_allclose(tr.actions[:, 0], amap.to_action(world.setpoints[tr.row]), atol=1e-7)
    assert (tr.meta["action"]["low_m_min"], tr.meta["action"]["high_m_min"]) == (amap.low, amap.high)
    assert tr.meta["action"]["rate_limit_m_min_per_s"] == pytest.approx(amap.rate_limit)
    fields = tr.policy_fields()
    assert torch.equal(fields["obs_mean"], world.code_mean) and torch.equal(fields["obs_std"], world.code_std)
    # reward: eq. 15 of the logged (not decoded) safety channels at t and t + 1
    h = logs[list(spec.channels)].to_numpy()
    np.testing.assert_allclose(tr.rewards[steps], spec.reward(h[t], h[t + 1]), rtol=1e-6, atol=1e-7)
    assert (tr.rewards[~steps] == 0).all() and (tr.terminals == 0).all()
    assert 0.1 < tr.meta["violation_share"] < 0.9 and tr.meta["safety_per_hour"] < 0
    # episodes: one per run here (two segments, the split), each inside one run of the training split
    run = logs["run"].to_numpy()
    for rows, _ in tr.episodes():
        assert len(set(run[tr.row[rows]])) == 1 and (logs["split"].to_numpy()[tr.row[rows]] == "train").all()
        np.testing.assert_array_equal(np.diff(tr.row[rows]), 1)
    assert tr.n_episodes == len(set(run[logs["split"] == "train"])) == 2
    assert tr.meta["transitions"] == tr.n_transitions == len(t)


def test_a_missing_safety_reading_cuts_the_episode(root, tr):
    logs = pd.read_parquet(root / "clean/logs.parquet")
    row = int(tr.row[tr.timeouts == 0][100])
    logs.loc[row, SAFETY["vacuum"]] = np.nan
    cut = build(root, logs)
    assert cut.n_episodes == tr.n_episodes + 1
    assert cut.n_transitions == tr.n_transitions - 2  # row-1 -> row and row -> row+1
    assert cut.meta["windows_without_logged_safety"] == 2 and row not in set(cut.row[cut.timeouts == 0])


def test_logs_that_are_not_the_codes_are_refused(root):
    logs = pd.read_parquet(root / "clean/logs.parquet")
    logs["timestamp"] += pd.Timedelta(hours=1)
    with pytest.raises(UserInputError, match="not the logs the SDAE encoded"):
        build(root, logs)
    with pytest.raises(UserInputError, match="not in the clean logs"):
        build(root, logs.drop(columns=[SAFETY["density"]]))


def test_minari_and_d3rlpy_read_the_same_transitions(built, tr, monkeypatch):
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(built / "minari"))
    ds = minari.load_dataset(DATASET_ID)  # local: Minari downloads only what it does not find
    assert (ds.total_episodes, ds.total_steps) == (tr.n_episodes, tr.n_transitions)
    for ep, (rows, steps) in zip(ds.iterate_episodes(), tr.episodes(), strict=True):
        np.testing.assert_array_equal(ep.observations, tr.observations[rows])
        np.testing.assert_array_equal(ep.actions, tr.actions[steps])
        np.testing.assert_allclose(ep.rewards, tr.rewards[steps])
        assert not ep.terminations.any() and ep.truncations[-1] and not ep.truncations[:-1].any()
        np.testing.assert_array_equal(ep.infos["row"], tr.row[rows])
    mdp = tr.mdp_dataset()
    assert mdp.transition_count == tr.n_transitions
    assert [e.transition_count for e in mdp.episodes] == [len(s) for _, s in tr.episodes()]


def test_minari_rewrite_replaces_the_dataset_and_a_bad_npz_is_named(tmp_path, tr):
    write_minari(tmp_path / "m", tr)
    path = write_minari(tmp_path / "m", tr)  # Minari itself refuses to overwrite: replaced whole
    assert path == tmp_path / "m" / DATASET_ID and [p.name for p in tmp_path.iterdir()] == ["m"]
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    with pytest.raises(UserInputError, match="x.npz: not an offline dataset"):
        Transitions.load(tmp_path / "x.npz")
    np.savez(tmp_path / "y.npz", observations=tr.observations)
    with pytest.raises(UserInputError, match="lacks"):
        Transitions.load(tmp_path / "y.npz")


def test_minari_dataset_under_a_relative_root(tmp_path, tr, monkeypatch):
    """The workflow's results root is relative (``results``): Minari must still write and load it."""
    import minari

    from pplc.offline.data import minari_root

    monkeypatch.chdir(tmp_path)
    path = write_minari(Path("results") / "minari", tr)
    assert path == Path("results") / "minari" / DATASET_ID and path.is_dir()
    assert not any(p.name.endswith(".tmp") for p in (tmp_path / "results").iterdir())
    with minari_root(Path("results") / "minari"):
        ds = minari.load_dataset(DATASET_ID)
    assert ds.total_steps == tr.n_transitions


# --------------------------------------------------------------------------- the baselines
@pytest.mark.parametrize("algo", ["td3bc", "iql"])
def test_each_baseline_trains_and_its_policy_is_d3rlpys(root, built, tr, algo, tmp_path):
    out = tmp_path / algo
    params = agent_stage.Params(algo=algo, seeds=(0,), gradient_steps=6, log_interval=4)
    result = agent_stage.run({"transitions": built / "transitions.npz"}, out, params, log=lambda _: None)
    curve = pd.read_csv(out / "seed0/curve.csv")
    assert curve["step"].tolist() == [4, 6] and np.isfinite(curve["critic_loss"]).all()
    assert "seed0" in result.children and result.children["seed0"].curves["critic_loss"]
    policy = load_policy(out / "seed0/policy.pt")
    assert policy["algo"] == algo and policy["hidden"] == [256, 256] and policy["window"] == W
    # the exported actor acts as d3rlpy's predict (IQL: the Gaussian's mean through tanh)
    res = train(
        tr.mdp_dataset(),
        algo,
        0,
        6,
        log_interval=4,
        probe_obs=tr.observations[:8],
        probe_actions=tr.actions[:8],
    )
    for k, v in res.actor.items():
        assert torch.equal(v, policy["actor"][k]), k  # the stage's seed 0 is this run
    obs = tr.observations[::50]
    with torch.no_grad():
        ours = policy_network(policy["actor"])(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(ours, res.learner.predict(obs), atol=1e-6)
    assert np.abs(ours - tr.actions[::50]).max() > 1e-3  # not the logged actions by construction
    # the deployable controller wraps it unchanged and acts as predict on a window of logged codes
    c = Controller.for_policies(
        [policy],
        root / "sdae/model.pt",
        root / "clean/channels.csv",
        root / "clean/report.json",
        root / "clean/logs.parquet",
    )[0]
    assert c.algo == algo and c.limits == (policy["action"]["low_m_min"], policy["action"]["high_m_min"])
    np.testing.assert_allclose(c.actor(obs[3]), res.learner.predict(obs[3:4])[0], atol=1e-5)


def test_same_seed_same_weights_another_seed_others(tr):
    def actor(seed):
        kw = {"log_interval": 5, "probe_obs": tr.observations[:4], "probe_actions": tr.actions[:4]}
        return train(tr.mdp_dataset(), "td3bc", seed, 5, log=lambda _: None, **kw).actor

    a, b, c = actor(0), actor(0), actor(1)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["0.weight"], c["0.weight"])


def test_steps_are_the_transitions_within_each_episode(tr):
    """``steps()``: (s_t, a_t, r_t, s_t+1, d_t) of every step, never across an episode's end."""
    obs, act, rew, nxt, done = tr.steps()
    assert len(obs) == tr.n_transitions == len(nxt) == len(act) == len(rew) == len(done)
    k = 0
    for rows, steps in tr.episodes():
        np.testing.assert_array_equal(obs[k : k + len(steps)], tr.observations[steps])
        np.testing.assert_array_equal(nxt[k : k + len(steps)], tr.observations[steps + 1])
        np.testing.assert_array_equal(rew[k : k + len(steps)], tr.rewards[steps])
        assert steps[-1] + 1 == rows[-1]
        k += len(steps)
    assert k == len(obs)
