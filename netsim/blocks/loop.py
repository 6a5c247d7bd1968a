"""A networked control loop in one call: sensor node, controller node,
actuator node, and the networks between them."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..core.exectime import ExecutionTime
from ..core.kernel import Simulation
from ..core.node import Node
from ..networks.base import Network
from ..plants.base import Plant
from ..plants.noise import NoiseModel
from .actuator import Actuator
from .control_task import ControlTask
from .controller import Controller
from .sensor import Sensor


@dataclass
class NetworkedLoop:
    """The parts :func:`networked_loop` built."""

    sensor_node: Node
    controller_node: Node
    actuator_node: Node
    sensor: Sensor
    control: ControlTask
    actuator: Actuator


def networked_loop(sim: Simulation, plant: Plant, controller: Controller, period_s: float, *,
                   sensor_network: Network | None = None,
                   actuator_network: Network | None = None,
                   output: Any = None, noise: NoiseModel | dict | None = None,
                   controller_period_s: float | None = None,
                   controller_exec_time: ExecutionTime | float = 0.0,
                   prefix: str = "") -> NetworkedLoop:
    """Build plant -> sensor -> network -> controller -> network -> actuator.

    The sensor samples every ``period_s``; the controller runs on each
    measurement that arrives (or every ``controller_period_s``); nodes are
    named ``<prefix>sensor``, ``<prefix>controller``, ``<prefix>actuator``.
    """
    s_node = Node(sim, f"{prefix}sensor")
    c_node = Node(sim, f"{prefix}controller")
    a_node = Node(sim, f"{prefix}actuator")
    actuator = Actuator(a_node, plant)
    control = ControlTask(c_node, controller, a_node, network=actuator_network,
                          period_s=controller_period_s, exec_time=controller_exec_time)
    sensor = Sensor(s_node, plant, c_node, network=sensor_network, period_s=period_s,
                    output=output, noise=noise)
    return NetworkedLoop(s_node, c_node, a_node, sensor, control, actuator)
