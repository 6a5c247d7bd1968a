"""Controllers: a small base class, a name registry, and the controller task.

A :class:`Controller` maps a measurement to an input; :class:`ControlTask`
runs it on a node, released periodically or by each arriving measurement,
with the compute segment's execution time (constant, random, or the measured
wall-clock time of ``compute`` itself) delaying the output.
"""
from __future__ import annotations

import math

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .blocks import Measurement, deliver, unwrap
from .exectime import ExecutionTime
from .registry import Registry
from .tasks import Job, Segment, make_task

if TYPE_CHECKING:
    from .networks import Network
    from .node import Node

controller_registry: Registry["Controller"] = Registry("controller")


class Controller(ABC):
    """Contract: ``compute(t_s, measurement)`` returns the input to apply.

    ``t_s`` is the simulated time of the computation; ``measurement`` carries
    its own sample time, so a controller can compensate the delay. Return
    None to send nothing this time.
    """

    def reset(self) -> None:
        """Forget all internal state (called before a run)."""

    def attach(self, task: "ControlTask") -> None:
        """Called once with the task that runs the controller (its node gives
        access to mailboxes other than the measurement port, and to the trace)."""

    def outbox(self) -> list[tuple[str, str, Any]]:
        """Messages to send after the input, as (node, port, payload); sent
        over the task's ``peer_network`` (distributed controllers exchange
        plans this way)."""
        return []

    @abstractmethod
    def compute(self, t_s: float, measurement: Measurement) -> np.ndarray | None:
        """The input for ``measurement``."""


@controller_registry.register("static_gain")
class StaticGain(Controller):
    """u = u_ref - K (y - y_ref)."""

    def __init__(self, K: Any, y_ref: Any = 0.0, u_ref: Any = 0.0) -> None:
        self.K = np.atleast_2d(np.asarray(K, dtype=float))
        self.y_ref = np.asarray(y_ref, dtype=float)
        self.u_ref = np.asarray(u_ref, dtype=float)

    def compute(self, t_s: float, measurement: Measurement) -> np.ndarray:
        return self.u_ref - self.K @ (measurement.value - self.y_ref)


@controller_registry.register("pid")
class PID(Controller):
    """Discrete PID on one output (Astrom and Hagglund's form, as in
    TrueTime's servo examples): derivative on the measurement with filter
    ``N``, backward-difference derivative, forward-Euler integral.

    Parameters
    ----------
    kp, ti_s, td_s, n : float
        Gain, integral time (inf: none), derivative time, filter factor.
    h_s : float
        Sampling period the coefficients are computed for.
    reference : float or callable(t_s) -> float
    index : int
        Which entry of the measurement is controlled.
    u_min, u_max : float
        Saturation (the integral stops growing while saturated).
    """

    def __init__(self, kp: float, h_s: float, ti_s: float = math.inf, td_s: float = 0.0,
                 n: float = 10.0, reference: float | Callable[[float], float] = 0.0,
                 index: int = 0, u_min: float = -math.inf, u_max: float = math.inf) -> None:
        self.kp, self.h_s, self.ti_s, self.td_s, self.n = kp, h_s, ti_s, td_s, n
        self.reference = reference
        self.index = index
        self.u_min, self.u_max = u_min, u_max
        self.ad = td_s / (td_s + n * h_s) if td_s > 0 else 0.0
        self.bd = kp * n * self.ad
        self.reset()

    def reset(self) -> None:
        self.i_term = 0.0
        self.d_term = 0.0
        self.y_old: float | None = None

    def compute(self, t_s: float, measurement: Measurement) -> np.ndarray:
        r = self.reference(t_s) if callable(self.reference) else float(self.reference)
        y = float(measurement.value[self.index])
        if self.y_old is None:
            self.y_old = y
        p = self.kp * (r - y)
        self.d_term = self.ad * self.d_term + self.bd * (self.y_old - y)
        v = p + self.i_term + self.d_term
        u = min(max(v, self.u_min), self.u_max)
        if self.ti_s != math.inf and u == v:
            self.i_term += self.kp * self.h_s / self.ti_s * (r - y)
        self.y_old = y
        return np.array([u])


class ControlTask:
    """A controller running as a task on ``node``.

    Segments: compute (``controller.compute``, then ``exec_time``), output
    (send the input to ``dst``'s mailbox ``dst_port``).

    Parameters
    ----------
    node : Node
    controller : Controller
    dst : Node or str
        The actuator's node.
    network : Network, optional
        Controller-to-actuator network (None: straight into the mailbox).
    port : str
        Mailbox where measurements arrive.
    period_s : float, optional
        Time-triggered with this period, using the newest measurement;
        otherwise released by every measurement that arrives.
    drop_stale : bool
        Reject measurements older than one already received.
    peer_network : Network, optional
        Carries the controller's :meth:`Controller.outbox` messages.
    """

    def __init__(self, node: "Node", controller: Controller, dst: "Node | str", *,
                 network: "Network | None" = None, port: str = "meas",
                 dst_port: str = "u", name: str = "controller",
                 period_s: float | None = None, offset_s: float = 0.0,
                 priority: int = 0, deadline_s: float | None = None,
                 exec_time: ExecutionTime | float = 0.0, size_bits: int = 64,
                 drop_stale: bool = True, peer_network: "Network | None" = None) -> None:
        self.controller = controller
        self.node = node
        self.peer_network = peer_network
        self._mailbox = node.mailbox(port, drop_stale=drop_stale)
        self._dst, self._network, self._dst_port = dst, network, dst_port
        self._size_bits, self._priority = size_bits, priority
        segments = [Segment(self._compute, exec_time), Segment(self._output)]
        self.task = node.add_task(make_task(name, segments, period_s=period_s, offset_s=offset_s,
                                            triggers=[port], priority=priority,
                                            deadline_s=deadline_s))
        controller.reset()
        controller.attach(self)

    def _compute(self, job: Job) -> None:
        item = job.message if job.message is not None else self._mailbox.latest
        if item is None:
            job.data["u"] = None
            return
        u = self.controller.compute(job.now, unwrap(item))
        job.data["u"] = u
        if u is not None:
            job.node.sim.record("control", self.task.source,
                                u=np.atleast_1d(u).tolist())

    def _output(self, job: Job) -> None:
        u = job.data.get("u")
        if u is not None:
            deliver(job.node, self._network, self._dst, self._dst_port, u,
                    self._size_bits, self._priority)
        for dst, port, payload in self.controller.outbox():
            deliver(job.node, self.peer_network, dst, port, payload, self._size_bits,
                    self._priority)
