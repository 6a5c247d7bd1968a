"""Wait queues: what a job can block on, and the order it is woken in.

Monitors, events, semaphores and the blocking operations of mailboxes are
wait queues. A job blocks only from its own segment code (TrueTime's
blocking primitives are task primitives): it gives up the CPU when the code
returns, and when it is woken it first runs what is left of that segment's
execution time, then its next segment, as in TrueTime. So a blocking call
belongs in a segment of its own, with no time.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

if TYPE_CHECKING:
    from .jobs import Job

__all__ = ["WaitQueue"]


class WaitQueue:
    """Base of everything a job can wait on.

    Contract of a subclass:

    1. its own primitive (``enter``, ``take``, ``wait``, ``fetch``, ...)
       decides whether the calling job must wait, and if so calls
       :meth:`_wait` from that job's segment code;
    2. it wakes waiting jobs with :meth:`_pop` and its node's ``wake``, in
       queue order: by the node's effective scheduling key at the time of
       waking when :attr:`by_priority` (monitors and events, as TrueTime
       sorts them with its priority function), in arrival order otherwise
       (semaphores and mailboxes, TrueTime's FIFO queues);
    3. :meth:`cancel` forgets a waiting job (a killed job), and a subclass
       that keeps more per waiter overrides it and calls the base;
    4. :attr:`source` (``node/name``) names it in ``block`` trace records.
    """

    #: Wake in priority order (True) or first come, first served (False).
    by_priority: ClassVar[bool] = False

    def __init__(self, source: str) -> None:
        self.source = source
        self._waiting: list["Job"] = []

    @property
    def waiting(self) -> tuple["Job", ...]:
        """The jobs waiting, in arrival order."""
        return tuple(self._waiting)

    def _wait(self, job: "Job") -> None:
        job.node.block(job, self)
        self._waiting.append(job)

    def _pop(self) -> "Job | None":
        """Take the next job to wake out of the queue (None if empty)."""
        waiting = self._waiting
        if not waiting:
            return None
        if self.by_priority and len(waiting) > 1:
            job = min(waiting, key=lambda j: (j.node.task_key(j), j.seq))
        else:
            job = waiting[0]
        waiting.remove(job)
        return job

    def cancel(self, job: "Job") -> None:
        """Forget ``job``, which no longer waits."""
        if job in self._waiting:
            self._waiting.remove(job)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.source!r}, {len(self._waiting)} waiting)"
