"""Sensor tasks: sample a plant, add noise, send the measurement."""
from __future__ import annotations

from typing import Any, Callable, Iterable

import numpy as np

from ..core.exectime import ExecutionTime
from ..core.messages import Measurement
from ..core.node import Node
from ..core.tasks import Job, Segment, make_task
from ..errors import ConfigurationError
from ..networks.base import Network
from ..plants.base import Plant
from ..plants.noise import NoiseModel, as_noise
from .routing import deliver

OutputMap = Callable[[np.ndarray], np.ndarray]


def as_output_map(output: Any, n_states: int) -> OutputMap:
    """``y = output(x)`` from a callable, a list of state indices, a matrix C,
    or None (the whole state)."""
    if output is None:
        return lambda x: x
    if callable(output):
        return output
    arr = np.asarray(output)
    if arr.ndim == 1 and arr.dtype.kind in "iu":
        idx = arr.copy()
        return lambda x: x[idx]
    C = np.atleast_2d(arr.astype(float))
    if C.shape[1] != n_states:
        raise ConfigurationError(f"output matrix C has {C.shape[1]} columns, "
                                 f"the plant {n_states} states")
    return lambda x: C @ x


class Sensor:
    """A sensor task on ``node``: samples ``plant`` and sends the measurement.

    The task has two segments: the sample (at the segment's start, then
    ``exec_time`` of conversion), and the send.

    Parameters
    ----------
    node : Node
    plant : Plant
    dst : Node or str
        Receiver; the measurement goes to its mailbox ``port``.
    network : Network, optional
        Carrier; None posts straight into the receiver's mailbox.
    period_s : float, optional
        Periodic sampling; otherwise the sensor samples when released by a
        post to one of ``triggers`` (or by ``sensor.task.trigger()``).
    output : callable, index list or matrix, optional
        ``y = output(x)``.
    noise : NoiseModel or dict, optional
        Additive measurement noise, from stream ``sensor/<node>/<name>``.
    transform : callable, optional
        Applied to the noisy reading (a calibration, a quantiser): the signal
        chain is ``transform(output(x) + noise)``.
    """

    def __init__(self, node: Node, plant: Plant, dst: Node | str, *,
                 network: Network | None = None, port: str = "meas",
                 name: str = "sensor", period_s: float | None = None,
                 offset_s: float = 0.0, triggers: Iterable[str] = (),
                 output: Any = None, noise: NoiseModel | dict | None = None,
                 transform: Callable[[np.ndarray], np.ndarray] | None = None,
                 priority: int = 0, deadline_s: float | None = None,
                 exec_time: ExecutionTime | float = 0.0, size_bits: int = 64) -> None:
        self.plant = plant
        self.output = as_output_map(output, plant.n_states)
        self.noise = as_noise(noise)
        self.transform = transform
        self._rng = node.sim.rng(f"sensor/{node.name}/{name}")
        self._dst, self._network, self._port = dst, network, port
        self._size_bits, self._priority = size_bits, priority
        segments = [Segment(self._sample, exec_time), Segment(self._send)]
        self.task = node.add_task(make_task(name, segments, period_s=period_s, offset_s=offset_s,
                                            triggers=triggers, priority=priority,
                                            deadline_s=deadline_s))
        self.samples = 0

    def _sample(self, job: Job) -> None:
        y = np.asarray(self.output(self.plant.state), dtype=float)
        if self.noise is not None:
            y = y + self.noise.sample(self._rng)
        if self.transform is not None:
            y = np.asarray(self.transform(y), dtype=float)
        sim = job.node.sim
        job.data["measurement"] = Measurement(y, sim.now, self.task.source, self.samples)
        sim.record("sample", self.task.source, index=self.samples, y=y.tolist())
        self.samples += 1

    def _send(self, job: Job) -> None:
        deliver(job.node, self._network, self._dst, self._port,
                job.data["measurement"], self._size_bits, self._priority)
