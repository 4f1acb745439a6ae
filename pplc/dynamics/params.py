"""Parameters of the ``dynamics`` stage (no torch here: the config schema is built from them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pplc.config import shared
from pplc.params import param

ARCHS = ("improved", "conventional")


@dataclass(frozen=True)
class Params:
    """CNN state-transition model, improved vs conventional (source §3.2, §4.2, Table 2, Fig. 11)."""

    arch: Literal["improved", "conventional"] = param(
        "improved", "Architecture of this job (the rule's wildcard).", config=None
    )
    window: int = shared("window")
    archs: tuple[Literal["improved", "conventional"], ...] = param(
        ARCHS, "Architectures trained and compared.", min_items=1, unique_items=True, job=False
    )
    threads: int = param(
        2,
        "Torch threads of the improved ensemble's job (the agents wait for it); the conventional one has 1.",
        minimum=1,
        job=False,
    )
    epochs: int = param(15, "Passes over the training windows, every member.", minimum=1)
    batch_size: int = param(256, "Mini-batch size.", minimum=1)
    lr: float = param(0.003, "Adam step size (eq. 10), improved.", exclusive_minimum=0)
    sgd_lr: float = param(
        0.3, "SGD step size, conventional (1.0 diverged on the development data).", exclusive_minimum=0
    )
    sgd_momentum: float = param(0.0, "0 is plain SGD, the source's baseline.", minimum=0, maximum=1)
    weight_decay: float = param(0.0, "L2 penalty of either optimiser.", minimum=0)
    channels: tuple[int, ...] = param((64, 64), "Convolution widths (Table 4).", minimum=1, min_items=1)
    kernel: int = param(3, "Square convolution kernel, same padding.", minimum=1)
    pool: int = param(2, "Pooling region and stride (ceil mode).", minimum=1)
    hidden: int = param(128, "Width of the fully connected head.", minimum=1)
    ensemble: int = param(5, "Members of the improved ensemble (the conventional model is one).", minimum=1)
    rollout_starts: int = param(200, "Held-out starting points per rollout horizon.", minimum=1)
    horizons: tuple[int, ...] = param(
        (10, 60, 300), "Open-loop rollout horizons (steps = s at 1 Hz).", minimum=1, min_items=1
    )
    limit_horizons: tuple[int, ...] = param(
        (60,),
        "Rollout horizons (s) at which the violations the learned world sees are scored (besides one step).",
        minimum=1,
    )
    limit_starts: int = param(
        500, "Held-out starting points of those rollouts (evenly spaced; 2,000 cost 28 s).", minimum=1
    )
    accuracy_tolerance: float = param(
        0.1,
        "Accuracy counts predictions with every code element within this many training stds.",
        exclusive_minimum=0,
    )


#: The training hyper-parameters (what ``fit_dynamics`` takes and ``model.pt`` records).
HYPER_PARAMETERS = tuple(
    f
    for f in Params.__dataclass_fields__
    if f not in ("arch", "window", "archs", "threads", "limit_horizons", "limit_starts")
)
