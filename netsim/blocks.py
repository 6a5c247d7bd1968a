"""Shared helpers of the sensor, controller and actuator building blocks."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .packets import Packet

if TYPE_CHECKING:
    from .networks import Network
    from .node import Node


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


def deliver(node: "Node", network: "Network | None", dst: "Node | str", port: str,
            payload: Any, size_bits: int, priority: int) -> None:
    """Send over ``network``, or post straight into ``dst``'s mailbox if None."""
    if network is not None:
        network.send(node, dst, port, payload, size_bits, priority)
    else:
        dst_node = node.sim.components[dst] if isinstance(dst, str) else dst
        dst_node.mailbox(port).post(payload)
