"""Nodes: computers with one CPU, a scheduler, a clock and mailboxes."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .clock import Clock
from .kernel import Phase, Simulation
from .mailbox import Mailbox
from .scheduling import Scheduler, as_scheduler
from .tasks import Job, Task

if TYPE_CHECKING:
    from .networks import Network
    from .packets import Packet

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
        self._ready: list[Job] = []
        self._running: Job | None = None
        self._run_start = 0.0
        self._token = 0
        self._seq = 0
        self._dispatching = False
        self._again = False
        sim.add(name, self)

    # -- set-up -----------------------------------------------------------
    def add_task(self, task: Task) -> Task:
        """Put ``task`` on this node (periodic tasks start releasing)."""
        if task.name in self.tasks:
            raise ValueError(f"node {self.name!r} already has a task {task.name!r}")
        self.tasks[task.name] = task
        task._attach(self)
        return task

    def mailbox(self, name: str, capacity: int | None = None,
                drop_stale: bool | None = None) -> Mailbox:
        """The mailbox ``name``, created on first use.

        ``capacity`` and ``drop_stale`` configure it (on creation, or later).
        """
        box = self.mailboxes.get(name)
        if box is None:
            box = Mailbox(self.sim, f"{self.name}/{name}", capacity or 1, bool(drop_stale))
            self.mailboxes[name] = box
        else:
            if capacity is not None:
                box.capacity = capacity
            if drop_stale is not None:
                box.drop_stale = drop_stale
        return box

    def send(self, network: "Network", dst: "Node | str", port: str, payload: Any,
             size_bits: int = 0, priority: int = 0) -> "Packet":
        """Send ``payload`` over ``network`` to mailbox ``port`` of ``dst``."""
        return network.send(self, dst, port, payload, size_bits, priority)

    @property
    def running(self) -> Job | None:
        """The job on the CPU now, if any."""
        return self._running

    # -- CPU ----------------------------------------------------------------
    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def _submit(self, job: Job) -> None:
        """A job becomes ready (its task has no earlier unfinished job)."""
        self._ready.append(job)
        self._dispatch()

    def _ends_within(self, job: Job, slack_s: float) -> bool:
        """Whether ``job`` is running its last segment and ends within ``slack_s``."""
        if job is not self._running or job.segment != len(job.task.segments) - 1:
            return False
        left = job.remaining_s - (self.sim.env._now - self._run_start)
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
        now = sim.env._now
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
                    best.remaining_s = best.task._run_segment_code(best)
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
                        nxt = best.task._job_finished(best)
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
