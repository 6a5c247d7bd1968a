"""CPU scheduling policies of a node: fixed priority, deadline monotonic, EDF.

A policy is a key function on ready jobs: the job with the smallest key runs.
All policies are preemptive, as in TrueTime's kernel block. Ties go to the job
released first, then to the one created first, so schedules are deterministic.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

from .analysis import response_time_analysis
from .registry import Registry

__all__ = ["DeadlineMonotonic", "EarliestDeadlineFirst", "FixedPriority", "Scheduler",
           "as_scheduler", "response_time_analysis", "scheduler_registry"]

if TYPE_CHECKING:
    from .tasks import Job

scheduler_registry: Registry["Scheduler"] = Registry("scheduler")


class Scheduler(ABC):
    """A CPU scheduling policy of a node.

    Contract:

    1. ``key(job)`` returns a sort key of a ready job; the job with the
       smallest key runs, preemptively (a more urgent release takes the CPU
       at once);
    2. keys end in ``(job.release_s, job.seq)`` so that ties go to the job
       released first, then created first, and schedules are deterministic;
    3. a policy keeps no state of its own (the node asks it again at every
       dispatch) and is registered in :data:`scheduler_registry` under the
       name nodes and files use.
    """

    @abstractmethod
    def key(self, job: "Job") -> tuple[Any, ...]:
        """Sort key of a ready job."""


@scheduler_registry.register("fixed_priority")
class FixedPriority(Scheduler):
    """Preemptive fixed priority: smaller ``task.priority`` is more urgent."""

    def key(self, job: "Job") -> tuple[Any, ...]:
        # the attribute behind Task.priority: this runs for every ready job at
        # every dispatch, and a property call would double its cost
        return (job.task._priority, job.release_s, job.seq)


@scheduler_registry.register("deadline_monotonic")
class DeadlineMonotonic(Scheduler):
    """Fixed priority by relative deadline: the shortest deadline runs first."""

    def key(self, job: "Job") -> tuple[Any, ...]:
        return (job.task.deadline_s, job.task.priority, job.release_s, job.seq)


@scheduler_registry.register("edf")
class EarliestDeadlineFirst(Scheduler):
    """Earliest absolute deadline first; a job of a task attached to a
    bandwidth server (:mod:`.servers`) goes by the deadline its server gives it."""

    def key(self, job: "Job") -> tuple[Any, ...]:
        server = job.task.server
        deadline = job.deadline_abs_s if server is None else server.key_deadline(job)
        return (deadline, job.task.priority, job.release_s, job.seq)


def as_scheduler(value: "Scheduler | str") -> Scheduler:
    """A scheduler instance from an instance or a registry name."""
    if isinstance(value, Scheduler):
        return value
    return scheduler_registry.create(value)
