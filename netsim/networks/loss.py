"""Loss models: whether a packet is lost, decided per packet and per link.

Every network takes one (``loss=`` an instance or ``{model: name, ...}`` by
:data:`loss_registry` name: ``bernoulli``, ``gilbert_elliott``).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..core.registry import Registry
from ..errors import ConfigurationError

loss_registry: Registry["LossModel"] = Registry("loss model")


class LossModel(ABC):
    """Whether a packet is lost.

    Contract:

    1. ``lost(rng, link)`` decides one packet's fate on ``link = (src, dst)``
       (node names), drawing only from ``rng`` (the network's loss stream);
    2. a model with memory (a Markov chain) keeps one state per link, so
       links do not influence each other;
    3. invalid parameters raise :class:`~netsim.errors.ConfigurationError` on
       construction; a concrete model is registered in :data:`loss_registry`
       under the name experiment files use (``loss: {model: <name>, ...}``).
    """

    @abstractmethod
    def lost(self, rng: np.random.Generator, link: tuple[str, str]) -> bool:
        """True if the packet is lost."""


@loss_registry.register("bernoulli")
@dataclass
class BernoulliLoss(LossModel):
    """Each packet lost independently with probability ``p``."""

    p: float

    def __post_init__(self) -> None:
        if not 0 <= self.p <= 1:
            raise ConfigurationError(f"p (the loss probability) must be in [0, 1], got {self.p}")

    def lost(self, rng: np.random.Generator, link: tuple[str, str]) -> bool:
        return bool(rng.random() < self.p)


@loss_registry.register("gilbert_elliott")
@dataclass
class GilbertElliottLoss(LossModel):
    """Two-state Markov loss (Gilbert-Elliott), one chain per link.

    Before each packet the chain moves good->bad with ``p_good_bad`` and
    bad->good with ``p_bad_good``; the packet is then lost with ``loss_good``
    or ``loss_bad``. The stationary loss rate is
    ``(p_bad_good * loss_good + p_good_bad * loss_bad) / (p_good_bad + p_bad_good)``.
    """

    p_good_bad: float
    p_bad_good: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        for name in ("p_good_bad", "p_bad_good", "loss_good", "loss_bad"):
            v = getattr(self, name)
            if not 0 <= v <= 1:
                raise ConfigurationError(f"{name} must be in [0, 1], got {v}")
        self._bad: dict[tuple[str, str], bool] = {}

    @property
    def stationary_loss(self) -> float:
        """Long-run fraction of packets lost."""
        total = self.p_good_bad + self.p_bad_good
        if total == 0:
            return self.loss_good
        return (self.p_bad_good * self.loss_good + self.p_good_bad * self.loss_bad) / total

    def lost(self, rng: np.random.Generator, link: tuple[str, str]) -> bool:
        bad = self._bad.get(link, False)
        bad = (rng.random() >= self.p_bad_good) if bad else (rng.random() < self.p_good_bad)
        self._bad[link] = bad
        return bool(rng.random() < (self.loss_bad if bad else self.loss_good))


def as_loss_model(value: LossModel | Mapping[str, Any] | None) -> LossModel | None:
    """A loss model from an instance, ``{"model": name, **params}`` or None."""
    if value is None or isinstance(value, LossModel):
        return value
    params = dict(value)
    try:
        name = params.pop("model")
    except KeyError:
        raise ConfigurationError(
            f"loss model needs a 'model' key ({loss_registry.names()})") from None
    return loss_registry.create(name, **params)
