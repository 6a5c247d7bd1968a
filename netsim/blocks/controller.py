"""The controller contract: what a controller reads, computes and sends.

A :class:`Controller` declares the ports it reads (:meth:`Controller.ports`),
gets what arrived on each of them as :class:`Inputs`, returns the input to
apply and may leave messages for other nodes in its :meth:`Controller.outbox`.
:class:`~netsim.blocks.control_task.ControlTask` runs it on a node.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterator, Mapping

import numpy as np

from ..core.mailbox import Fifo, Mailbox, Register
from ..core.registry import Registry
from ..errors import ConfigurationError

if TYPE_CHECKING:
    from .control_task import ControlTask

controller_registry: Registry["Controller"] = Registry("controller")


@dataclass(frozen=True)
class Port:
    """An input port of a controller: a mailbox of its node.

    Attributes
    ----------
    kind : Register or Fifo
        :class:`~netsim.core.mailbox.Register` (the newest item, held) or
        :class:`~netsim.core.mailbox.Fifo` (every item since the last job).
    capacity : int
        A FIFO's capacity (ignored for a register).
    drop_stale : bool
        Reject packets sent earlier than one already accepted from that node.
    """

    kind: type[Mailbox] = Register
    capacity: int = 64
    drop_stale: bool = False

    def __post_init__(self) -> None:
        if self.kind not in (Register, Fifo):
            raise ConfigurationError(f"a port is a Register or a Fifo, not {self.kind!r}")


class Inputs(Mapping[str, tuple[Any, ...]]):
    """What a controller job reads: for each port, the payloads (packets
    unwrapped) that :meth:`Mailbox.take` gives, in arrival order, and the item
    that released the job, if a post did.

    ``inputs[port]`` is a tuple: for a register port ``(newest,)`` whether new
    or not (``()`` before anything arrived); for a FIFO port every item that
    arrived since the previous job, oldest first.
    """

    __slots__ = ("_ports", "trigger", "measurement_port")

    def __init__(self, ports: dict[str, tuple[Any, ...]], measurement_port: str,
                 trigger: Any = None) -> None:
        self._ports = ports
        #: The controller's measurement port.
        self.measurement_port = measurement_port
        #: The payload whose arrival on the measurement port released this job
        #: (None for a periodic job).
        self.trigger = trigger

    def __getitem__(self, port: str) -> tuple[Any, ...]:
        try:
            return self._ports[port]
        except KeyError:
            raise ConfigurationError(f"no input port {port!r}; the controller's ports: "
                                     + ", ".join(self._ports)) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._ports)

    def __len__(self) -> int:
        return len(self._ports)

    def newest(self, port: str) -> Any:
        """The newest payload on ``port`` (None if there is none)."""
        items = self[port]
        return items[-1] if items else None

    def measurement(self) -> Any:
        """The measurement this job is about: the one that released it, else
        the newest on the measurement port."""
        if self.trigger is not None:
            return self.trigger
        return self.newest(self.measurement_port)


class Controller(ABC):
    """Base of controllers (registered by name in :data:`controller_registry`).

    Contract:

    1. :meth:`ports` names the mailboxes the controller reads, each a
       :class:`Port` (a register or a FIFO); the task that runs it creates them
       on its node. One of them is :attr:`measurement_port`: without a period
       the task is released by its posts, and no job computes before it has
       received something, unless :attr:`knows_start` (a controller that
       knows the plant's state at t = 0 computes from its first job). The
       default is one register ``"meas"`` that rejects stale packets;
    2. :meth:`reset` forgets all internal state; it is called once before a
       run;
    3. :meth:`attach` is called once with the task that runs the controller
       (its ``source`` names the controller in trace records); a controller
       never reads its node's mailboxes itself;
    4. :meth:`compute` gets the simulated time of the job and what arrived on
       every port (:class:`Inputs`), and returns the input to apply, or None
       to send nothing this time. It runs in zero simulated time; the task's
       execution time then delays the output;
    5. :meth:`outbox` returns the messages to send after the input, as
       ``(node, port, payload)``; the task sends them over its peer network
       (distributed controllers exchange plans this way).
    """

    #: The port measurements arrive on (item 1).
    measurement_port: str = "meas"
    #: Whether jobs compute before the first measurement arrives (item 1).
    knows_start: bool = False

    def ports(self) -> dict[str, Port]:
        """The input ports, by mailbox name."""
        return {self.measurement_port: Port(Register, drop_stale=True)}

    def reset(self) -> None:
        """Forget all internal state (called before a run)."""

    def attach(self, task: "ControlTask") -> None:
        """Called once with the task that runs the controller."""

    def outbox(self) -> list[tuple[str, str, Any]]:
        """Messages to send after the input, as (node, port, payload)."""
        return []

    @abstractmethod
    def compute(self, t_s: float, inputs: Inputs) -> np.ndarray | None:
        """The input to apply, from what arrived on the ports."""

