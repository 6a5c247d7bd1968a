"""Actuator tasks: apply received inputs to a plant, held until the next."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..core.exectime import ExecutionTime
from ..core.messages import unwrap
from ..core.node import Node
from ..core.tasks import EventTask, Job, Segment
from ..plants.base import Plant


class Actuator:
    """An event-triggered task on ``node`` that applies each input posted to
    its mailbox ``port`` to ``plant`` (zero-order hold), after ``exec_time``.

    Parameters
    ----------
    channels : index, optional
        Which plant inputs it drives (all by default).
    drop_stale : bool
        Ignore inputs sent before one already applied (reordered packets).
    """

    def __init__(self, node: Node, plant: Plant, *, port: str = "u",
                 name: str = "actuator", channels: Any = None,
                 priority: int = 0, exec_time: ExecutionTime | float = 0.0,
                 drop_stale: bool = True) -> None:
        self.plant = plant
        self.channels = channels
        node.mailbox(port, drop_stale=drop_stale)
        self.task = node.add_task(EventTask(
            name, [Segment(None, exec_time), Segment(self._apply)], [port], priority))
        self.applied = 0

    def _apply(self, job: Job) -> None:
        u = np.asarray(unwrap(job.message), dtype=float)
        self.plant.set_input(u, self.channels)
        self.applied += 1
        job.node.sim.record("actuate", self.task.source, plant=self.plant.name,
                            u=np.atleast_1d(u).tolist())
