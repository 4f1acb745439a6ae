"""Tests of pplc.agents (source §4.4, Alg. 1, eq. 20-24, Table 4): real training on tiny toy worlds."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from pplc.agents.networks import (
    Stack,
    backward,
    critic_input,
    forward,
    forward_samples,
    init_mlp,
    policy_forward,
    policy_network,
)
from pplc.agents.optim import Adam
from pplc.agents.params import AgentParams, algorithm_defaults, resolve
from pplc.agents.replay import LoggedReplay, PrioritizedReplay, ReplayBuffer
from pplc.agents.td3 import Learner, softmax_operator
from pplc.agents.train import train
from pplc.io import UserInputError

X = torch.tensor([[-0.6], [-0.3], [0.0], [0.3], [0.6]])


# --------------------------------------------------------------------------- #
# toy worlds
# --------------------------------------------------------------------------- #
class Track(gym.Env):
    """Noisy 1-D tracking: obs = error e, e' = e − a/2 + noise, reward −e'²; the best action is a = 2e.

    The action box is [-2, 2], so the best normalised action (what the actor
    outputs) is e itself. A new target now and then keeps the errors spread.
    """

    def __init__(self, horizon=50, noise=0.05, scale=1.0):
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = spaces.Box(-2.0, 2.0, (1,), np.float32)
        self.horizon, self.noise, self.scale = horizon, noise, scale

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.err, self.t = float(self.np_random.uniform(-1, 1)), 0
        return np.array([self.err], np.float32), {}

    def step(self, action):
        self.err = float(np.clip(self.err - 0.5 * action[0] + self.noise * self.np_random.normal(), -2, 2))
        self.t += 1
        if self.t % 10 == 0:
            self.err = float(self.np_random.uniform(-1, 1))
        reward = -self.scale * self.err**2
        info = {
            "tendency": reward,
            "violations": np.array([abs(self.err) > 0.5, False]),
            "concentration": 1.0,
        }
        return np.array([self.err], np.float32), reward, False, self.t >= self.horizon, info


class Counter(gym.Env):
    """obs = [steps since reset]; truncates after ``horizon`` steps, or terminates at ``stop``."""

    def __init__(self, horizon=3, stop=None):
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.horizon, self.stop = horizon, stop

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action):
        self.t += 1
        term = self.stop is not None and self.t == self.stop
        return np.array([self.t], np.float32), 1.0, term, self.t >= self.horizon, {"tendency": 2.0}


def vec(*envs, mode=AutoresetMode.SAME_STEP):
    return SyncVectorEnv([lambda e=e: e for e in envs], autoreset_mode=mode)


SMALL = {"episode_steps": 50, "warmup_steps": 100, "gamma": 0.9, "tau": 0.01, "hidden": (16, 16)}


def quiet(_):
    pass


# --------------------------------------------------------------------------- #
# parameters
# --------------------------------------------------------------------------- #
def test_defaults_are_table4_and_algorithms_differ_by_the_switches():
    p = AgentParams()
    assert (p.episodes, p.episode_steps, p.batch_size) == (1000, 500, 32)
    assert (p.actor_lr, p.critic_lr, p.gamma, p.tau, p.hidden) == (0.001, 0.002, 0.99, 0.001, (64, 64))
    assert algorithm_defaults("td3") == {
        "per": True,
        "softmax": True,
        "twin": True,
        "delay": 5,
        "smoothing": True,
    }
    assert algorithm_defaults("ddpg") == {
        "per": False,
        "softmax": False,
        "twin": False,
        "delay": 1,
        "smoothing": False,
    }
    assert resolve("td3", {"per": False})["per"] is False and resolve("td3")["delay"] == 5
    with pytest.raises(UserInputError, match="unknown algorithm"):
        algorithm_defaults("sac")
    with pytest.raises(UserInputError, match="bogus"):
        resolve("td3", {"bogus": 1})
    code = "import sys, pplc.agents, pplc.agents.params; assert 'torch' not in sys.modules"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# --------------------------------------------------------------------------- #
# replay and the sum tree (eq. 23)
# --------------------------------------------------------------------------- #
def per_buffer(priorities: torch.Tensor, alpha=1.0) -> PrioritizedReplay:
    """A PER buffer of S seeds whose transition i has obs i and priority ``priorities[s, i]``."""
    s, n = priorities.shape
    buf = PrioritizedReplay(s, n, 1, 1, alpha=alpha, eps=1e-12)
    for i in range(n):
        buf.add(*(torch.full((s, 1), float(i)),) * 2, torch.zeros(s), torch.zeros(s, 1), torch.zeros(s))
    buf.update_priorities(torch.arange(n).repeat(s, 1), priorities)
    return buf


def test_sum_tree_samples_in_proportion_to_priority():
    g = torch.Generator().manual_seed(0)
    prio = torch.rand(2, 100, generator=g, dtype=torch.float64) ** 3 + 0.01  # 100 leaves: two levels of 64
    prio[1, 40:] = 0.0 + 1e-12  # seed 1 differs: its own tree
    buf = per_buffer(prio)
    counts = torch.zeros(2, 100)
    draws = 0
    for _ in range(400):
        idx, _ = buf.sample(torch.rand(2, 128, generator=g, dtype=torch.float64), beta=0.4)
        counts.scatter_add_(1, idx, torch.ones_like(idx, dtype=torch.float))
        draws += 128
    expected = prio / prio.sum(1, keepdim=True) * draws
    chi2 = ((counts[0] - expected[0]) ** 2 / expected[0]).sum()
    assert chi2 < 150  # 99 degrees of freedom: the 0.1 % quantile is ~148
    assert counts[1, 40:].sum() == 0 and torch.allclose(counts[1, :40].sum(), torch.tensor(float(draws)))
    root = buf.tree.total()
    assert torch.allclose(root, prio.sum(1), rtol=1e-9)  # recomputed, not incremented: no drift


def test_is_weights_by_hand_and_new_transitions_at_max_priority():
    prio = torch.tensor([[1.0, 2.0, 3.0, 4.0]], dtype=torch.float64)
    buf = per_buffer(prio, alpha=0.5)
    p = prio**0.5  # p_i = (|δ| + ε)^ζ, ε negligible
    assert torch.allclose(buf.tree.leaves[0, :4], p)
    u = torch.tensor([[0.5, 0.5]], dtype=torch.float64)  # stratified: the middle of each half of the mass
    idx, w = buf.sample(u, beta=0.4)
    cum = torch.cumsum(p[0], 0)
    mass = torch.tensor([0.25, 0.75], dtype=torch.float64) * cum[-1]
    assert idx[0].tolist() == torch.searchsorted(cum, mass, right=True).tolist()
    P_i = p[0, idx[0]] / p.sum()
    w_hand = (4 * P_i) ** -0.4
    assert torch.allclose(w[0].double(), w_hand / w_hand.max(), rtol=1e-6)
    # the next transition overwrites the oldest (slot 0) at the highest priority seen
    buf.add(*(torch.full((1, 1), 9.0),) * 2, torch.zeros(1), torch.zeros(1, 1), torch.zeros(1))
    assert buf.data[0, 0, 0] == 9.0 and buf.size == 4 and buf.ptr == 1
    assert torch.allclose(buf.tree.leaves[0, 0], p.max())


def test_sum_tree_descends_three_levels_to_the_right_leaf():
    from pplc.agents.replay import SumTree

    tree = SumTree(2, 50, fanout=4)  # 4**3 = 64 leaves: three levels below the roots
    assert tree.depth == 3
    g = torch.Generator().manual_seed(3)
    p = torch.rand(2, 50, generator=g, dtype=torch.float64) * (torch.rand(2, 50, generator=g) < 0.7)
    tree.leaves[:, :50] = p
    tree.refresh(torch.arange(50).repeat(2, 1))
    mass = torch.rand(2, 500, generator=g, dtype=torch.float64) * p.sum(1, keepdim=True)
    expected = torch.stack([torch.searchsorted(p[i].cumsum(0), mass[i], right=True) for i in range(2)])
    assert torch.equal(tree.find(mass), expected)


def test_fifo_buffer_overwrites_the_oldest():
    buf = ReplayBuffer(2, 3, 1, 1)
    for i in range(5):
        obs = torch.tensor([[i], [10.0 + i]])
        buf.add(obs, obs, torch.tensor([i, i + 0.5]), obs + 1, torch.zeros(2))
    assert buf.size == 3 and buf.ptr == 2
    assert buf.data[0, :, 0].tolist() == [3.0, 4.0, 2.0] and buf.data[1, :, 0].tolist() == [13.0, 14.0, 12.0]
    obs, act, rew, next_obs, done = buf.gather(torch.tensor([[0, 2], [1, 1]]))
    assert rew.tolist() == [[3.0, 2.0], [4.5, 4.5]] and next_obs[0, :, 0].tolist() == [4.0, 3.0]


# --------------------------------------------------------------------------- #
# networks, backward, Adam
# --------------------------------------------------------------------------- #
def test_hand_backward_matches_autograd_and_adam_matches_torch():
    g = torch.Generator().manual_seed(1)
    stack = Stack.of([init_mlp((3, 8, 8, 2), g) for _ in range(4)])
    x = torch.randn(4, 5, 3, generator=g)
    dout = torch.randn(4, 5, 2, generator=g)
    inputs = []
    forward(stack.params, x, inputs=inputs)
    dx = backward(stack.params, inputs, dout, grads=stack.grads, need_input=True)
    leaves = [p.clone().requires_grad_() for p in stack.params]
    xs = x.clone().requires_grad_()
    (forward(leaves, xs) * dout).sum().backward()
    for got, p in zip(stack.grads, leaves):
        torch.testing.assert_close(got, p.grad)
    torch.testing.assert_close(dx, xs.grad)

    flat = stack.flat.clone()
    ref = flat.clone().requires_grad_()
    mine, theirs = Adam(flat, 0.01), torch.optim.Adam([ref], lr=0.01, foreach=False)
    for _ in range(5):
        grad = torch.randn(flat.shape, generator=g) * (torch.rand(flat.shape, generator=g) < 0.5)
        mine.step(grad)
        ref.grad = grad.clone()
        theirs.step()
    torch.testing.assert_close(flat, ref.detach(), rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("hidden", [(8,), (16, 8)])
def test_forward_samples_is_forward_on_the_repeated_states(hidden):
    """M target actions per state: the split first layer and feature-major layers change only rounding."""
    s, b, m, d, a, twins = 3, 5, 4, 6, 2, 2
    gens = [torch.Generator().manual_seed(i) for i in range(s * twins)]
    critic = Stack.of([init_mlp((d + a, *hidden, 1), g) for g in gens])
    obs, act = torch.randn(s, b, d), torch.rand(s, b, m, a) * 2 - 1
    got = forward_samples(critic.params, obs, act)
    obs_m = obs.unsqueeze(2).expand(-1, -1, m, -1).reshape(s, b * m, d)
    want = forward(critic.params, critic_input(obs_m, act.reshape(s, b * m, a), twins)).view(-1, b, m)
    assert got.shape == (s * twins, b, m)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)
    # a sample's value is its own action's: permuting the samples permutes the values
    perm = torch.tensor([2, 0, 3, 1])
    torch.testing.assert_close(forward_samples(critic.params, obs, act[:, :, perm]), got[:, :, perm])


def fill_two_seeds(lrn: Learner, g: torch.Generator, n: int = 20) -> None:
    """``n`` random transitions into both seeds' buffers, with random priorities."""
    for _ in range(n):
        o = torch.randn(2, 2, generator=g)
        lrn.buffer.add(
            o, torch.rand(2, 1, generator=g), torch.randn(2, generator=g), o.flip(1), torch.zeros(2)
        )
    lrn.buffer.update_priorities(torch.arange(n).repeat(2, 1), torch.rand(2, n, generator=g))


def test_one_update_follows_the_losses_by_autograd():
    """The hand-made gradients of an update are those of eq. 21 (IS-weighted, twin) and eq. 22."""
    cfg = resolve("td3", {"hidden": (8, 8), "delay": 1, "batch_size": 6})
    lrn = Learner(cfg, 2, 1, [torch.Generator().manual_seed(s) for s in (0, 1)])
    g = torch.Generator().manual_seed(2)
    fill_two_seeds(lrn, g)
    u = torch.rand(2, 6, generator=g, dtype=torch.float64)
    noise = torch.randn(2, 6, 10, 1, generator=g)
    idx, w = lrn.buffer.sample(u, 0.5)
    obs, act, rew, next_obs, done = (x.clone() for x in lrn.buffer.gather(idx))
    y = lrn.target(next_obs, rew, done, noise)
    assert not torch.all(w == 1)
    critic = [p.clone().requires_grad_() for p in lrn.critic.params]
    actor = [p.clone().requires_grad_() for p in lrn.actor.params]

    lrn.update(u, noise, 0.5)
    q = forward(critic, torch.cat((obs, act), -1).repeat(2, 1, 1)).view(2, 2, 6)
    (w * (q - y) ** 2).mean(-1).sum().backward()  # eq. 21 with the IS weights, both critics
    for got, p in zip(lrn.critic.grads, critic):
        torch.testing.assert_close(got, p.grad)
    q1 = [p[:2] for p in lrn.critic.params]  # the actor ascends the critic after its step
    (
        -forward(q1, torch.cat((obs, forward(actor, obs, tanh=True)), -1)).mean((1, 2)).sum()
    ).backward()  # eq. 22
    for got, p in zip(lrn.actor.grads, actor):
        torch.testing.assert_close(got, p.grad)
    td = (q - y).detach().abs().amax(0)
    torch.testing.assert_close(lrn.buffer.tree.leaves.gather(1, idx), (td.double() + cfg["per_eps"]) ** 0.6)


def test_a_real_data_share_draws_that_many_logged_rows_of_every_batch():
    """real_share 0.25 of a batch of 8: 6 rows from replay (PER), 2 logged ones with weight 1 (MBPO)."""
    cfg = resolve("td3", {"hidden": (8, 8), "delay": 1, "batch_size": 8, "real_share": 0.25})
    lrn = Learner(cfg, 2, 1, [torch.Generator().manual_seed(s) for s in (0, 1)])
    g = torch.Generator().manual_seed(3)
    fill_two_seeds(lrn, g)
    n = 50
    logged = LoggedReplay(
        torch.randn(n, 2, generator=g) + 10.0,  # far from the model's rows: they cannot be confused
        torch.rand(n, 1, generator=g),
        torch.randn(n, generator=g),
        torch.randn(n, 2, generator=g),
        torch.zeros(n),
    )
    lrn.use_logged(logged, cfg["real_share"], cfg["batch_size"])
    assert lrn.n_logged == 2 and len(logged) == n
    u = torch.rand(2, 8, generator=g, dtype=torch.float64)
    noise = torch.randn(2, 8, 10, 1, generator=g)
    idx, w = lrn.buffer.sample(u[:, :6], 0.5)
    model = lrn.buffer.gather(idx)
    real = logged.sample_gather(u[:, 6:])
    assert real[0].shape == (2, 2, 2) and (real[0] > 5).all() and (model[0] < 5).all()
    obs, act, rew, next_obs, done = (torch.cat((a, b), 1).clone() for a, b in zip(model, real))
    y = lrn.target(next_obs, rew, done, noise)
    weight = torch.cat((w, torch.ones(2, 2)), 1)
    critic = [p.clone().requires_grad_() for p in lrn.critic.params]

    lrn.update(u, noise, 0.5)
    q = forward(critic, torch.cat((obs, act), -1).repeat(2, 1, 1)).view(2, 2, 8)
    (weight * (q - y) ** 2).mean(-1).sum().backward()  # eq. 21 over the whole batch, logged rows weight 1
    for got, p in zip(lrn.critic.grads, critic):
        torch.testing.assert_close(got, p.grad)
    td = (q - y).detach().abs().amax(0)[:, :6]  # only the replayed rows get new priorities
    torch.testing.assert_close(lrn.buffer.tree.leaves.gather(1, idx), (td.double() + cfg["per_eps"]) ** 0.6)
    with pytest.raises(ValueError, match="no model data"):
        lrn.use_logged(logged, 1.0, 8)
    with pytest.raises(ValueError, match="logged transitions"):
        train(vec(Track()), {**SMALL, "real_share": 0.5}, "td3", [0], log=quiet)
    with pytest.raises(UserInputError, match="decision_s 1"):
        AgentParams(real_share=0.5, decision_s=5)


def test_a_seed_initialises_alike_whatever_else_is_stacked_and_policy_loads_alone():
    cfg = resolve("td3", {"hidden": (16, 16)})

    def gens(*seeds):
        return [torch.Generator().manual_seed(s) for s in seeds]

    one, three = Learner(cfg, 2, 1, gens(7)), Learner(cfg, 2, 1, gens(3, 7, 5))
    for p1, p3 in zip(one.actor.params, three.actor.params):
        assert torch.equal(p1[0], p3[1])
    for p1, p3 in zip(one.critic.params, three.critic.params):
        assert torch.equal(p1[0], p3[1]) and torch.equal(p1[1], p3[4])  # Q1 and Q2 of the seed
    from pplc.agents.networks import unstack_actor

    sd = unstack_actor(three.actor.params, 1)
    obs = torch.randn(6, 2)
    expected = forward(three.actor.params, obs.expand(3, -1, -1), tanh=True)[1]
    torch.testing.assert_close(policy_forward(sd, obs), expected)
    with torch.no_grad():
        torch.testing.assert_close(policy_network(sd)(obs), expected)


# --------------------------------------------------------------------------- #
# targets (eq. 21, 24)
# --------------------------------------------------------------------------- #
def plain_q(learner: Learner, j: int, obs, act):
    """Target critic j of seed 0 evaluated with plain torch."""
    w1, b1, w2, b2, w3, b3 = (p[j * learner.n] for p in learner.critic_target.params)
    h = torch.relu(torch.cat((obs, act), -1) @ w1 + b1)
    return (torch.relu(h @ w2 + b2) @ w3 + b3).squeeze(-1)


def two_transitions():
    next_obs = torch.tensor([[[0.3, -0.2], [1.0, 0.5]]])  # (S=1, B=2, d=2)
    return next_obs, torch.tensor([[1.0, -2.0]]), torch.tensor([[0.0, 1.0]])  # rewards, done


def test_td3_target_by_hand():
    cfg = resolve("td3", {"hidden": (8, 8), "softmax": False, "gamma": 0.9})
    lrn = Learner(cfg, 2, 1, [torch.Generator().manual_seed(0)])
    next_obs, rew, done = two_transitions()
    noise = torch.tensor([[[4.0], [-0.5]]])  # σ = 0.2: 0.8 clipped to c = 0.5, and −0.1
    mu = forward(lrn.actor_target.params, next_obs, tanh=True)
    a2 = (mu + torch.tensor([[[0.5], [-0.1]]])).clamp(-1, 1)
    v = torch.minimum(plain_q(lrn, 0, next_obs[0], a2[0]), plain_q(lrn, 1, next_obs[0], a2[0]))
    y_hand = rew + 0.9 * (1 - done) * v
    torch.testing.assert_close(lrn.target(next_obs, rew, done, noise), y_hand)
    assert lrn.target(next_obs, rew, done, noise)[0, 1] == -2.0  # terminated: no bootstrap

    ddpg = Learner(
        resolve("ddpg", {"hidden": (8, 8), "gamma": 0.9}), 2, 1, [torch.Generator().manual_seed(0)]
    )
    mu = forward(ddpg.actor_target.params, next_obs, tanh=True)
    y_hand = rew + 0.9 * (1 - done) * plain_q(ddpg, 0, next_obs[0], mu[0])
    torch.testing.assert_close(ddpg.target(next_obs, rew, done, None), y_hand)


def test_softmax_operator_limits_and_sd3_target_by_hand():
    q = torch.tensor([[1.0, 3.0, 2.0], [-1.0, -1.5, 0.5]])
    torch.testing.assert_close(softmax_operator(q, 1e4), q.amax(-1))
    torch.testing.assert_close(softmax_operator(q, 1e-9), q.mean(-1))
    torch.testing.assert_close(softmax_operator(q, 0.7, torch.full_like(q, -3.0)), softmax_operator(q, 0.7))
    w = torch.exp(0.7 * q)
    torch.testing.assert_close(softmax_operator(q, 0.7), (w * q).sum(-1) / w.sum(-1))

    cfg = resolve("td3", {"hidden": (8, 8), "softmax_samples": 3, "softmax_beta": 2.0, "gamma": 0.9})
    lrn = Learner(cfg, 2, 1, [torch.Generator().manual_seed(1)])
    next_obs, rew, done = two_transitions()
    noise = torch.tensor([[[[0.3], [-1.0], [3.0]], [[0.0], [1.2], [-0.4]]]])  # (S, B, M, a)
    y = lrn.target(next_obs, rew, done, noise)
    mu = forward(lrn.actor_target.params, next_obs, tanh=True)
    for b in range(2):
        vals, weights = [], []
        for m in range(3):
            eps = 0.2 * float(noise[0, b, m, 0])
            a2 = torch.tensor([[min(1.0, max(-1.0, float(mu[0, b, 0]) + min(0.5, max(-0.5, eps))))]])
            qm = min(float(plain_q(lrn, j, next_obs[0, b : b + 1], a2)) for j in (0, 1))
            pdf = np.exp(-(eps**2) / (2 * 0.2**2)) / (0.2 * np.sqrt(2 * np.pi))  # SD3: unclipped noise
            vals.append(qm)
            weights.append(np.exp(2.0 * qm) / pdf)
        v = np.dot(weights, vals) / np.sum(weights)
        expected = float(rew[0, b]) + 0.9 * (1 - float(done[0, b])) * v
        assert float(y[0, b]) == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_ddpg_has_no_twin_no_delay_no_smoothing():
    ddpg = Learner(resolve("ddpg", {"hidden": (8, 8)}), 2, 1, [torch.Generator().manual_seed(0)])
    td3 = Learner(resolve("td3", {"hidden": (8, 8)}), 2, 1, [torch.Generator().manual_seed(0)])
    assert ddpg.n_critics == 1 and td3.n_critics == 2
    assert type(ddpg.buffer) is ReplayBuffer and isinstance(td3.buffer, PrioritizedReplay)
    assert ddpg.noise_shape(32, 1) is None and td3.noise_shape(32, 1) == (32, 10, 1)
    g = torch.Generator().manual_seed(0)
    for lrn in (ddpg, td3):
        for _ in range(40):
            o = torch.randn(1, 2, generator=g)
            lrn.buffer.add(
                o, torch.rand(1, 1, generator=g) * 2 - 1, torch.randn(1, generator=g), o, torch.zeros(1)
            )
    for update in range(1, 6):
        before = {"ddpg": ddpg.actor.flat.clone(), "td3": td3.actor.flat.clone()}
        for lrn in (ddpg, td3):
            shape = lrn.noise_shape(32, 1)
            noise = None if shape is None else torch.randn(1, *shape, generator=g)
            lrn.update(torch.rand(1, 32, generator=g, dtype=torch.float64), noise, 0.4)
        assert not torch.equal(ddpg.actor.flat, before["ddpg"])  # every update
        assert torch.equal(td3.actor.flat, before["td3"]) == (update < 5)  # every 5th


# --------------------------------------------------------------------------- #
# the loop: env semantics, learning, independence, checkpoints
# --------------------------------------------------------------------------- #
def test_final_obs_bootstraps_truncation_and_terminated_is_the_done_flag():
    envs = vec(Counter(horizon=3), Counter(horizon=10, stop=4))
    params = {"episodes": 1, "episode_steps": 6, "warmup_steps": 100, "hidden": (4,)}
    res = train(envs, params, "ddpg", [0, 1], log=quiet, info_sums=("tendency", "absent"), info_means=())
    # warm-up only: nothing learned, but the stored transitions are what the learner would see
    row = res.curves.set_index("seed").loc[1]
    assert res.curves["return"].tolist() == [6.0, 6.0] and row["terminations"] == 1
    assert res.curves["tendency"].tolist() == [12.0, 12.0] and "absent" not in res.curves
    with pytest.raises(ValueError, match="SAME_STEP"):
        train(vec(Counter(), Counter(), mode=AutoresetMode.NEXT_STEP), params, "ddpg", [0, 1], log=quiet)
    with pytest.raises(ValueError, match="one world per seed"):
        train(envs, params, "ddpg", [0], log=quiet)


def test_stored_transitions_follow_same_step_autoreset(monkeypatch):
    stored = []
    original = ReplayBuffer.add

    def spy(self, obs, act, rew, next_obs, done):
        stored.append((obs[:, 0].tolist(), next_obs[:, 0].tolist(), done.tolist()))
        return original(self, obs, act, rew, next_obs, done)

    monkeypatch.setattr(ReplayBuffer, "add", spy)
    envs = vec(Counter(horizon=3), Counter(horizon=10, stop=4))
    train(
        envs,
        {"episodes": 1, "episode_steps": 6, "warmup_steps": 100, "hidden": (4,)},
        "ddpg",
        [0, 1],
        log=quiet,
    )
    obs, next_obs, done = zip(*stored)
    assert [o[0] for o in obs] == [0, 1, 2, 0, 1, 2] and [n[0] for n in next_obs] == [1, 2, 3, 1, 2, 3]
    assert [o[1] for o in obs] == [0, 1, 2, 3, 0, 1] and [n[1] for n in next_obs] == [1, 2, 3, 4, 1, 2]
    assert [d[0] for d in done] == [0] * 6  # truncations bootstrap
    assert [d[1] for d in done] == [0, 0, 0, 1, 0, 0]  # the termination does not


def test_a_decision_interval_holds_each_action_and_stores_one_transition_per_decision(monkeypatch):
    stored, actions = [], []
    original = ReplayBuffer.add

    def spy(self, obs, act, rew, next_obs, done):
        stored.append((obs[:, 0].tolist(), rew.tolist(), next_obs[:, 0].tolist()))
        return original(self, obs, act, rew, next_obs, done)

    class Logged(Counter):
        def step(self, action):
            actions.append(float(action[0]))
            obs, _, term, trunc, info = super().step(action)
            return obs, float(self.t), term, trunc, info  # reward: the second of the episode

    monkeypatch.setattr(ReplayBuffer, "add", spy)
    params = {"episodes": 2, "episode_steps": 6, "decision_s": 3, "warmup_steps": 100, "hidden": (4,)}
    res = train(vec(Logged(horizon=6)), params, "ddpg", [0], log=quiet)
    obs, rew, next_obs = zip(*stored)
    assert [o[0] for o in obs] == [0, 3, 0, 3] and [n[0] for n in next_obs] == [3, 6, 3, 6]
    assert [r[0] for r in rew] == [2.0, 5.0, 2.0, 5.0]  # the mean of seconds 1-3, then 4-6
    assert actions[0:3] == [actions[0]] * 3 and actions[3:6] == [actions[3]] * 3
    assert actions[0] != actions[3]  # a new (random warm-up) action per decision
    assert res.curves["return"].tolist() == [21.0, 21.0]  # the curve sums the seconds
    assert res.counters["env_steps"] == 12 and res.config["decision_s"] == 3
    with pytest.raises(UserInputError, match="multiple of agents.decision_s"):
        train(vec(Logged()), {**params, "episode_steps": 7}, "ddpg", [0], log=quiet)
    with pytest.raises(RuntimeError, match="inside a decision interval"):
        train(vec(Counter(horizon=6, stop=2)), params, "ddpg", [0], log=quiet)


def test_held_asks_every_d_steps_and_repeats_in_between():
    from pplc.envs.policy import decision_interval, held

    calls = []
    act = held(lambda k, obs: calls.append(k) or k, 4)
    assert [act(k, None) for k in range(9)] == [0, 0, 0, 0, 4, 4, 4, 4, 8] and calls == [0, 4, 8]
    plain = lambda k, obs: k  # noqa: E731
    assert held(plain, 1) is plain
    assert decision_interval({}) == 1 and decision_interval({"decision_s": 5}) == 5


@pytest.mark.parametrize("algo", ["td3", "ddpg"])
def test_it_learns_the_tracking_policy(algo):
    params = {**SMALL, "episodes": 40, "warmup_steps": 300, "hidden": (64, 64)}
    lines = []
    res = train(vec(*(Track() for _ in range(3))), params, algo, [1, 2, 3], log=lines.append, log_every=20)
    for sd in res.actors:
        assert (policy_forward(sd, X) - X).abs().max() < 0.2  # the best normalised action is the error
    assert len(lines) == 2 and "episode 40/40" in lines[-1] and "seed-steps/s" in lines[-1]
    assert "violation steps" in lines[-1]
    assert res.counters["env_steps"] == 2000 and res.counters["updates"] == 1700
    curve = res.curves
    assert len(curve) == 120 and set(curve["seed"]) == {1, 2, 3}
    assert {"violations_0", "violations_1", "concentration", "tendency", "critic_loss"} <= set(curve)
    assert (curve["concentration"] == 1.0).all() and (curve["violations_1"] == 0).all()
    assert np.allclose(curve["tendency"], curve["return"])
    first, last = curve[curve.episode <= 5]["return"].mean(), curve[curve.episode > 35]["return"].mean()
    assert last > first


def test_one_seeds_data_leaves_another_seeds_result_bit_identical():
    params = {**SMALL, "episodes": 4}
    base = train(vec(Track(), Track()), params, "td3", [5, 6], log=quiet)
    other = train(vec(Track(), Track(scale=10.0)), params, "td3", [5, 6], log=quiet)
    for key in base.actors[0]:
        assert torch.equal(base.actors[0][key], other.actors[0][key])
    assert not torch.equal(base.actors[1]["0.weight"], other.actors[1]["0.weight"])
    keep = base.curves.seed == 5
    assert base.curves[keep].equals(other.curves[other.curves.seed == 5])


def test_checkpoint_resume_is_bit_identical(tmp_path):
    params = {**SMALL, "episodes": 6, "episode_steps": 30, "warmup_steps": 40, "buffer_size": 100}
    envs = vec(Track(), Track())
    whole = train(envs, params, "td3", [1, 2], log=quiet)

    class Killed(Exception):
        pass

    def kill_after_4(line):
        if "episode 4/" in line:
            raise Killed

    ckpt = tmp_path / "agent.ckpt"
    with pytest.raises(Killed):
        train(envs, params, "td3", [1, 2], log=kill_after_4, checkpoint=ckpt, checkpoint_every=2, log_every=1)
    saved = torch.load(ckpt, weights_only=True)
    assert saved["episode"] == 4 and {"learner", "streams", "curves", "key"} <= set(saved)
    assert {"actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt", "buffer"} <= set(
        saved["learner"]
    )
    assert {"data", "tree", "max_priority"} <= set(saved["learner"]["buffer"])
    lines = []
    resumed = train(envs, params, "td3", [1, 2], log=lines.append, checkpoint=ckpt, checkpoint_every=2)
    assert "resuming" in lines[0] and "after episode 4" in lines[0]
    for a, b in zip(whole.actors, resumed.actors):
        for key in a:
            assert torch.equal(a[key], b[key])
    assert whole.curves.equals(resumed.curves)
    assert whole.counters["updates"] == resumed.counters["updates"]
    lines.clear()
    train(envs, {**params, "tau": 0.02}, "td3", [1, 2], log=lines.append, checkpoint=ckpt)
    assert "ignoring" in lines[0]
