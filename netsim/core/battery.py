"""A node's battery (TrueTime's battery block): drained by the CPU's work and by
the bits the node sends and receives; when it is empty the node stops."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..errors import ConfigurationError
from .kernel import Phase

if TYPE_CHECKING:
    from .node import Node


class Battery:
    """The energy store of one node.

    Contract:

    1. :attr:`level_j` starts at ``energy_j`` and only falls, never below 0;
    2. every second the node's CPU runs a job costs ``cpu_j_per_s``
       (TrueTime's kernel power), charged as the node accounts its CPU and
       timed exactly: the instant the level reaches 0 on the CPU alone is an
       event;
    3. every bit of a packet the node sends over a network costs
       ``send_j_per_bit``, every bit of a packet delivered to it
       ``receive_j_per_bit`` (charged by the network, once per packet, at
       ``send`` and at delivery);
    4. when the level reaches 0 the battery is :attr:`empty` and the node
       stops (:meth:`~netsim.core.node.Node.stop`): its jobs end, its
       periodic tasks release no more, networks neither send its frames nor
       deliver to it.

    Parameters
    ----------
    node : Node
        The node it powers (it becomes ``node.battery``).
    energy_j : float
        The initial charge (TrueTime's ``initial power``, an energy).
    cpu_j_per_s, send_j_per_bit, receive_j_per_bit : float
        The drains.
    """

    def __init__(self, node: "Node", energy_j: float, cpu_j_per_s: float = 0.0,
                 send_j_per_bit: float = 0.0, receive_j_per_bit: float = 0.0) -> None:
        for field, value in (("energy_j", energy_j), ("cpu_j_per_s", cpu_j_per_s),
                             ("send_j_per_bit", send_j_per_bit),
                             ("receive_j_per_bit", receive_j_per_bit)):
            if not 0 <= value < math.inf:
                raise ConfigurationError(f"battery of {node.name!r}: {field} must be >= 0 and "
                                         f"finite, got {value}")
        self.node = node
        self.level_j = float(energy_j)
        self.cpu_j_per_s = float(cpu_j_per_s)
        self.send_j_per_bit = float(send_j_per_bit)
        self.receive_j_per_bit = float(receive_j_per_bit)
        self.empty = False
        self._token = 0
        node.battery = self

    def drain(self, energy_j: float, why: str) -> None:
        """Take ``energy_j`` (``why`` names the drain in the trace on emptying)."""
        if self.empty or energy_j <= 0:
            return
        self.level_j -= energy_j
        if self.level_j <= 1e-15:
            self._run_out(why)

    def sent(self, bits: int) -> None:
        """The node sent a packet of ``bits``."""
        self.drain(bits * self.send_j_per_bit, "send")

    def received(self, bits: int) -> None:
        """A packet of ``bits`` was delivered to the node."""
        self.drain(bits * self.receive_j_per_bit, "receive")

    def cpu_ran(self, busy_s: float) -> None:
        """The node's CPU ran a job for ``busy_s``."""
        self.drain(busy_s * self.cpu_j_per_s, "cpu")

    def cpu_busy(self, busy: int) -> None:
        """``busy`` of the node's CPUs are now running a job (0: idle): time
        the instant the level reaches 0 if nothing else drains it."""
        self._token += 1
        if busy and self.cpu_j_per_s > 0 and not self.empty:
            self.node.sim.call_in(self.level_j / (self.cpu_j_per_s * busy), Phase.COMPLETE,
                                  self._cpu_out, self._token)

    def _cpu_out(self, token: int) -> None:
        if token != self._token or self.empty:
            return
        self.node.reschedule()          # accounts the CPU time, which drains the rest
        if not self.empty:              # float round-off left a few femtojoules
            self._run_out("cpu")

    def _run_out(self, why: str) -> None:
        self.level_j = 0.0
        self.empty = True
        self.node.sim.record("battery_empty", self.node.name, drain=why)
        self.node.stop()
