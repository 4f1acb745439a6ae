"""Tests of pplc.envs: the learned dredger as Gymnasium environments (source §4.4, §5.3, eq. 14-19).

Every test runs on a tiny results root built here from synthetic logs with the
real stages' code (SDAE, reward spec, improved CNN ensemble), as the workflow
would lay it out.
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from conftest import ROOT, write_clean
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from scipy.signal import lfilter

from pplc.channels import read_channel_table
from pplc.dynamics import DynamicsModel, fit_dynamics
from pplc.envs import (
    ENV_ID,
    ActionMap,
    LearnedDredgerEnv,
    LearnedDredgerVectorEnv,
    LearnedWorld,
    dredging_rate_limit,
    make_learned_env,
)
from pplc.envs.episodes import RESET_INFO, STEP_INFO
from pplc.line_memory import COLUMN as LINE_MEMORY
from pplc.line_memory import LineMemory
from pplc.reward.build import build_spec
from pplc.reward.spec import RewardSpec
from pplc.reward.stage import Params as RewardParams
from pplc.runs import window_ends
from pplc.sdae import SDAE

TARGET, ACTION = "slurry_cv_pct", "swing_speed_setpoint_m_min"
SAFETY = {
    "density": "mixture_density_t_m3",
    "cutter_current": "cutter_motor_current_a",
    "pump_current": "pump_motor_current_a",
    "vacuum": "suction_vacuum_kpa",
    "velocity": "flow_velocity_m_s",
}


def _lag(x, tau):
    a = np.exp(-1.0 / tau)
    return lfilter([1 - a], [1, -a], x, zi=[a * x[0]])[0]


def dredging_logs(n: int = 2400, seed: int = 0) -> pd.DataFrame:
    """1 Hz logs whose channels follow the swing setpoint with lags; stops (setpoint 0) now and then."""
    rng = np.random.default_rng(seed)
    hold = np.repeat(rng.uniform(4, 20, n // 20 + 1), 20)[:n]
    setpoint = np.round(_lag(hold, 8), 1)
    for start in range(300, n, 700):  # the operator stops for stepping
        setpoint[start : start + 40] = 0.0
    swing = np.concatenate([[setpoint[0]], _lag(setpoint, 3)[:-1]])
    cv = _lag(25 * np.tanh(swing / 14), 10)
    line = _lag(cv, 60)
    ch = {
        TARGET: cv,
        SAFETY["density"]: 1.025 + cv / 100 * 1.625,
        SAFETY["velocity"]: 5.9 - 1.1 * np.tanh(line / 14) - 0.015 * cv,
        SAFETY["vacuum"]: 28 + 1.1 * cv + 2 * np.tanh(line / 10),
        SAFETY["cutter_current"]: 60 + 4 * swing,
        SAFETY["pump_current"]: 140 + 0.8 * cv - 0.2 * line,
        "spillage_pct": 5 + 25 / (1 + np.exp(-(swing - 15) / 2)),
    }
    ch = {k: v + 0.02 * np.std(v) * rng.standard_normal(n) for k, v in ch.items()}
    df = pd.DataFrame(ch)
    df.insert(0, "timestamp", pd.Timestamp("2024-05-01 06:00") + pd.to_timedelta(np.arange(n), unit="s"))
    df.insert(1, "segment", (np.arange(n) >= n // 3).astype("int64"))
    df[ACTION] = setpoint
    return df


def build_root(d, sdae_kw: dict, ensemble: int, line_memory: bool = False):
    """A results root as the workflow writes it: clean/channels.csv, sdae/{model.pt,codes.parquet},
    reward/spec.json, dynamics/improved/model.pt (K = ``ensemble``, small widths, one epoch).
    ``line_memory``: the state carries the target's line memory (M2's tau), as ``sdae.line_memory``."""
    write_clean(d / "clean", dredging_logs(), TARGET, ACTION, SAFETY)
    logs = pd.read_parquet(d / "clean" / "logs.parquet")
    table = read_channel_table(d / "clean" / "channels.csv")
    channels = [c for c in logs.columns if c not in ("timestamp", "segment", "split", "run", ACTION)]
    train = logs[logs["split"] == "train"]
    sdae = SDAE(hidden=(16, 8), pretrain_epochs=1, batch_size=64, seed=0, **sdae_kw)
    sdae.fit(train[channels])
    if line_memory:
        k = sdae.channels_.index(TARGET)
        sdae.line_memory_ = LineMemory.fit(
            TARGET, train[TARGET], train[SAFETY["velocity"]], train[ACTION], train["run"],
            mean=float(sdae.mean_[k]), scale=float(sdae.scale_[k]),
        )  # fmt: skip
    sdae.save(d / "sdae" / "model.pt")
    codes = logs[["timestamp", "segment", "split", "run"]].copy()
    codes[[f"code_{i}" for i in range(sdae.n_codes)]] = sdae.encode(logs[channels])
    if line_memory:
        codes[LINE_MEMORY] = sdae.line_memory_.over_logs(logs[TARGET], logs["run"])
    codes[ACTION] = logs[ACTION]
    codes.to_parquet(d / "sdae" / "codes.parquet", index=False)
    build_spec(train, table, None, RewardParams(), log=lambda _: None).save(d / "reward" / "spec.json")
    hp = {"epochs": 1, "ensemble": ensemble, "channels": [8, 8], "hidden": 16, "batch_size": 64}
    model, _ = fit_dynamics(codes, "improved", hp, seed=0)
    model.save(d / "dynamics" / "improved" / "model.pt")
    return d


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return build_root(tmp_path_factory.mktemp("results"), {"code_dim": 7, "finetune_epochs": 6}, ensemble=3)


@pytest.fixture(scope="module")
def world(root):
    return LearnedWorld.from_results(root)


def rollout(env, seed, steps, actions=None):
    """Observations, rewards and infos of ``steps`` steps after ``reset(seed)`` (actions seeded too)."""
    obs, info = env.reset(seed=seed)
    acts = np.random.default_rng(seed + 100).uniform(-1, 1, (steps, 1)).astype(np.float32)
    acts = acts if actions is None else actions
    out = [(obs, 0.0, False, False, info)]
    for a in acts:
        out.append(env.step(a))
    return out


# --------------------------------------------------------------------------- #
# the single env
# --------------------------------------------------------------------------- #
@pytest.mark.filterwarnings("ignore:.*infinity")  # the checker's note on the unbounded observation box
def test_passes_the_gymnasium_checker(root, world):
    check_env(LearnedDredgerEnv(world=world, horizon=30), skip_render_check=True)
    env = gym.make(ENV_ID, results=str(root), horizon=30)
    check_env(env.unwrapped, skip_render_check=True)
    assert isinstance(env.unwrapped, LearnedDredgerEnv)
    assert env.observation_space == gym.spaces.Box(-np.inf, np.inf, (49,), np.float32)
    assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    assert isinstance(make_learned_env(root, horizon=5), LearnedDredgerEnv)


def test_importing_the_package_registers_without_torch_and_never_sees_the_plant():
    code = "import sys, gymnasium, pplc.envs; assert 'torch' not in sys.modules; "
    code += "import pplc.envs.learned, pplc.envs.vector; assert 'pplc.plant' not in sys.modules; "
    code += "print(pplc.envs.ENV_ID in gymnasium.registry)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"


def test_observation_is_the_standardised_code_window(world):
    env = LearnedDredgerEnv(world=world, horizon=10)
    obs, info = env.reset(seed=3)
    assert set(info) == set(RESET_INFO)
    row = int(info["start_row"])
    assert row in set(world.starts.tolist())
    window = world.codes[row - 6 : row + 1]
    st = world.model.stats
    np.testing.assert_allclose(
        obs, ((window - st["code_mean"]) / st["code_std"]).ravel(), rtol=1e-6, atol=1e-6
    )
    assert obs.dtype == np.float32 and obs.shape == (49,)
    assert info["setpoint_m_min"] == world.setpoints[row]  # the operator's setpoint at the last row
    # starts: training rows, the whole window in one run, the operator dredging at its last row
    frame = world.frame
    assert set(world.starts) <= set(window_ends(frame, 7, 0)["train"])
    assert (world.setpoints[world.starts] > 0).all()
    assert len(world.starts) < len(window_ends(frame, 7, 0)["train"])  # the stops are left out
    run = frame["run"].to_numpy()
    assert (run[world.starts - 6] == run[world.starts]).all()
    assert (frame["split"].to_numpy()[world.starts] == "train").all()


def test_transition_reward_and_info(root, world):
    """Noise off: the next code is the ensemble mean; the reward is eq. 15 on the SDAE-decoded channels."""
    env = LearnedDredgerEnv(world=world, horizon=12, transition_noise=0.0)
    sdae = SDAE.load(root / "sdae" / "model.pt")
    spec = RewardSpec.load(root / "reward" / "spec.json")
    model = DynamicsModel.load(root / "dynamics" / "improved" / "model.pt")
    idx = [sdae.channels_.index(c) for c in spec.channels]
    st = model.stats
    obs, info = env.reset(seed=0)
    hist = obs.reshape(7, 7) * st["code_std"] + st["code_mean"]
    h_prev = sdae.decode(hist[-1])[idx]
    np.testing.assert_allclose(info["safety_channels"], h_prev, rtol=1e-5)
    setpoint = info["setpoint_m_min"]
    amap = env.action_map
    for t in range(12):
        a = np.array([np.sin(t)], dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(a)
        assert set(info) == set(STEP_INFO)
        want_setpoint = np.clip(amap.target(a[0]), setpoint - amap.rate_limit, setpoint + amap.rate_limit)
        assert info["setpoint_m_min"] == pytest.approx(want_setpoint)
        mean, std = model.predict(hist, want_setpoint)
        nxt = obs.reshape(7, 7) * st["code_std"] + st["code_mean"]
        np.testing.assert_allclose(nxt[:-1], hist[1:], atol=1e-5)
        np.testing.assert_allclose(nxt[-1], mean, atol=1e-4)
        assert info["ensemble_std"] == pytest.approx(std.mean(), rel=1e-4)
        h_next = sdae.decode(mean)[idx]
        np.testing.assert_allclose(info["safety_channels"], h_next, rtol=1e-4)
        assert info["concentration"] == pytest.approx(
            sdae.decode(mean)[sdae.channels_.index(TARGET)], rel=1e-4
        )
        parts = spec.evaluate(h_prev, h_next)
        assert reward == pytest.approx(float(parts["reward"]), abs=1e-5)
        assert reward == pytest.approx(info["tendency"] + info["safety"])
        assert info["violations"].dtype == np.bool_ and info["violations"].shape == (5,)
        assert info["uncertainty_penalty"] == 0.0
        assert not terminated and truncated == (t == 11)
        hist, h_prev, setpoint = nxt, h_next, info["setpoint_m_min"]


def test_transition_noise_is_residual_std_per_code(world):
    sigma, st = world.residual_std, world.model.stats
    # the deviation from the noiseless mean is residual_std × N(0, 1) per code
    env0 = LearnedDredgerEnv(world=world, transition_noise=0.0)
    env2 = LearnedDredgerEnv(world=world, transition_noise=2.0)
    z = []
    for seed in range(40):
        o0, _ = env0.reset(seed=seed)
        env2.reset(seed=seed)
        a = np.array([0.0], np.float32)
        n0 = env0.step(a)[0].reshape(7, 7)[-1] * st["code_std"]
        n2 = env2.step(a)[0].reshape(7, 7)[-1] * st["code_std"]
        z.append((n2 - n0) / (2.0 * sigma))
    z = np.array(z)
    assert 0.6 < z.std() < 1.4 and abs(z.mean()) < 0.3


def test_same_seed_same_trajectory(world):
    env = LearnedDredgerEnv(world=world, horizon=40)
    a, b = rollout(env, 7, 30), rollout(env, 7, 30)
    other = rollout(env, 8, 30)
    for (oa, ra, *_), (ob, rb, *_) in zip(a, b):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb
    assert not np.array_equal(a[-1][0], other[-1][0])


def test_start_row_option(world):
    env = LearnedDredgerEnv(world=world, horizon=5)
    row = int(world.starts[10])
    _, info = env.reset(seed=0, options={"start_row": row})
    assert info["start_row"] == row
    with pytest.raises(ValueError, match="start_row"):
        env.reset(options={"start_row": 2})  # no 7-row window ends there


# --------------------------------------------------------------------------- #
# the action map and its rate limit
# --------------------------------------------------------------------------- #
def test_action_map():
    m = ActionMap(0.0, 20.0, rate_limit=2.0)
    assert m.target(-1) == 0 and m.target(1) == 20 and m.target(0) == 10 and m.target(5) == 20
    assert m.to_setpoint(1.0, 10.0) == 12.0 and m.to_setpoint(-1.0, 10.0) == 8.0
    assert m.to_setpoint(0.05, 10.0) == pytest.approx(10.5)  # within the limit: the target itself
    np.testing.assert_allclose(m.to_setpoint([1.0, -1.0], [19.5, 0.5]), [20.0, 0.0])
    np.testing.assert_allclose(m.to_action(m.target(np.linspace(-1, 1, 9))), np.linspace(-1, 1, 9))
    assert m.to_action(30.0) == 1.0
    with pytest.raises(ValueError):
        ActionMap(5.0, 5.0, 1.0)
    with pytest.raises(ValueError):
        ActionMap(0.0, 5.0, 0.0)


def test_default_rate_limit_is_the_operators_percentile(world):
    frame = world.frame
    s = frame[ACTION].to_numpy()
    run, split = frame["run"].to_numpy(), frame["split"].to_numpy()
    pairs = [
        abs(s[t + 1] - s[t])
        for t in range(len(s) - 1)
        if run[t] == run[t + 1] and split[t] == "train" and s[t] > 0 and s[t + 1] > 0
    ]
    want = np.percentile(pairs, 99)
    assert dredging_rate_limit(frame, ACTION, 99) == pytest.approx(want)
    env = LearnedDredgerEnv(world=world)
    assert env.action_map.rate_limit == pytest.approx(want)
    assert env.action_map.low == world.model.action_low and env.action_map.high == world.model.action_high
    assert LearnedDredgerEnv(world=world, rate_limit_percentile=50).action_map.rate_limit <= want
    assert LearnedDredgerEnv(world=world, rate_limit_m_min_per_s=0.5).action_map.rate_limit == 0.5


# --------------------------------------------------------------------------- #
# beyond the source: MOPO's penalty
# --------------------------------------------------------------------------- #
def test_uncertainty_penalty(world):
    base = rollout(LearnedDredgerEnv(world=world, horizon=20), 4, 15)
    pen = rollout(LearnedDredgerEnv(world=world, horizon=20, uncertainty_penalty=3.0), 4, 15)
    for (_, rb, *_, ib), (_, rp, *_, ip) in zip(base[1:], pen[1:]):
        assert ip["uncertainty_penalty"] == pytest.approx(3.0 * ib["ensemble_std"])
        assert rp == pytest.approx(rb - 3.0 * ib["ensemble_std"])


# --------------------------------------------------------------------------- #
# the vector env
# --------------------------------------------------------------------------- #
def _close(a, b):
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=1e-5, atol=1e-5)


def _same_info(ours: dict, theirs: dict):
    """Where Gymnasium's info holds a key for an env, ours holds the same (masks and values)."""
    for key, value in theirs.items():
        if key.startswith("_"):
            continue
        mask = theirs[f"_{key}"]
        np.testing.assert_array_equal(ours[f"_{key}"][mask], mask[mask])
        if key == "final_obs":
            for i in np.flatnonzero(mask):
                _close(ours[key][i], value[i])
        elif key == "final_info":
            _same_info(ours[key], value)
        else:
            _close(ours[key][mask], value[mask])


def test_vector_env_equals_gymnasiums_same_step_autoreset(world):
    """N = 3 with one ensemble forward a step against SyncVectorEnv(SAME_STEP) of single envs."""
    opts = dict(horizon=6)
    ours = LearnedDredgerVectorEnv(3, world=world, **opts)
    assert ours.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    theirs = SyncVectorEnv(
        [lambda: LearnedDredgerEnv(world=world, **opts)] * 3, autoreset_mode=AutoresetMode.SAME_STEP
    )
    o1, i1 = ours.reset(seed=[5, 6, 7])
    o2, i2 = theirs.reset(seed=[5, 6, 7])
    _close(o1, o2)
    _same_info(i1, i2)
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 3, 1)).astype(np.float32)
    ended = 0
    for a in actions:
        s1, s2 = ours.step(a), theirs.step(a)
        for x, y in zip(s1[:4], s2[:4]):
            _close(x, y)
        _same_info(s1[4], s2[4])
        assert set(s1[4]) >= set(s2[4])
        ended += int(s1[4].get("_final_obs", np.zeros(3, bool)).sum())
    assert ended == 9  # every env restarted at steps 6, 12 and 18
    assert s1[0].shape == (3, 49) and s1[0].dtype == np.float32
    assert s1[4]["violations"].shape == (3, 5) and s1[4]["safety_channels"].shape == (3, 5)


def test_vector_env_final_obs_and_info(world):
    env = LearnedDredgerVectorEnv(2, world=world, horizon=3, transition_noise=0.0)
    env.reset(seed=0)
    for _ in range(2):
        obs, reward, terminated, truncated, info = env.step(np.zeros((2, 1), np.float32))
        assert "final_obs" not in info and info["_tendency"].all()
    obs, reward, terminated, truncated, info = env.step(np.zeros((2, 1), np.float32))
    assert truncated.all() and not terminated.any()
    assert info["_final_obs"].all() and info["_final_info"].all()
    fin = info["final_info"]
    assert set(STEP_INFO) <= set(fin) and fin["_tendency"].all()
    assert not info["_tendency"].any() and info["_start_row"].all()  # the top level: the new episodes
    for i in range(2):
        assert not np.allclose(info["final_obs"][i], obs[i])
        assert obs[i].shape == (49,)


def test_vector_seeds_are_per_env(world):
    def trajectory(seeds):
        env = LearnedDredgerVectorEnv(3, world=world, horizon=8)
        obs, _ = env.reset(seed=seeds)
        out = [obs]
        for t in range(20):
            out.append(env.step(np.full((3, 1), np.cos(t), np.float32))[0])
        return np.stack(out)

    a, b = trajectory([1, 2, 3]), trajectory([1, 99, 3])
    _close(a[:, [0, 2]], b[:, [0, 2]])
    assert not np.allclose(a[:, 1], b[:, 1])
    _close(trajectory(1), a)  # seed=s means s, s+1, ...


def test_make_vec_uses_the_vector_env(root):
    env = gym.make_vec(ENV_ID, num_envs=2, results=str(root), horizon=4)
    assert isinstance(env, LearnedDredgerVectorEnv) and env.num_envs == 2
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 49) and env.observation_space.shape == (2, 49)


def test_an_env_made_from_a_results_root_is_the_studys_bounded_world(root, world):
    """gymnasium.make from a results root trains in the world the agents trained in (agents.bounded)."""
    assert not world.bounded  # the class alone: the source's unbounded world
    for env in (
        gym.make(ENV_ID, results=str(root)).unwrapped,
        gym.make_vec(ENV_ID, num_envs=2, results=str(root)),
    ):
        assert env.world.bounded and torch.isfinite(env.world.state_high).all()


# --------------------------------------------------------------------------- #
# any Gymnasium agent: stable-baselines3's TD3
# --------------------------------------------------------------------------- #
def test_td3_trains_against_the_learned_env(world):
    from stable_baselines3 import TD3

    old = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        env = LearnedDredgerEnv(world=world, horizon=100)
        agent = TD3(
            "MlpPolicy",
            env,
            learning_starts=50,
            batch_size=64,
            policy_kwargs={"net_arch": [64, 64]},
            seed=0,
            device="cpu",
        )
        agent.learn(total_timesteps=300)
        obs, _ = env.reset(seed=0)
        action, _ = agent.predict(obs, deterministic=True)
        assert action.shape == (1,) and -1 <= action[0] <= 1
        assert agent.num_timesteps == 300
    finally:
        torch.set_num_threads(old)


@pytest.fixture(scope="module")
def carry_root(tmp_path_factory):
    """As ``root``, with the SDAE carrying the target and the safety channels beside its code."""
    kw = {"code_dim": 3, "finetune_epochs": 3, "explicit": [*SAFETY.values(), TARGET]}
    return build_root(tmp_path_factory.mktemp("carry"), kw, ensemble=2)


def test_explicit_channels_are_read_from_the_state_and_kept_within_their_training_range(carry_root, root):
    """carry_focus: the reward's channels are the state's explicit elements, bounded by the training logs."""
    world = LearnedWorld.from_results(carry_root)
    assert world.code_dim == 3 + 6 and world.explicit == [*SAFETY.values(), TARGET]
    logs = pd.read_parquet(carry_root / "clean" / "logs.parquet")
    train = logs[logs["split"] == "train"][[*world.spec.channels, TARGET]].to_numpy()
    envs = LearnedDredgerVectorEnv(4, world=world, horizon=300, transition_noise=40.0)
    envs.reset(seed=[0, 1, 2, 3])
    sdae = SDAE.load(carry_root / "sdae" / "model.pt")
    idx = [sdae.channels_.index(c) for c in world.explicit]
    for _ in range(200):
        _, reward, _, _, info = envs.step(np.ones((4, 1), dtype=np.float32))
        assert np.isfinite(reward).all()
        state = envs._episodes.history[:, -1].numpy()
        assert (state >= world.state_low.numpy()).all() and (state <= world.state_high.numpy()).all()
        seen = np.column_stack([info["safety_channels"], info["concentration"]])
        np.testing.assert_allclose(seen, state[:, 3:] * sdae.scale_[idx] + sdae.mean_[idx], rtol=1e-6)
        assert (seen >= train.min(0) - 1e-4 * np.abs(train.min(0))).all()
        assert (seen <= train.max(0) + 1e-4 * np.abs(train.max(0))).all()
    assert (
        torch.isfinite(world.state_low).all() and torch.isinf(LearnedWorld.from_results(root).state_low).all()
    )


def test_a_bounded_world_keeps_the_state_within_its_training_range(root, world):
    """``bounded``: any world (here the plain 7-code one) can keep its state in the training codes' range."""
    assert not world.bounded and torch.isinf(world.state_high).all()  # the source's world: unbounded
    bounded = LearnedWorld.from_results(root, bounded=True)
    train = bounded.codes[bounded.frame["split"].to_numpy() == "train"]
    np.testing.assert_array_equal(bounded.state_low.numpy(), train.min(0))
    np.testing.assert_array_equal(bounded.state_high.numpy(), train.max(0))
    free, kept = (
        LearnedDredgerVectorEnv(3, world=w, horizon=300, transition_noise=40.0) for w in (world, bounded)
    )
    free.reset(seed=[0, 1, 2])
    kept.reset(seed=[0, 1, 2])
    left = False
    for _ in range(100):
        free.step(np.ones((3, 1), dtype=np.float32))
        kept.step(np.ones((3, 1), dtype=np.float32))
        state = kept._episodes.history[:, -1].numpy()
        assert (state >= train.min(0)).all() and (state <= train.max(0)).all()
        loose = free._episodes.history[:, -1].numpy()
        left |= bool(((loose < train.min(0)) | (loose > train.max(0))).any())
    assert left  # at this noise the unbounded world leaves the range: the bound is what keeps it in


@pytest.fixture(scope="module")
def memory_root(tmp_path_factory):
    """As ``root``, with the line memory as the state's last element."""
    kw = {"code_dim": 4, "finetune_epochs": 3}
    return build_root(tmp_path_factory.mktemp("memory"), kw, ensemble=2, line_memory=True)


def test_the_line_memory_follows_m1_on_the_decoded_concentration(memory_root):
    """The state's last element starts at the logs' memory and moves by M1 on each step's decoded Cv."""
    world = LearnedWorld.from_results(memory_root)
    lm = world.line_memory
    assert lm is not None and world.code_dim == 4 + 1 and world.model.code_columns[-1] == LINE_MEMORY
    envs = LearnedDredgerVectorEnv(3, world=world, horizon=100, transition_noise=1.0)
    _, info = envs.reset(seed=[0, 1, 2])
    m = world.frame[LINE_MEMORY].to_numpy()[info["start_row"]]
    np.testing.assert_allclose(envs._episodes.history[:, -1, -1].numpy(), m, rtol=1e-6)
    rng = np.random.default_rng(0)
    for _ in range(60):
        _, _, _, _, info = envs.step(rng.uniform(-1, 1, (3, 1)).astype(np.float32))
        m = m + (lm.standardise(info["concentration"]) - m) / lm.tau_s
        np.testing.assert_allclose(envs._episodes.history[:, -1, -1].numpy(), m, rtol=1e-5, atol=1e-6)
    obs = envs._episodes.observe().reshape(3, world.window, world.code_dim)
    mean, std = world.code_mean.numpy(), world.code_std.numpy()
    np.testing.assert_allclose(obs[:, -1, -1], (m - mean[-1]) / std[-1], rtol=1e-4, atol=1e-5)
