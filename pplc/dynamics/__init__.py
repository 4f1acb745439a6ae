"""Dynamics prediction: the CNN state-transition model (source §3.2, §4.2, eq. 9-10, Table 2, Fig. 11).

Given a window of the last ``window`` (7) codes, the SDAE's feature vectors of
``code_dim`` elements (14 by default; the source: 7), as a 7 × ``code_dim``
matrix whose rows are the time steps t-6 … t and whose columns are the code's
elements (source Fig. 5), and the swing-speed setpoint ``a_t`` in m/min, the
model predicts the code at t+1.
It is the simulator the agents learn against, so besides the source's one-step
scores (Table 2) the stage reports open-loop rollouts and an ensemble's spread.

Network (``network.py``; both architectures, widths ``channels = (64, 64)`` as
Table 4, 3 × 3 "same" convolutions, 2 × 2 pooling with stride 2 in ceil mode,
so 7 × 7 → 4 × 4 → 2 × 2 at the source's ``code_dim`` 7, drawn below; at the
default 14, 7 × 14 → 4 × 7 → 2 × 4, flatten 512, and the output has 14 elements)::

    window (1 × 7 × 7) ─ block(1→64) ─ pool ─ block(64→64) ─ pool ─ flatten (256)
                                                                      │
                                          a_t (normalised) ───────── concat (257)
                                                                      │
                                      Linear(257→hidden) ─ tanh ─ Linear(hidden→7) = Δ̂

- ``improved`` (the source's model): residual blocks ``y = B(x) + tanh(conv(x))``,
  ``B`` the identity (a 1 × 1 projection in the first block, where the width
  changes), source Fig. 6; soft pooling, eq. 9, ``y = Σ_i softmax(a)_i a_i`` over
  each region; Adam, eq. 10.
- ``conventional`` (the source's baseline): the same depth and widths without
  the three: ``y = tanh(conv(x))``, max pooling, plain SGD (``sgd_momentum = 0``).

*The action* enters, normalised, as one more input of the fully connected head
(concatenated with the flattened convolution features).

*The target is the change*: the network predicts the normalised
``Δ = s_{t+1} − s_t``, and ``ŝ_{t+1} = s_t + Δ̂ σ_Δ + μ_Δ`` (both architectures).
Codes and action are standardised with the training rows' mean and std, ``Δ``
with the training windows'; the loss is the MSE of the normalised ``Δ``.

*Data* (``data.py``): windows and their targets lie in one segment and one split
(training windows inside the first 80 % of rows, held-out ones inside the last
20 %); an irregular time step also cuts. Nothing is selected on held-out data:
fixed epochs, a cosine decay of the step size to 5 %, and the held-out loss and
accuracy are only reported per epoch (Fig. 11). *Accuracy*: the share of
held-out one-step predictions whose every code element lies within
``accuracy_tolerance`` (0.1) training stds of that element of the truth.

Beyond the source (``evaluate.py``): open-loop rollouts (the ensemble mean fed
back with the logged actions for 10, 60 and 300 steps from held-out starting
points, each inside one segment), scored in code units and after decoding
through the SDAE, against "hold the last code"; and an ensemble of K members
(seeds only differ; K = 5 for ``improved``, K = 1 for ``conventional`` by
default), whose spread is the ``std`` that ``DynamicsModel.predict`` returns and
is related to the actual held-out error under ``metrics.json["uncertainty"]``.
The spread is epistemic only; ``predict(..., with_residual=True)`` adds in
quadrature the ensemble mean's per-element RMS error on training windows (the part
no member can predict, mostly measurement noise).

Entry points: :mod:`pplc.dynamics.stage` (the stage, ``Params`` in
:mod:`pplc.dynamics.params`), ``fit_dynamics`` (training on a codes frame),
``DynamicsModel`` (``model.pt``; ``predict(history (B, window, code_dim), action (B,)) →
(mean, std)``), ``plot_fig11_compare``. The names below are imported lazily,
so declaring the stage does not load torch.
"""

from __future__ import annotations

from pplc.lazy import exports

_WHERE = {
    "WindowData": "data",
    "rollout_starts": "data",
    "stack_windows": "data",
    "window_index": "data",
    "plot_fig11": "figures",
    "plot_fig11_compare": "figures",
    "DynamicsModel": "model",
    "ARCHS": "network",
    "CNNDynamics": "network",
    "ConvBlock": "network",
    "SoftPool2d": "network",
    "Params": "params",
    "HYPER_PARAMETERS": "params",
    "defaults": "train",
    "fit_dynamics": "train",
    "member_seeds": "train",
    "resolve_params": "train",
}

__getattr__ = exports("pplc.dynamics", _WHERE)


__all__ = sorted(_WHERE)
