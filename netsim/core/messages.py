"""What mailboxes hold: packets that networks carry between node ports, and
the timestamped measurements that sensors send (inside a packet, or posted
straight into a mailbox)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(slots=True, eq=False)
class Packet:
    """A message in flight or delivered.

    Attributes
    ----------
    seq : int
        Sequence number, unique per network, in send order.
    network : str
        Name of the network that carries it.
    src, dst : str
        Names of the sending and receiving nodes.
    port : str
        Mailbox of ``dst`` that receives it.
    payload : Any
        The data (anything; the logger serialises numbers and arrays).
    size_bits : int
        Frame size used by shared-medium networks.
    priority : int
        Arbitration priority (CAN: the smaller wins).
    send_time_s : float
        Simulated time at which it was sent.
    arrival_s : float or None
        Simulated time of delivery, once delivered.
    """

    seq: int
    network: str
    src: str
    dst: str
    port: str
    payload: Any
    size_bits: int = 0
    priority: int = 0
    send_time_s: float = 0.0
    arrival_s: float | None = field(default=None)

    @property
    def delay_s(self) -> float | None:
        """End-to-end delay, once delivered."""
        return None if self.arrival_s is None else self.arrival_s - self.send_time_s


@dataclass(frozen=True, slots=True)
class Measurement:
    """What a sensor sends: the value and when it was sampled.

    Attributes
    ----------
    value : ndarray
    sample_time_s : float
        Simulated time of the sample (controllers compensating a delay use it).
    sensor : str
        ``node/task`` of the sensor.
    index : int
        Sample number.
    """

    value: np.ndarray
    sample_time_s: float
    sensor: str
    index: int


def unwrap(item: Any) -> Any:
    """The payload of a packet, or the item itself (a local post)."""
    return item.payload if isinstance(item, Packet) else item
