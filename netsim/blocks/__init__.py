"""Building blocks of a networked loop (the layer above plants): sensor,
controller and its task, actuator, and the one-call loop.

Owns: the :class:`~netsim.blocks.controller.Controller` contract, its ports
and inputs, and its registry; the classic controllers (static gain, PID).
May import: ``netsim.core``, ``netsim.networks``, ``netsim.plants`` and
``netsim.errors``.
"""
from .actuator import Actuator
from .classic import PID, StaticGain
from .control_task import ControlTask
from .controller import Controller, Inputs, Port, controller_registry
from .loop import NetworkedLoop, networked_loop
from .routing import deliver
from .sensor import Sensor, as_output_map

__all__ = [name for name in dir() if not name.startswith("_")]
