"""Replay buffers of S learners, stacked on a leading seed axis: uniform (DDPG) and prioritised (eq. 23).

Every seed has its own FIFO buffer (the oldest transition is overwritten when
full, Alg. 1 line 12) and, with PER, its own sum tree and its own highest
priority: nothing is normalised across seeds. The seeds step in lock-step, so
they share the write position and the fill level. Randomness comes in as
uniform numbers drawn by the caller from each seed's generator, so sampling is
a pure function of the buffer and those numbers.

Prioritised replay (Schaul et al. 2016, proportional variant): priorities
``p_i = (|δ_i| + ε)^ζ``, a new transition enters at the highest priority seen,
``P(i) = p_i / Σ_k p_k`` is sampled stratified (one draw in each of B equal
slices of the total mass) and the update is weighted by
``w_i = (N·P(i))^(−β) / max_j w_j`` (max over the batch), β annealed from β0
to 1 by the caller.
"""

from __future__ import annotations

import torch


class ReplayBuffer:
    """S FIFO buffers of ``(s, a, r, s', d)`` rows, one tensor ``(S, capacity, 2·obs + act + 2)``."""

    def __init__(self, n_seeds: int, capacity: int, obs_dim: int, act_dim: int):
        self.n, self.capacity, self.obs_dim, self.act_dim = n_seeds, capacity, obs_dim, act_dim
        self.width = 2 * obs_dim + act_dim + 2
        self.data = torch.zeros(n_seeds, capacity, self.width)
        self.ptr = self.size = 0
        self._row0 = (torch.arange(n_seeds) * capacity).unsqueeze(1)  # seed i's rows start at i·capacity

    def add(self, obs, act, rew, next_obs, done) -> int:
        """Store one transition of every seed (``obs`` ``(S, d)``, ``rew`` ``(S,)``...); returns its slot."""
        slot = self.ptr
        self.data[:, slot] = torch.cat((obs, act, rew.unsqueeze(-1), next_obs, done.unsqueeze(-1)), -1)
        self.ptr = (slot + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return slot

    def gather(self, idx: torch.Tensor):
        """The rows ``idx`` ``(S, B)`` of each seed: ``obs, act, rew, next_obs, done``, each ``(S, B, ·)``."""
        rows = self.data.view(-1, self.width).index_select(0, (idx + self._row0).view(-1))
        rows = rows.view(self.n, -1, self.width)
        o, a = self.obs_dim, self.act_dim
        return rows[..., :o], rows[..., o : o + a], rows[..., o + a], rows[..., o + a + 1 : -1], rows[..., -1]

    def sample(self, u: torch.Tensor, beta: float = 1.0):
        """Uniform indices (with replacement) from uniform numbers ``u`` ``(S, B)``; IS weights ``None``."""
        return (u * self.size).long().clamp_(max=self.size - 1), None

    def state_dict(self) -> dict:
        data = self.data if self.size == self.capacity else self.data[:, : self.size].clone()
        return {"data": data, "ptr": self.ptr, "size": self.size}

    def load_state_dict(self, d: dict) -> None:
        self.ptr, self.size = int(d["ptr"]), int(d["size"])
        self.data[:, : self.size] = d["data"]


class LoggedReplay:
    """The logged transitions ``(s, a, r, s', d)``: one read-only table the S seeds sample uniformly.

    The real data of model-based offline RL (MBPO, MOPO, MOBILE): a share of
    every batch comes from the logs themselves, where the learned world's
    errors cannot reach. ``sample_gather(u)`` takes uniform numbers ``u``
    ``(S, B)`` from each seed's generator and returns ``obs, act, rew,
    next_obs, done``, each ``(S, B, ·)`` as :meth:`ReplayBuffer.gather`.
    """

    def __init__(self, obs, act, rew, next_obs, done):
        cols = [torch.as_tensor(x, dtype=torch.float32) for x in (obs, act, rew, next_obs, done)]
        obs, act, rew, next_obs, done = cols
        if not (len(obs) == len(act) == len(rew) == len(next_obs) == len(done)) or len(obs) == 0:
            raise ValueError("the logged transitions need equally many observations, actions, rewards, ...")
        self.obs_dim, self.act_dim = obs.shape[1], act.reshape(len(act), -1).shape[1]
        self.data = torch.cat(
            (obs, act.reshape(len(act), -1), rew.reshape(-1, 1), next_obs, done.reshape(-1, 1)), 1
        )

    def __len__(self) -> int:
        return len(self.data)

    def sample_gather(self, u: torch.Tensor):
        idx = (u * len(self.data)).long().clamp_(max=len(self.data) - 1)
        rows = self.data.index_select(0, idx.reshape(-1)).view(*idx.shape, -1)
        o, a = self.obs_dim, self.act_dim
        return rows[..., :o], rows[..., o : o + a], rows[..., o + a], rows[..., o + a + 1 : -1], rows[..., -1]


class SumTree:
    """S sum trees over ``capacity`` leaves, array-based, fan-out ``F`` (not 2: fewer, wider levels).

    ``levels[0]`` holds the S roots, ``levels[l]`` the ``F**l`` node sums of
    level ``l`` of each seed, the last level the leaves (the priorities). A
    parent is always recomputed as the sum of its ``F`` children (never
    incremented), so the sums do not drift. Descending from the root, a node's
    ``F`` children are read at once and their cumulative sum picks the child,
    for the whole batch of every seed in one go: with F = 64, 100,000 leaves
    take 3 levels, not 17. Internally a node is addressed by its index in its
    level flattened over the seeds (seed s's node j of level l is
    ``s·F**l + j``), so its children are row ``s·F**l + j`` of the next level
    viewed as ``(-1, F)`` and its parent is that index ``// F``.
    """

    def __init__(self, n_seeds: int, capacity: int, fanout: int = 64):
        self.n, self.f = n_seeds, fanout
        self.depth = 1
        while fanout**self.depth < capacity:
            self.depth += 1
        self.levels = [
            torch.zeros(n_seeds, fanout**lvl, dtype=torch.float64) for lvl in range(self.depth + 1)
        ]
        self._leaf0 = (torch.arange(n_seeds) * fanout**self.depth).unsqueeze(1)  # seed s's first leaf, flat

    @property
    def leaves(self) -> torch.Tensor:
        return self.levels[-1]

    def total(self) -> torch.Tensor:
        return self.levels[0][:, 0]

    def refresh(self, idx: torch.Tensor) -> None:
        """Recompute the ancestors of leaves ``idx`` ``(S, K)`` from their children."""
        node = (idx + self._leaf0).view(-1)
        for lvl in range(self.depth, 0, -1):
            node = node // self.f
            sums = self.levels[lvl].view(-1, self.f).index_select(0, node).sum(1)
            self.levels[lvl - 1].view(-1).scatter_(0, node, sums)

    def find(self, mass: torch.Tensor) -> torch.Tensor:
        """Leaf of each ``mass`` ``(S, B)`` in [0, total): the i with Σ_{k<i} p_k ≤ mass < Σ_{k≤i} p_k."""
        node = torch.arange(self.n).repeat_interleave(mass.shape[1])  # the roots, flat
        mass = mass.reshape(-1, 1)
        for lvl in range(1, self.depth + 1):
            p = self.levels[lvl].view(-1, self.f).index_select(0, node)  # the children (S·B, F)
            cum = p.cumsum(1)
            # first child whose cumulative sum exceeds the mass (clamped: a rounding at the node's edge)
            k = torch.searchsorted(cum, mass, right=True).clamp_(max=self.f - 1)
            mass = mass - (cum - p).gather(1, k)
            node = node * self.f + k.view(-1)
        return node.view(self.n, -1) - self._leaf0


class PrioritizedReplay(ReplayBuffer):
    """:class:`ReplayBuffer` with a :class:`SumTree` of priorities per seed (eq. 23)."""

    def __init__(self, n_seeds: int, capacity: int, obs_dim: int, act_dim: int, alpha: float, eps: float):
        super().__init__(n_seeds, capacity, obs_dim, act_dim)
        self.alpha, self.eps = alpha, eps
        self.tree = SumTree(n_seeds, capacity)
        self.max_priority = torch.ones(n_seeds, 1, dtype=torch.float64)  # highest p seen, per seed
        self._stale: torch.Tensor | None = None  # leaves written whose ancestors are not yet recomputed
        self._j = torch.zeros(0, dtype=torch.float64)

    def add(self, obs, act, rew, next_obs, done) -> int:
        slot = super().add(obs, act, rew, next_obs, done)
        self.tree.leaves[:, slot : slot + 1] = self.max_priority  # a new transition: highest priority seen
        col = torch.full((self.n, 1), slot)
        self.tree.refresh(col if self._stale is None else torch.cat((self._stale, col), 1))
        self._stale = None
        return slot

    def sample(self, u: torch.Tensor, beta: float = 1.0):
        """Indices with P(i) ∝ p_i from ``u`` ``(S, B)`` in [0, 1) (stratified), and their IS weights."""
        if self._stale is not None:
            self.tree.refresh(self._stale)
            self._stale = None
        b = u.shape[1]
        if self._j.numel() != b:
            self._j = torch.arange(b, dtype=torch.float64)
        idx = self.tree.find((self._j + u) * (self.tree.total().unsqueeze(1) / b))
        idx.clamp_(max=self.size - 1)  # only a rounding at the very end of the mass could point past it
        # (N·P(i))^(−β) / max_j (N·P(j))^(−β) = (p_i / min_j p_j)^(−β): N and Σp cancel
        p = self.tree.leaves.gather(1, idx)
        return idx, (p / p.amin(1, keepdim=True)).pow_(-beta).float()

    def update_priorities(self, idx: torch.Tensor, td_abs: torch.Tensor) -> None:
        """p_i ← (|δ_i| + ε)^ζ for the sampled ``idx`` ``(S, B)`` (a transition drawn twice: the larger)."""
        p = (td_abs.double() + self.eps).pow_(self.alpha)
        torch.maximum(self.max_priority, p.amax(1, keepdim=True), out=self.max_priority)
        self.tree.leaves.scatter_reduce_(1, idx, p, "amax", include_self=False)
        # their ancestors are recomputed with the next add's, before the next draw
        self._stale = idx if self._stale is None else torch.cat((self._stale, idx), 1)

    def state_dict(self) -> dict:
        if self._stale is not None:
            self.tree.refresh(self._stale)
            self._stale = None
        return {**super().state_dict(), "tree": list(self.tree.levels), "max_priority": self.max_priority}

    def load_state_dict(self, d: dict) -> None:
        super().load_state_dict(d)
        for level, saved in zip(self.tree.levels, d["tree"], strict=True):
            level.copy_(saved)
        self.max_priority.copy_(d["max_priority"])
        self._stale = None
