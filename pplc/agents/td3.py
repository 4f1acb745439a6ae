"""TD3 as in Alg. 1 and DDPG (eq. 20-22): one update of S independent learners in stacked tensors.

TD3 (Alg. 1): twin critics and the smaller of the two in the target; target
actions smoothed with clipped Gaussian noise; the actor and the targets updated
every ``delay`` (z = 5) critic updates; soft targets (τ); prioritised replay
(eq. 23) with the IS-weighted critic loss; the softmax target of SD3 (eq. 24,
Pan et al. 2020): M target actions sampled around μ'(s'), their
min(Q1', Q2') averaged with weights ∝ exp(β Q) divided by each sample's
sampling density. DDPG is the same learner with the five switches off:
uniform replay, one critic, y = r + γ(1 − d) Q'(s', μ'(s')), actor every step.

Actions live in [-1, 1] (the actor's tanh); the caller scales them to the env.
All randomness (exploration noise, replay draws, target noise) is handed in,
drawn from each seed's own generators (:mod:`pplc.agents.train`). Losses are
means over the batch of each seed, summed over seeds and critics, so each
seed's gradient is its own loss's.
"""

from __future__ import annotations

import torch

from pplc.agents.networks import (
    Stack,
    backward,
    critic_input,
    forward,
    forward_samples,
    init_mlp,
    soft_update,
)
from pplc.agents.optim import Adam
from pplc.agents.replay import LoggedReplay, PrioritizedReplay, ReplayBuffer


def softmax_operator(q: torch.Tensor, beta: float, log_density: torch.Tensor | None = None) -> torch.Tensor:
    """softmax_β over the last axis (eq. 24): Σ_k w_k q_k, w_k ∝ exp(β q_k) / density_k (SD3).

    ``log_density`` (same shape as ``q``, up to a constant) is the log sampling
    density of each sample; ``None`` weighs every sample alike. β → ∞ gives
    the max, β → 0 the (density-corrected) mean.
    """
    logits = beta * (q - q.amax(-1, keepdim=True))  # SD3 shifts by the max so exp cannot overflow
    if log_density is not None:
        logits = logits - log_density  # dividing each weight by its density
    return (torch.softmax(logits, -1) * q).sum(-1)


class Learner:
    """S independent TD3 / DDPG learners: stacked networks, targets, optimisers and replay buffers."""

    def __init__(self, cfg: dict, obs_dim: int, act_dim: int, init_gens: list[torch.Generator]):
        self.cfg, self.obs_dim = cfg, obs_dim
        self.n = n = len(init_gens)
        self.n_critics = 2 if cfg["twin"] else 1
        self.gamma, self.tau, self.delay = cfg["gamma"], cfg["tau"], cfg["delay"]
        self.sigma, self.clip = cfg["target_noise"], cfg["target_noise_clip"]
        self.softmax, self.smoothing = cfg["softmax"], cfg["smoothing"]
        self.beta = cfg["softmax_beta"]
        self.importance = self.sigma > 0  # SD3 divides each softmax weight by its action's density
        self.explore = cfg["explore_noise"]

        hidden = tuple(cfg["hidden"])
        actors, critics = [], []
        for g in init_gens:  # per seed: actor, then its critic(s), from the seed's own generator
            actors.append(init_mlp((obs_dim, *hidden, act_dim), g))
            critics.append([init_mlp((obs_dim + act_dim, *hidden, 1), g) for _ in range(self.n_critics)])
        self.actor = Stack.of(actors)
        # the fused twin: critic j of seed i is network j·S + i
        self.critic = Stack.of([c[j] for j in range(self.n_critics) for c in critics])
        self.actor_target, self.critic_target = self.actor.copy(), self.critic.copy()
        self._q1 = self.critic.head(n)  # the actor ascends Q1 (TD3) or the only critic (DDPG)
        # Adam on the flat stack is S separate Adams (elementwise, same step count: see optim.py)
        self.actor_opt = Adam(self.actor.flat, cfg["actor_lr"])
        self.critic_opt = Adam(self.critic.flat, cfg["critic_lr"])

        cap = cfg["buffer_size"]
        if cfg["per"]:
            self.buffer = PrioritizedReplay(n, cap, obs_dim, act_dim, cfg["per_alpha"], cfg["per_eps"])
        else:
            self.buffer = ReplayBuffer(n, cap, obs_dim, act_dim)
        self.logged, self.n_logged = None, 0  # the logged transitions of each batch (use_logged)
        self.updates = 0
        self.loss_sum, self.loss_n = torch.zeros(n), 0  # each seed's critic losses, for the curves

    def noise_shape(self, batch: int, act_dim: int) -> tuple[int, ...] | None:
        """Shape of one update's standard normal target noise per seed (``None``: none needed)."""
        if self.softmax:
            return (batch, self.cfg["softmax_samples"], act_dim)
        return (batch, act_dim) if self.smoothing else None

    def act(self, obs: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """Exploration: clip(μ(s) + σ_explore·ε, −1, 1) for every seed; obs ``(S, d)``, noise ``(S, a)``."""
        mu = forward(self.actor.params, obs.unsqueeze(1), tanh=True).squeeze(1)
        return (mu + self.explore * noise).clamp_(-1.0, 1.0)

    def target(self, next_obs, rew, done, noise):
        """y = r + γ(1 − d)·V(s') of every sampled transition ``(S, B)``."""
        a2 = forward(self.actor_target.params, next_obs, tanh=True)  # μ'(s')
        if self.softmax:  # eq. 24: softmax over M smoothed target actions (SD3)
            s, b, m, a = noise.shape
            eps = self.sigma * noise  # (S, B, M, a)
            a2 = (a2.unsqueeze(2) + eps.clamp(-self.clip, self.clip)).clamp_(-1.0, 1.0)
            q = forward_samples(self.critic_target.params, next_obs, a2)  # Q'_j(s', a'_m): (C·S, B, M)
            q = q.view(-1, s, b, m).amin(0)  # min(Q1', Q2') per sample
            # SD3's density is that of the unclipped noise; its constant factor cancels in the weights
            log_density = -eps.square().sum(-1) / (2 * self.sigma**2) if self.importance else None
            v = softmax_operator(q, self.beta, log_density)
        else:
            if self.smoothing:  # target policy smoothing: μ'(s') + clip(ε, −c, c)
                a2 = (a2 + (self.sigma * noise).clamp(-self.clip, self.clip)).clamp_(-1.0, 1.0)
            x = critic_input(next_obs, a2, self.n_critics)
            v = forward(self.critic_target.params, x).view(-1, *rew.shape).amin(0)  # min(Q1', Q2'), or Q'
        return rew + self.gamma * (1.0 - done) * v  # eq. 21: no bootstrap past a termination

    def use_logged(self, logged: LoggedReplay, share: float, batch: int) -> None:
        """Draw ``round(share · batch)`` of every batch from the logged transitions, the rest from replay."""
        if logged.obs_dim != self.obs_dim:
            raise ValueError(f"logged observations have {logged.obs_dim} elements, the env's {self.obs_dim}")
        self.logged, self.n_logged = logged, int(round(share * batch))
        if self.n_logged >= batch:
            raise ValueError(f"a real-data share of {share} leaves no model data in a batch of {batch}")

    def update(self, u: torch.Tensor, noise: torch.Tensor | None, is_beta: float) -> None:
        """One update of every seed (Alg. 1 lines 13-22) from replay draws ``u`` (S, B) and target noise.

        With logged transitions (:meth:`use_logged`) the last ``n_logged`` draws
        pick them, uniformly and with weight 1; the model's share is sampled as before.
        """
        s, b = u.shape
        m = b - self.n_logged
        idx, w = self.buffer.sample(u[:, :m], is_beta)  # uniform, or P(i) ∝ p_i with IS weights w (eq. 23)
        obs, act, rew, next_obs, done = self.buffer.gather(idx)
        if self.n_logged:  # MBPO's real data: the model's rows first, then the logs'
            real = self.logged.sample_gather(u[:, m:])
            obs, act, rew, next_obs, done = (
                torch.cat((x, y), 1) for x, y in zip((obs, act, rew, next_obs, done), real)
            )
            if w is not None:
                w = torch.cat((w, w.new_ones(s, self.n_logged)), 1)
        y = self.target(next_obs, rew, done, noise)  # eq. 21, 24

        # critics (eq. 21): minimise mean_b w·(Q(s, a) − y)², so ∂loss/∂Q = 2wδ/B
        inputs: list[torch.Tensor] = []
        q = forward(self.critic.params, critic_input(obs, act, self.n_critics), inputs=inputs)
        td = q.view(-1, s, b) - y  # δ of each critic (C, S, B)
        wtd = td if w is None else w * td
        backward(self.critic.params, inputs, wtd.mul(2.0 / b).view(-1, b, 1), grads=self.critic.grads)
        self.critic_opt.step(self.critic.grad)
        if w is not None:  # p_i = (|δ_i| + ε)^ζ from the larger twin error (as Fujimoto's PER code)
            self.buffer.update_priorities(idx, td[..., :m].abs().amax(0))
        self.loss_sum += (wtd * td).mean((0, 2))
        self.loss_n += 1
        self.updates += 1
        if self.updates % self.delay:  # TD3: actor and targets only every z-th update
            return

        # actor (eq. 22): ascend mean_b Q1(s, μ(s)), backpropagated through Q1's action input and the tanh
        a_inputs: list[torch.Tensor] = []
        q_inputs: list[torch.Tensor] = []
        mu = forward(self.actor.params, obs, tanh=True, inputs=a_inputs)
        forward(self._q1, torch.cat((obs, mu), -1), inputs=q_inputs)
        dq = torch.full((s, b, 1), -1.0 / b)  # ∂(−mean_b Q1)/∂Q1
        dmu = backward(self._q1, q_inputs, dq, need_input=True)[..., self.obs_dim :]
        backward(self.actor.params, a_inputs, dmu * (1.0 - mu.square()), grads=self.actor.grads)
        self.actor_opt.step(self.actor.grad)

        soft_update(self.actor_target, self.actor, self.tau)  # θ' ← τθ + (1 − τ)θ'
        soft_update(self.critic_target, self.critic, self.tau)

    def take_losses(self) -> list[float]:
        """Each seed's mean critic loss since the last call (NaN without updates)."""
        out = (self.loss_sum / self.loss_n).tolist() if self.loss_n else [float("nan")] * self.n
        self.loss_sum.zero_()
        self.loss_n = 0
        return out

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.flat.clone(),
            "critic": self.critic.flat.clone(),
            "actor_target": self.actor_target.flat.clone(),
            "critic_target": self.critic_target.flat.clone(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "buffer": self.buffer.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, d: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target"):
            getattr(self, name).flat.copy_(d[name])
        self.actor_opt.load_state_dict(d["actor_opt"])
        self.critic_opt.load_state_dict(d["critic_opt"])
        self.buffer.load_state_dict(d["buffer"])
        self.updates = int(d["updates"])
