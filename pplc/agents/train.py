"""The training loop: S seeds in lock-step against a Gymnasium vector env, curves, checkpoints.

Sub-env ``i`` of ``envs`` is seed ``i``'s world. Each step, every seed acts
(random actions during the warm-up, then μ(s) plus exploration noise), the
env steps all S at once, every seed stores its transition and every seed
updates once (:class:`~pplc.agents.td3.Learner`). With a decision interval
(``decision_s`` = d > 1) an agent step holds its action for d seconds of the
world: the transition is (s_t, a_t, mean of the d rewards, s_{t+d}) and γ
discounts per decision, so the horizon 1/(1−γ) counts decisions, d seconds
each. The curves still count seconds (``env_steps``, the episode's sums). An *episode* is
``episode_steps`` steps from a reset seeded by (seed, episode): a termination
inside it restarts that world (Gymnasium's ``SAME_STEP`` autoreset, the last
transition bootstrapping from ``info["final_obs"]``) and is counted in the
curve. The done flag stored is ``terminated``: a truncation bootstraps.

Seeds are independent learners: their own networks, optimiser state, buffer,
sum tree and random streams (one torch generator per seed for the initial
weights, exploration, replay draws and target noise, each drawn one episode
ahead), so one seed's data never changes another seed's result. Checkpoints
are taken between episodes, where every world is reset from its seed: a
resumed run ends bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from pplc.agents.networks import unstack_actor
from pplc.agents.params import AgentParams, check_algo, resolve
from pplc.agents.td3 import Learner
from pplc.io import atomic_path
from pplc.seeding import torch_session

INFO_SUMS = ("tendency", "safety", "violations")
INFO_MEANS = ("concentration",)
_INIT, _EXPLORE, _SAMPLE, _NOISE, _ENV = range(5)  # a seed's random streams


@dataclass
class TrainResult:
    """What training leaves: per seed its actor and curve, and the run's counters."""

    algo: str
    seeds: list[int]
    config: dict  # the learning parameters, switches resolved
    actors: list[dict[str, torch.Tensor]]  # per seed, a plain MLP state dict (networks.policy_network)
    curves: pd.DataFrame  # one row per seed and episode
    counters: dict  # env_steps and updates (per seed), seconds, seed_steps_per_s, updates_per_s
    action_low: list[float]
    action_high: list[float]


def derived_seed(seed: int, *key: int) -> int:
    """A 32-bit seed of stream ``key`` of learner ``seed``: depends on nothing else."""
    return int(np.random.SeedSequence(int(seed), spawn_key=tuple(int(k) for k in key)).generate_state(1)[0])


class _Streams:
    """Each seed's generators, drawing one episode of random numbers ahead into ``(S, T, ...)`` tensors."""

    def __init__(self, seeds: Sequence[int]):
        self.gens = [
            [torch.Generator().manual_seed(derived_seed(s, k)) for k in (_EXPLORE, _SAMPLE, _NOISE)]
            for s in seeds
        ]

    def draw(self, steps: int, act_dim: int, batch: int, noise_shape) -> dict:
        n = len(self.gens)
        out = {
            "random": torch.empty(n, steps, act_dim),
            "explore": torch.empty(n, steps, act_dim),
            "u": torch.empty(n, steps, batch, dtype=torch.float64),
            "noise": None if noise_shape is None else torch.empty(n, steps, *noise_shape),
        }
        for i, (g_explore, g_sample, g_noise) in enumerate(self.gens):
            torch.rand(steps, act_dim, generator=g_explore, out=out["random"][i])
            torch.randn(steps, act_dim, generator=g_explore, out=out["explore"][i])
            torch.rand(steps, batch, generator=g_sample, dtype=torch.float64, out=out["u"][i])
            if noise_shape is not None:
                torch.randn(steps, *noise_shape, generator=g_noise, out=out["noise"][i])
        out["random"].mul_(2).sub_(1)  # warm-up actions: uniform in [-1, 1]
        return out

    def state(self) -> list[list[torch.Tensor]]:
        return [[g.get_state() for g in gens] for gens in self.gens]

    def restore(self, states) -> None:
        for gens, saved in zip(self.gens, states, strict=True):
            for g, s in zip(gens, saved, strict=True):
                g.set_state(s)


def _info_values(info: dict, done: np.ndarray, key: str):
    """(values ``(S, ...)`` float64, present ``(S,)`` bool) of ``key`` this step, or ``None`` if absent.

    A sub-env whose episode ended reports its last step under ``final_info``
    (the top-level info of that sub-env is its reset's).
    """
    final = info.get("final_info") if done.any() else None
    if final is None and key in info:  # the usual step: no episode ended, the top-level values hold
        v = np.asarray(info[key])
        if v.dtype != object:
            mask = np.asarray(info.get(f"_{key}", True), bool)
            if mask.all():
                return v.astype(np.float64), np.ones(len(v), bool)
    vals = present = None
    for src, rows in ((info, ~done if final is not None else None), (final, done)):
        if src is None or key not in src:
            continue
        v = np.asarray(src[key])
        v = (
            np.stack([np.asarray(x, dtype=np.float64) for x in v])
            if v.dtype == object
            else v.astype(np.float64)
        )
        mask = np.asarray(src.get(f"_{key}", np.ones(len(v), bool)), bool)
        if rows is not None:
            mask = mask & rows
        if vals is None:
            vals, present = np.where(mask.reshape(-1, *[1] * (v.ndim - 1)), v, 0.0), mask
        else:
            vals = np.where(mask.reshape(-1, *[1] * (v.ndim - 1)), v, vals)
            present = present | mask
    return None if vals is None else (vals, present)


class _EpisodeStats:
    """Per seed: return, terminations, sums and means of the env's numeric info keys over an episode."""

    def __init__(self, n: int, sums: Sequence[str], means: Sequence[str]):
        self.n, self.sums, self.means = n, tuple(sums), tuple(means)
        self.reset()

    def reset(self):
        self.ret = np.zeros(self.n)
        self.terminations = np.zeros(self.n, dtype=np.int64)
        self.acc: dict[str, np.ndarray] = {}
        self.count: dict[str, np.ndarray] = {}

    def add(self, rew, term, trunc, info):
        self.ret += rew
        self.terminations += term
        done = term | trunc
        for key in self.sums + self.means:
            got = _info_values(info, done, key)
            if got is None:
                continue
            vals, present = got
            if key not in self.acc:
                self.acc[key], self.count[key] = np.zeros_like(vals), np.zeros(self.n)
            self.acc[key] += vals
            self.count[key] += present

    def rows(self) -> list[dict]:
        rows = [
            {"return": float(self.ret[i]), "terminations": int(self.terminations[i])} for i in range(self.n)
        ]
        for key, acc in self.acc.items():
            value = (
                acc
                if key in self.sums
                else acc / np.maximum(self.count[key], 1).reshape(-1, *[1] * (acc.ndim - 1))
            )
            for i in range(self.n):
                if acc.ndim == 1:
                    rows[i][key] = float(value[i])
                else:
                    rows[i].update({f"{key}_{j}": float(x) for j, x in enumerate(value[i].ravel())})
        return rows


def _final_obs(next_obs: torch.Tensor, done: np.ndarray, info: dict) -> torch.Tensor:
    """s' of each transition: with SAME_STEP autoreset an ended episode's last obs is in ``final_obs``."""
    if not done.any():
        return next_obs
    final = next_obs.clone()
    for i in np.flatnonzero(done):
        final[i] = torch.as_tensor(np.asarray(info["final_obs"][i], dtype=np.float32))
    return final


def _check_env(envs, n_seeds: int):
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode

    if envs.num_envs != n_seeds:
        raise ValueError(f"envs has {envs.num_envs} sub-envs for {n_seeds} seeds: one world per seed")
    mode = envs.metadata.get("autoreset_mode")
    if mode not in (AutoresetMode.SAME_STEP, AutoresetMode.SAME_STEP.value):
        raise ValueError(f"envs must autoreset in Gymnasium's SAME_STEP mode (metadata says {mode!r})")
    obs_space, act_space = envs.single_observation_space, envs.single_action_space
    for name, space in (("observation", obs_space), ("action", act_space)):
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"the {name} space must be a 1-D Box, got {space}")
    if not (np.isfinite(act_space.low).all() and np.isfinite(act_space.high).all()):
        raise ValueError("the action space must be bounded")
    return (
        obs_space.shape[0],
        act_space.shape[0],
        act_space.low.astype(np.float64),
        act_space.high.astype(np.float64),
    )


@contextlib.contextmanager
def _flush_denormal():
    """Denormals to zero while training: Adam's momentum of a weight without gradient decays through
    them, and CPU arithmetic on denormals is ~20x slower (a deterministic, elementwise change)."""
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


def _fingerprint(*parts) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=list).encode()).hexdigest()


def train(
    envs,
    params: AgentParams | dict | None,
    algo: str,
    seeds: Sequence[int],
    *,
    total_episodes: int | None = None,
    log: Callable[[str], None] | None = print,
    checkpoint=None,
    checkpoint_every: int | None = None,
    log_every: int | None = None,
    threads: int = 1,
    info_sums: Sequence[str] = INFO_SUMS,
    info_means: Sequence[str] = INFO_MEANS,
    logged=None,
) -> TrainResult:
    """Train ``algo`` ("td3" or "ddpg") for every seed in ``seeds`` against its sub-env of ``envs``.

    ``params``: :class:`AgentParams` or a mapping of some of its keys; ``total_episodes``
    overrides ``params.episodes``. ``checkpoint`` (a path): written every
    ``checkpoint_every`` episodes and at the end; when it exists and matches
    algorithm, parameters, seeds, episodes and spaces, training resumes from it.
    It is left in place; the caller removes it when done.

    ``envs`` must have ``num_envs == len(seeds)``, 1-D Box spaces (the action
    box bounded) and ``SAME_STEP`` autoreset. The curve has one row per seed
    and episode: ``seed, episode, env_steps, return, terminations``, the
    episode's sum of each ``info_sums`` key and mean of each ``info_means``
    key the env reports (a vector key gives ``key_0, key_1, ...``; absent keys
    are left out) and ``critic_loss`` (the mean IS-weighted squared TD error of
    its updates). ``log`` gets a progress line every ``log_every`` episodes.
    Training flushes denormals to zero (``torch.set_flush_denormal``; off after).
    ``logged``: the logged transitions (:class:`~pplc.agents.replay.LoggedReplay`) that
    ``real_share`` of every batch is drawn from (required when it is above 0).
    """
    check_algo(algo)
    if not isinstance(params, AgentParams):
        from pplc import params as P

        params = P.parse(AgentParams, dict(params or {}), "agent")
    cfg = resolve(algo, params)
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    obs_dim, act_dim, low, high = _check_env(envs, n)
    episodes = int(total_episodes or cfg["episodes"])
    steps, batch, warmup = cfg["episode_steps"], cfg["batch_size"], cfg["warmup_steps"]
    hold = cfg["decision_s"]
    decisions = steps // hold  # agent steps per episode (AgentParams: a whole number)
    total_steps = episodes * decisions
    every = checkpoint_every or params.checkpoint_every
    log_every = log_every or params.log_every
    if cfg["real_share"] > 0 and logged is None:
        raise ValueError("real_share > 0 needs the logged transitions (logged=...)")
    n_logged = len(logged) if logged is not None and cfg["real_share"] > 0 else 0
    key = _fingerprint(
        algo, cfg, seeds, episodes, obs_dim, act_dim, low.tolist(), high.tolist(), [*info_sums, *info_means],
        n_logged,
    )  # fmt: skip
    half = torch.as_tensor((high - low) / 2, dtype=torch.float32)
    mid = torch.as_tensor((high + low) / 2, dtype=torch.float32)
    act_dtype = envs.single_action_space.dtype

    with torch_session(seeds[0], threads), _flush_denormal():
        init_gens = [torch.Generator().manual_seed(derived_seed(s, _INIT)) for s in seeds]
        learner = Learner(cfg, obs_dim, act_dim, init_gens)
        if n_logged:
            learner.use_logged(logged, cfg["real_share"], batch)
        streams = _Streams(seeds)
        noise_shape = learner.noise_shape(batch, act_dim)
        stats = _EpisodeStats(n, info_sums, info_means)
        curves: list[dict] = []
        start, elapsed0 = 0, 0.0
        ckpt = Path(checkpoint) if checkpoint is not None else None
        if ckpt is not None and ckpt.exists():
            ck = torch.load(ckpt, map_location="cpu", weights_only=True)
            if ck.get("key") == key:
                learner.load_state_dict(ck["learner"])
                streams.restore(ck["streams"])
                start, curves, elapsed0 = int(ck["episode"]), list(ck["curves"]), float(ck["seconds"])
                if log is not None:
                    log(f"{algo}: resuming from {ckpt.name} after episode {start}")
            elif log is not None:
                log(f"{algo}: ignoring {ckpt.name}: other algorithm, parameters, seeds or env")

        def save(episode: int, seconds: float):
            state = {
                "key": key,
                "episode": episode,
                "learner": learner.state_dict(),
                "streams": streams.state(),
                "curves": curves,
                "seconds": seconds,
            }
            with atomic_path(ckpt) as tmp:
                torch.save(state, tmp)

        t0, updates0 = time.perf_counter(), learner.updates
        for episode in range(start, episodes):
            draws = streams.draw(decisions, act_dim, batch, noise_shape)
            obs_np, _ = envs.reset(seed=[derived_seed(s, _ENV, episode) for s in seeds])
            obs = torch.tensor(obs_np, dtype=torch.float32)
            stats.reset()
            with torch.inference_mode():  # no autograd anywhere: gradients are backpropagated by hand
                for t in range(decisions):
                    step = episode * decisions + t
                    if step < warmup:  # Alg. 1: random actions fill the buffer first
                        act = draws["random"][:, t]
                    else:  # a = clip(μ(s) + ε, −1, 1)
                        act = learner.act(obs, draws["explore"][:, t])
                    env_act = (mid + half * act).numpy().astype(act_dtype)
                    rew = np.zeros(n)
                    for second in range(hold):  # the action held for the decision interval
                        next_np, r, term, trunc, info = envs.step(env_act)
                        r, term, trunc = np.asarray(r), np.asarray(term, bool), np.asarray(trunc, bool)
                        stats.add(r, term, trunc, info)
                        rew += r / hold  # a decision's reward: the mean over its seconds
                        if second < hold - 1 and (term | trunc).any():
                            raise RuntimeError(
                                "an episode ended inside a decision interval: a held action needs "
                                "episodes that run whole decisions"
                            )
                    next_obs = torch.tensor(next_np, dtype=torch.float32)
                    rew_t = torch.from_numpy(rew.astype(np.float32))
                    term_t = torch.from_numpy(term.astype(np.float32))
                    # Alg. 1 line 12: store (s, a, r, s', terminated); s' of an ended episode is its final obs
                    final = _final_obs(next_obs, term | trunc, info)
                    learner.buffer.add(obs, act, rew_t, final, term_t)
                    obs = next_obs
                    if step >= warmup:  # one update of every seed per decision
                        beta = cfg["per_beta0"] + (1.0 - cfg["per_beta0"]) * min(1.0, step / total_steps)
                        noise = None if noise_shape is None else draws["noise"][:, t]
                        learner.update(draws["u"][:, t], noise, beta)

            losses = learner.take_losses()
            for i, row in enumerate(stats.rows()):
                head = {"seed": seeds[i], "episode": episode + 1, "env_steps": (episode + 1) * steps}
                curves.append({**head, **row, "critic_loss": losses[i]})
            seconds = elapsed0 + time.perf_counter() - t0
            done_eps = episode + 1
            if ckpt is not None and (done_eps % every == 0 or done_eps == episodes):
                save(done_eps, seconds)
            if log is not None and (done_eps % log_every == 0 or done_eps == episodes):
                log(
                    _progress(
                        algo, curves[-n:], done_eps, episodes, start, steps, n, time.perf_counter() - t0
                    )
                )

    run_seconds = max(time.perf_counter() - t0, 1e-9)
    run_steps = (episodes - start) * steps * n
    counters = {
        "env_steps": episodes * steps,
        "updates": learner.updates,
        "seconds": elapsed0 + run_seconds,
        "seed_steps_per_s": run_steps / run_seconds if run_steps else math.nan,
        "updates_per_s": (learner.updates - updates0) * n / run_seconds if run_steps else math.nan,
    }
    return TrainResult(
        algo=algo,
        seeds=seeds,
        config=cfg,
        actors=[unstack_actor(learner.actor.params, i) for i in range(n)],
        curves=pd.DataFrame(curves),
        counters=counters,
        action_low=low.tolist(),
        action_high=high.tolist(),
    )


def _progress(algo, rows, episode, episodes, start, steps, n, seconds) -> str:
    ret = np.mean([r["return"] for r in rows])
    viol = [sum(v for k, v in r.items() if k == "violations" or k.startswith("violations_")) for r in rows]
    rate = (episode - start) * steps * n / max(seconds, 1e-9)
    left = (episodes - episode) * steps * n / max(rate, 1e-9)
    text = f"{algo} episode {episode}/{episodes}: return {ret:.3f}"
    if any(k == "violations" or k.startswith("violations_") for k in rows[0]):
        text += f", violation steps {np.mean(viol):.1f}"
    return text + f" | {rate:.0f} seed-steps/s, {left / 60:.1f} min left"
