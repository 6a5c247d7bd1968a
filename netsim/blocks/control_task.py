"""The controller task: a :class:`~netsim.blocks.controller.Controller` run on
a node, released periodically or by each arriving measurement, with the
compute segment's execution time (constant, random, or the measured
wall-clock time of ``compute`` itself) delaying the output."""
from __future__ import annotations


import numpy as np

from ..core.exectime import ExecutionTime
from ..core.messages import unwrap
from ..core.node import Node
from ..core.tasks import Job, Segment, make_task
from ..errors import ConfigurationError
from ..networks.base import Network
from .controller import Controller, Inputs
from .routing import deliver


class ControlTask:
    """A controller running as a task on ``node``.

    Segments: compute (read every port of the controller into
    :class:`~netsim.blocks.controller.Inputs`, ``controller.compute``, then
    ``exec_time``), output (send the input to ``dst``'s mailbox ``dst_port``,
    then the controller's outbox over ``peer_network``).

    Parameters
    ----------
    node : Node
    controller : Controller
    dst : Node or str
        The actuator's node.
    network : Network, optional
        Controller-to-actuator network (None: straight into the mailbox).
    period_s : float, optional
        Time-triggered with this period; otherwise released by every post to
        the controller's measurement port. No job computes before that port
        has received something (unless the controller ``knows_start``):
        earlier jobs send nothing and leave the other ports' items where they
        are.
    peer_network : Network, optional
        Carries the controller's :meth:`Controller.outbox` messages.

    Attributes
    ----------
    source : str
        ``node/name`` of the task: the controller's name in trace records.
    """

    def __init__(self, node: Node, controller: Controller, dst: Node | str, *,
                 network: Network | None = None, dst_port: str = "u", name: str = "controller",
                 period_s: float | None = None, offset_s: float = 0.0,
                 priority: int = 0, deadline_s: float | None = None,
                 exec_time: ExecutionTime | float = 0.0, size_bits: int = 64,
                 peer_network: Network | None = None) -> None:
        self.controller = controller
        self.node = node
        self.peer_network = peer_network
        ports = controller.ports()
        port = controller.measurement_port
        if port not in ports:
            raise ConfigurationError(f"{node.name}/{name}: the measurement port {port!r} is "
                                     "not one of the controller's ports: " + ", ".join(ports))
        self._boxes = [(p, node.mailbox(p, spec.kind, drop_stale=spec.drop_stale,
                                        **({"capacity": spec.capacity}
                                           if spec.kind.kind == "fifo" else {})))
                       for p, spec in ports.items()]
        self._meas_box = dict(self._boxes)[port]
        self._port = port
        self._dst, self._network, self._dst_port = dst, network, dst_port
        self._size_bits, self._priority = size_bits, priority
        segments = [Segment(self._compute, exec_time), Segment(self._output)]
        self.task = node.add_task(make_task(name, segments, period_s=period_s, offset_s=offset_s,
                                            triggers=[port], priority=priority,
                                            deadline_s=deadline_s))
        self.source = self.task.source
        controller.reset()
        controller.attach(self)

    def read_inputs(self, job: Job) -> Inputs:
        """What arrived on every port, for ``job`` (FIFO ports are emptied)."""
        ports = {p: tuple(unwrap(item) for item in box.take()) for p, box in self._boxes}
        trigger = None if job.message is None else unwrap(job.message)
        return Inputs(ports, self._port, trigger)

    def _compute(self, job: Job) -> None:
        if job.message is None and self._meas_box.accepted == 0 \
                and not self.controller.knows_start:
            job.data["u"] = None     # no measurement yet
            return
        inputs = self.read_inputs(job)
        u = self.controller.compute(job.now, inputs)
        job.data["u"] = u
        if u is not None:
            job.node.sim.record("control", self.source, u=np.atleast_1d(u).tolist())

    def _output(self, job: Job) -> None:
        u = job.data.get("u")
        if u is not None:
            deliver(job.node, self._network, self._dst, self._dst_port, u,
                    self._size_bits, self._priority)
        for dst, port, payload in self.controller.outbox():
            deliver(job.node, self.peer_network, dst, port, payload, self._size_bits,
                    self._priority)


