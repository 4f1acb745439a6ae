"""The trained networks as NumPy layers: the same arithmetic as torch, for one row at a time.

At one row per call, torch's per-operation overhead (tens of microseconds for
the SDAE encoder and the actor together) dominates the arithmetic; the same
float32 matrix products in NumPy take a few microseconds. :class:`Dense`
copies the weights once; the tests check it against
:meth:`pplc.sdae.estimator.SDAE.encode` and
:func:`pplc.agents.networks.policy_forward`, the definitions it mirrors.
"""

from __future__ import annotations

import numpy as np

_ACTIVATIONS = {
    "tanh": np.tanh,
    "relu": lambda z: np.maximum(z, 0.0, out=z),
    "linear": lambda z: z,
}


class Dense:
    """An MLP from torch's ``[(W (out, in), b (out,)), ...]``: ``hidden`` between, ``output`` last."""

    def __init__(self, layers, hidden: str, output: str):
        self.layers = [
            (np.ascontiguousarray(np.asarray(w, dtype=np.float32).T), np.asarray(b, dtype=np.float32).copy())
            for w, b in layers
        ]
        self.hidden, self.output = _ACTIVATIONS[hidden], _ACTIVATIONS[output]
        self.n_in = self.layers[0][0].shape[0]
        self.n_out = self.layers[-1][0].shape[1]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float32)
        last = len(self.layers) - 1
        for k, (w, b) in enumerate(self.layers):
            h = h @ w + b
            h = self.hidden(h) if k < last else self.output(h)
        return h


def sdae_encoder(sdae) -> Dense:
    """The SDAE's encoder (tanh hidden layers, linear code layer; :class:`pplc.sdae.estimator._Stack`)."""
    return Dense(
        [(lin.weight.detach().numpy(), lin.bias.detach().numpy()) for lin in sdae.model_.encoder],
        "tanh",
        "linear",
    )


def policy_actor(state_dict) -> Dense:
    """A policy file's actor (ReLU hidden, tanh output: :func:`pplc.agents.networks.policy_forward`)."""
    n = len(state_dict) // 2
    layers = [(state_dict[f"{2 * k}.weight"].numpy(), state_dict[f"{2 * k}.bias"].numpy()) for k in range(n)]
    return Dense(layers, "relu", "tanh")
