"""Nodes: computers with one CPU, a scheduler, a clock and mailboxes.

The CPU contract between a node and its tasks (TrueTime's kernel block):

1. a task calls :meth:`Node.submit` with a job that has become ready (its
   task has no earlier unfinished job), numbered by :meth:`Node.next_job_seq`;
2. the node runs the most urgent ready job: when a segment starts it calls
   the task's :meth:`~netsim.core.tasks.Task.run_segment` (the code, in zero
   simulated time, returning the segment's execution time), and when the
   last segment ends, :meth:`~netsim.core.tasks.Task.job_finished`, which
   hands back the task's next queued job;
3. a task asks :meth:`Node.finishes_within` whether a job is about to end
   (deadline checks forgive float round-off).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import ConfigurationError
from .clock import Clock
from .kernel import Phase, Simulation
from .mailbox import Fifo, Mailbox, Register
from .scheduling import Scheduler, as_scheduler

if TYPE_CHECKING:
    from .tasks import Job, Task

#: Remaining execution below this is treated as done (float round-off).
_EPS_S = 1e-12


class Node:
    """A computer with one preemptive CPU (TrueTime's kernel block).

    Parameters
    ----------
    sim : Simulation
    name : str
    scheduler : Scheduler or str
        ``"fixed_priority"`` (default), ``"deadline_monotonic"`` or ``"edf"``.
    clock : Clock, optional
        Local clock (offset and drift) that periodic tasks follow.
    """

    def __init__(self, sim: Simulation, name: str,
                 scheduler: Scheduler | str = "fixed_priority",
                 clock: Clock | None = None) -> None:
        self.sim = sim
        self.name = name
        self.scheduler = as_scheduler(scheduler)
        self.clock = clock or Clock()
        self.tasks: dict[str, Task] = {}
        self.mailboxes: dict[str, Mailbox] = {}
        self._key = self.scheduler.key
        self._ready: list["Job"] = []
        self._running: "Job | None" = None
        self._run_start = 0.0
        self._token = 0
        self._seq = 0
        self._dispatching = False
        self._again = False
        sim.add(name, self)

    # -- set-up -----------------------------------------------------------
    def add_task(self, task: "Task") -> "Task":
        """Put ``task`` on this node (periodic tasks start releasing)."""
        if task.name in self.tasks:
            raise ConfigurationError(f"node {self.name!r} already has a task {task.name!r}")
        self.tasks[task.name] = task
        task.attach(self)
        return task

    def mailbox(self, name: str, kind: type[Mailbox] | None = None, *,
                capacity: int | None = None, drop_stale: bool | None = None) -> Mailbox:
        """The mailbox ``name``, created on first use.

        Parameters
        ----------
        kind : Register or Fifo, optional
            Its class on creation (default :class:`Register`); asking for
            another kind of an existing mailbox is an error.
        capacity : int, optional
            A FIFO's capacity (on creation, or later).
        drop_stale : bool, optional
            Reject stale packets (on creation, or later).
        """
        box = self.mailboxes.get(name)
        if box is None:
            source = f"{self.name}/{name}"
            cls = kind or (Fifo if capacity is not None else Register)
            if cls is Fifo:
                box = Fifo(self.sim, source, bool(drop_stale), capacity or 64)
            elif capacity not in (None, 1):
                raise ConfigurationError(f"mailbox {source!r}: a {cls.kind} keeps one item, "
                                         f"capacity {capacity} needs a Fifo")
            else:
                box = cls(self.sim, source, bool(drop_stale))
            self.mailboxes[name] = box
            return box
        if kind is not None and not isinstance(box, kind):
            raise ConfigurationError(f"mailbox {box.source!r} is a {box.kind}, not a {kind.kind}")
        if capacity is not None:
            if not isinstance(box, Fifo):
                raise ConfigurationError(f"mailbox {box.source!r} is a {box.kind}: "
                                         "it has no capacity to set")
            box.capacity = capacity
        if drop_stale is not None:
            box.drop_stale = drop_stale
        return box

    @property
    def running(self) -> "Job | None":
        """The job on the CPU now, if any."""
        return self._running

    # -- CPU ----------------------------------------------------------------
    def next_job_seq(self) -> int:
        """A new job's creation number on this node (the schedulers' last tie-breaker)."""
        self._seq += 1
        return self._seq

    def submit(self, job: "Job") -> None:
        """A job becomes ready (its task has no earlier unfinished job)."""
        self._ready.append(job)
        self._dispatch()

    def finishes_within(self, job: "Job", slack_s: float) -> bool:
        """Whether ``job`` is running its last segment and ends within ``slack_s``."""
        if job is not self._running or job.segment != len(job.task.segments) - 1:
            return False
        left = job.remaining_s - (self.sim.now - self._run_start)
        return left <= slack_s

    def _on_segment_end(self, token: int) -> None:
        if token != self._token:
            return  # the job was preempted since this end was scheduled
        self._running.remaining_s = 0.0  # type: ignore[union-attr]
        self._dispatch()

    def _dispatch(self) -> None:
        """Account the running job's progress, pick the most urgent ready job,
        run segment code that is due, and schedule the next segment end."""
        if self._dispatching:
            # Segment code released a job on this node: decide again after it.
            self._again = True
            return
        self._dispatching = True
        sim = self.sim
        now = sim.now
        record = sim.record
        try:
            run = self._running
            if run is not None:
                run.remaining_s -= now - self._run_start
            ready = self._ready
            while True:
                self._again = False
                if not ready:
                    run = None
                    break
                best = ready[0] if len(ready) == 1 else min(ready, key=self._key)
                if best is not run:
                    if run is not None and not run.finished:
                        record("preempt", run.task.source, job=run.index,
                               by=best.task.source)
                    if best.started:
                        record("resume", best.task.source, job=best.index)
                    run = best
                if not best.segment_started:
                    if not best.started:
                        best.started = True
                        best.start_s = now
                        record("start", best.task.source, job=best.index)
                    best.segment_started = True
                    best.remaining_s = best.task.run_segment(best)
                    if self._again:
                        continue
                if best.remaining_s <= _EPS_S:
                    best.segment += 1
                    best.segment_started = False
                    if best.segment == len(best.task.segments):
                        best.finished = True
                        best.finish_s = now
                        ready.remove(best)
                        run = None
                        record("finish", best.task.source, job=best.index,
                               response_s=now - best.release_s)
                        nxt = best.task.job_finished(best)
                        if nxt is not None:
                            ready.append(nxt)
                    continue
                break
            self._running = run
            if run is not None:
                self._run_start = now
                self._token += 1
                sim.call_in(run.remaining_s, Phase.COMPLETE, self._on_segment_end,
                            self._token)
        finally:
            self._dispatching = False

    def __repr__(self) -> str:
        return f"Node({self.name!r}, {type(self.scheduler).__name__})"
