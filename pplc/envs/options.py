"""The learned env's options, declared once (no torch here: the config schema is built from them).

Two groups, each a frozen dataclass of :func:`pplc.params.param` fields whose
config key is in the ``agents:`` section (``agents.transition_noise``, ...):

- :class:`WorldOptions`: what defines the learned world (the transition
  noise, member sampling, the bound on the state, the setpoint's rate limit).
  The agents train in it, and the evaluation judges every controller in the
  same world, so it reads these and nothing else;
- :class:`TrainingOptions`: what shapes only the training reward
  (MOPO's uncertainty penalty), beyond the source.

A stage's ``Params`` takes an option as a field made by :func:`option`
(its default, doc, range and config key as declared here), and reads the
group back with ``WorldOptions.of(params)`` / ``TrainingOptions.of(params)``.
The env constructors take the options as keywords (:meth:`WorldOptions.env_kwargs`,
:meth:`TrainingOptions.env_kwargs`); ``bounded`` is the world's own
(:class:`~pplc.envs.world.LearnedWorld`, :func:`~pplc.envs.inputs.load_world`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from pplc.params import param


class _Options:
    """What both groups share: their names, and the group read from any object holding those fields."""

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def of(cls, params):
        """The options as ``params`` (a stage's ``Params``, or anything with these fields) holds them."""
        return cls(**{name: getattr(params, name) for name in cls.names()})

    def env_kwargs(self) -> dict:
        """The keywords of the env constructors (:class:`~pplc.envs.vector.LearnedDredgerVectorEnv`)."""
        return {name: getattr(self, name) for name in self.names()}


@dataclass(frozen=True)
class WorldOptions(_Options):
    """What defines the learned world (source §5.3; the bound and the rate limit are beyond the source).

    - ``transition_noise``: the random transition noise of §5.3, Gaussian with
      the model's per-element ``residual_std`` times this factor (0: deterministic);
    - ``bounded``: the state kept within its range in the training codes
      (:class:`~pplc.envs.world.LearnedWorld`'s; ``None``: only when the SDAE
      carries channels beside its code);
    - ``rate_limit_m_min_per_s``, ``rate_limit_percentile``: the setpoint's
      rate limit (:meth:`~pplc.envs.world.LearnedWorld.action_map`).
    """

    transition_noise: float = param(
        1.0,
        "Random transition noise (source §5.3): times the model's residual std; 0: deterministic.",
        minimum=0,
        config="agents.transition_noise",
    )
    bounded: bool | None = param(
        True,
        "Keep the learned env's state within its range in the training codes (a world of 14-element "
        "codes drifts out of it under exploration; false: the source's); null: only when the SDAE "
        "carries channels beside its code (docs/fidelity.md).",
        config="agents.bounded",
    )
    rate_limit_m_min_per_s: float | None = param(
        None,
        "Largest setpoint change per second; null: the percentile of the operators' changes.",
        exclusive_minimum=0,
        config="agents.rate_limit_m_min_per_s",
    )
    rate_limit_percentile: float = param(
        99.0,
        "Percentile of the operators' setpoint changes per second, while dredging, that is the rate limit.",
        exclusive_minimum=0,
        maximum=100,
        config="agents.rate_limit_percentile",
    )

    def __post_init__(self):
        if not self.transition_noise >= 0:
            raise ValueError(f"transition_noise must be >= 0, got {self.transition_noise!r}")

    def env_kwargs(self) -> dict:
        """The env constructors' keywords: every option but ``bounded``, which the world takes when loaded."""
        return {name: getattr(self, name) for name in self.names() if name != "bounded"}


@dataclass(frozen=True)
class TrainingOptions(_Options):
    """What shapes only the training reward (beyond the source, off by default).

    - ``uncertainty_penalty``: λ of MOPO, reward minus λ × the ensemble spread.
    """

    uncertainty_penalty: float = param(
        0.0,
        "Beyond the source: MOPO's lambda, reward minus lambda times the ensemble spread.",
        minimum=0,
        config="agents.uncertainty_penalty",
    )

    def __post_init__(self):
        if not self.uncertainty_penalty >= 0:
            raise ValueError(f"uncertainty_penalty must be >= 0, got {self.uncertainty_penalty!r}")


#: The env constructors' option keywords, in the order declared (``bounded`` is the world's).
ENV_KEYWORDS = (*WorldOptions().env_kwargs(), *TrainingOptions.names())

_FIELDS = {f.name: f for cls in (WorldOptions, TrainingOptions) for f in dataclasses.fields(cls)}


def option(name: str):
    """A stage's ``Params`` field that is the learned env's option ``name``, as declared here.

    Its default, doc, range and config key (``agents.<name>``) are those of
    :class:`WorldOptions` or :class:`TrainingOptions`; the field's type is
    written beside it, as there (``transition_noise: float = option("transition_noise")``).
    """
    f = _FIELDS[name]
    return dataclasses.field(default=f.default, metadata=dict(f.metadata))
