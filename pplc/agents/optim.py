"""Adam on one flat tensor: the arithmetic of ``torch.optim.Adam`` in seven ops for all weights.

Adam is elementwise, so on the stacked weights of S seeds it is S independent
Adams, as long as every seed takes the same number of steps (lock-step) and
nothing mixes elements: no weight decay coupling, no gradient clipping by a
norm over the stack.
"""

from __future__ import annotations

import math

import torch


class Adam:
    """Adam (Kingma & Ba 2015) of the parameters held in ``flat`` (torch's formula, no weight decay)."""

    def __init__(self, flat: torch.Tensor, lr: float, betas=(0.9, 0.999), eps: float = 1e-8):
        self.flat, self.lr, self.betas, self.eps = flat, lr, betas, eps
        self.exp_avg, self.exp_avg_sq = torch.zeros_like(flat), torch.zeros_like(flat)
        self.steps = 0

    def step(self, g: torch.Tensor) -> None:
        """One step down the gradient ``g`` (shaped as ``flat``)."""
        b1, b2 = self.betas
        self.steps += 1
        self.exp_avg.lerp_(g, 1 - b1)
        self.exp_avg_sq.mul_(b2).addcmul_(g, g, value=1 - b2)
        # torch's sqrt is ~20x slower on exact zeros (weights that never had a gradient); from below 1e-36
        # the root is far under eps's half-ulp, so the clamp changes no result
        denom = (self.exp_avg_sq.clamp_min(1e-36).sqrt_() / math.sqrt(1 - b2**self.steps)).add_(self.eps)
        self.flat.addcdiv_(self.exp_avg, denom, value=-self.lr / (1 - b1**self.steps))

    def state_dict(self) -> dict:
        return {"exp_avg": self.exp_avg.clone(), "exp_avg_sq": self.exp_avg_sq.clone(), "steps": self.steps}

    def load_state_dict(self, d: dict) -> None:
        self.exp_avg.copy_(d["exp_avg"])
        self.exp_avg_sq.copy_(d["exp_avg_sq"])
        self.steps = int(d["steps"])
