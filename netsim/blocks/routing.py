"""How a building block hands data on: over a network, or straight into a
mailbox of a node when no network is given."""
from __future__ import annotations

from typing import Any

from ..core.node import Node
from ..networks.base import Network


def deliver(node: Node, network: Network | None, dst: Node | str, port: str,
            payload: Any, size_bits: int, priority: int) -> None:
    """Send over ``network``, or post straight into ``dst``'s mailbox if None."""
    if network is not None:
        network.send(node, dst, port, payload, size_bits, priority)
    else:
        dst_node = node.sim.components[dst] if isinstance(dst, str) else dst
        dst_node.mailbox(port).post(payload)
