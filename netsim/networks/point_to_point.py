"""Point-to-point networks: every packet gets an independent delay from a
:class:`~netsim.networks.delay.DelayModel`, so random delays can reorder
packets (registry names ``ideal``, ``constant``, ``gaussian``, ``empirical``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError
from .base import Network, NodeDelays, network_registry
from .delay import ConstantDelay, DelayModel, EmpiricalDelay, GaussianDelay
from .loss import LossModel

# Phase members as module constants: looking one up on the enum goes through
# EnumType.__getattr__'s slow attribute hook (~0.15 us), for every job or message.
_DELIVER = Phase.DELIVER


class DelayNetwork(Network):
    """Point-to-point network: each packet gets an independent delay."""

    times_by_size = False

    def __init__(self, sim: Simulation, name: str, delay: DelayModel,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        super().__init__(sim, name, loss, pre_delay_s, post_delay_s)
        self.delay = delay
        self._delay_rng = sim.rng(f"net/{name}/delay")

    @property
    def least_delay_s(self) -> float:
        return self.delay.least_s + super().least_delay_s

    def transmit(self, packet: Packet) -> None:
        if self.loss is not None and self.is_lost(packet):
            self.drop(packet, "loss")
            return
        delay = self.delay
        fixed_s = delay.constant_s
        if fixed_s is not None:         # checked >= 0 and finite on construction
            self.sim.push_in(fixed_s, _DELIVER, self.deliver, (packet,))
        else:
            self.sim.call_in(delay.sample(self._delay_rng), _DELIVER, self.deliver, packet)


@network_registry.register("ideal")
class IdealNetwork(DelayNetwork):
    """Zero delay (delivery still goes through the event queue, at the same
    instant, in the ``DELIVER`` phase)."""

    def __init__(self, sim: Simulation, name: str,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        super().__init__(sim, name, ConstantDelay(0.0), loss, pre_delay_s, post_delay_s)


@network_registry.register("constant")
class ConstantDelayNetwork(DelayNetwork):
    """A constant delay ``delay_s``."""

    def __init__(self, sim: Simulation, name: str, delay_s: float,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        super().__init__(sim, name, ConstantDelay(delay_s), loss, pre_delay_s, post_delay_s)


@network_registry.register("gaussian")
class GaussianDelayNetwork(DelayNetwork):
    """Gaussian delay with ``mean_s`` and ``std_s``, truncated below at ``min_s``."""

    def __init__(self, sim: Simulation, name: str, mean_s: float, std_s: float,
                 min_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        super().__init__(sim, name, GaussianDelay(mean_s, std_s, min_s), loss,
                         pre_delay_s, post_delay_s)


@network_registry.register("empirical")
class EmpiricalDelayNetwork(DelayNetwork):
    """Delays resampled from measured values, given inline or as a CSV column.

    Parameters
    ----------
    values_s : sequence of float, optional
        The measured delays in seconds.
    file, column, scale_s :
        Or: read ``column`` of CSV ``file``, times ``scale_s`` seconds per unit.
    """

    def __init__(self, sim: Simulation, name: str, values_s: Sequence[float] | None = None,
                 file: str | Path | None = None, column: str | None = None,
                 scale_s: float = 1.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if (values_s is None) == (file is None):
            raise ConfigurationError("give either values_s or file (with column)")
        if file is not None:
            if column is None:
                raise ConfigurationError("an empirical delay file needs a column")
            delay = EmpiricalDelay.from_csv(file, column, scale_s)
        else:
            delay = EmpiricalDelay(tuple(float(v) for v in values_s))  # type: ignore[union-attr]
        super().__init__(sim, name, delay, loss, pre_delay_s, post_delay_s)
