"""Nodes: computers with one CPU, a scheduler, a clock and mailboxes.

The CPU contract between a node and its tasks (TrueTime's kernel block):

1. a task calls :meth:`Node.submit` with a job that has become ready (its
   task has no earlier unfinished job), numbered by :meth:`Node.next_job_seq`;
2. the node runs the most urgent ready job: interrupt handlers
   (:class:`~netsim.core.handlers.Handler`) before every task, by their own
   priority, then tasks by the scheduler's key, lowered to a key inherited
   through a monitor (:mod:`.monitors`) when that is more urgent;
3. when a segment starts the node calls the task's
   :meth:`~netsim.core.tasks.Task.run_segment` (the code, in zero simulated
   time, returning the segment's execution time, negative to end the job),
   and runs the segment :attr:`Node.next_segment` of the job next; after
   the last, :meth:`~netsim.core.tasks.Task.job_finished`, which hands back
   the task's next queued job;
4. a job's own code may block it (:meth:`Node.block`: it leaves the ready
   jobs when the code returns, and the CPU goes to the next) until
   :meth:`Node.wake`; any code may end a job with :meth:`Node.kill`; any
   change of what decides the order (a priority, a deadline) is followed by
   :meth:`Node.reschedule`;
5. the CPU does ``speed`` seconds of work per second (TrueTime's
   ``cpuscaling``), and every task job costs ``context_switch_s`` of work
   when it starts and again when it ends (before its finish), preemptibly,
   so each job's demand is its execution time plus two switches, as in the
   textbook analysis (:mod:`.analysis`);
6. a task asks :meth:`Node.finishes_within` whether a job is about to end
   (deadline checks forgive float round-off).

Why this module is long: the dispatch loop and the primitives that change
what it may run (block, wake, kill, reschedule, speed, budgets) share the
CPU's private state (the ready jobs, the running job and its start, the
token that voids stale segment ends); split, that state would be public.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..errors import ConfigurationError, SimulationError
from .clock import Clock
from .kernel import Phase, Simulation
from .mailbox import Fifo, Mailbox, Register
from .scheduling import Scheduler, as_scheduler

if TYPE_CHECKING:
    from .battery import Battery
    from .jobs import Job
    from .servers import Server
    from .tasks import Task
    from .timers import Timer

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
    context_switch_s : float
        CPU work of a context switch, charged twice to every task job (at
        its start and at its end; ``ttInitKernel``'s overhead).
    speed : float
        Work done per simulated second (``ttSetKernelParameter('cpuscaling')``);
        :meth:`set_speed` changes it while running.

    Attributes
    ----------
    number : int
        1 for the simulation's first node, 2 for the next, ... (TrueTime's
        node numbers): the default network priority of what it sends.
    """

    def __init__(self, sim: Simulation, name: str,
                 scheduler: Scheduler | str = "fixed_priority",
                 clock: Clock | None = None, context_switch_s: float = 0.0,
                 speed: float = 1.0) -> None:
        if not 0 <= context_switch_s < math.inf:
            raise ConfigurationError(f"node {name!r}: context_switch_s must be >= 0 and "
                                     f"finite, got {context_switch_s}")
        _check_speed(name, speed)
        self.sim = sim
        self.name = name
        self.number = 1 + sum(isinstance(c, Node) for c in sim.components.values())
        self.scheduler = as_scheduler(scheduler)
        self.clock = clock or Clock()
        self.context_switch_s = float(context_switch_s)
        self.speed = float(speed)
        self.tasks: dict[str, Task] = {}
        self.mailboxes: dict[str, Mailbox] = {}
        self.timers: dict[str, "Timer"] = {}
        self.trigger_handlers: dict[str, list[Any]] = {}
        self.servers: dict[str, "Server"] = {}
        self._key = self.scheduler.key
        # plain scheduler keys until a handler or a monitor needs ranks
        self._plain = True
        self._ready: list["Job"] = []
        self._running: "Job | None" = None
        self._in_code: "Job | None" = None
        self._speed = self.speed
        self._run_start = 0.0
        self._token = 0
        self._seq = 0
        self._dispatching = False
        self._again = False
        #: False once the node has stopped (its battery ran out): see :meth:`stop`.
        self.alive = True
        self.battery: "Battery | None" = None
        sim.add(name, self)

    # -- set-up -----------------------------------------------------------
    def add_task(self, task: "Task") -> "Task":
        """Put ``task`` on this node (periodic tasks start releasing)."""
        if task.name in self.tasks:
            raise ConfigurationError(f"node {self.name!r} already has a task {task.name!r}")
        self.tasks[task.name] = task
        if task.is_handler:
            self._plain = False
        task.attach(self)
        return task

    def attach_trigger_handler(self, trigger: str, handler: "Task") -> None:
        """Invoke ``handler`` on every :meth:`external_trigger` of ``trigger``
        (``ttAttachTriggerHandler``); it must be on this node."""
        self._own(handler)
        self.trigger_handlers.setdefault(trigger, []).append(handler)

    def attach_network_handler(self, port: str, handler: "Task") -> None:
        """Invoke ``handler`` (a handler or an event task of this node) on
        every packet accepted by mailbox ``port`` (``ttAttachNetworkHandler``);
        the packet is its job's message."""
        self._own(handler)
        self.mailbox(port).subscribe(handler)

    def external_trigger(self, trigger: str, value: Any = None) -> None:
        """An external interrupt on ``trigger`` now: its handlers are invoked
        with ``value`` as their message (call it in ``Phase.TIMER`` to keep the
        documented order)."""
        for handler in self.trigger_handlers.get(trigger, ()):
            handler.trigger(value)

    def _own(self, task: "Task") -> None:
        if self.tasks.get(task.name) is not task:
            raise ConfigurationError(f"node {self.name!r}: {task.name!r} is not one of its "
                                     "tasks (add it with add_task first)")

    def use_ranks(self) -> None:
        """Rank jobs with handlers and inherited keys from now on (monitors
        call this; plain scheduler keys are a little faster)."""
        self._plain = False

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

    @property
    def current_job(self) -> "Job | None":
        """The job whose segment code is running now (TrueTime's
        ``ttCurrentTask``), or None outside segment code."""
        return self._in_code

    # -- CPU ----------------------------------------------------------------
    def next_job_seq(self) -> int:
        """A new job's creation number on this node (the schedulers' last tie-breaker)."""
        self._seq += 1
        return self._seq

    def rank(self, job: "Job") -> tuple[Any, ...]:
        """The order of ready jobs (smallest runs): handlers by priority
        first, then tasks by the scheduler's key or the key they inherited."""
        task = job.task
        if task.is_handler:
            return (0, task.priority, job.ready_s, job.seq)
        key = self._key(job)
        inherited = job.inherited
        if inherited is not None and inherited < key:
            key = inherited
        return (1, key)

    def task_key(self, job: "Job") -> tuple[Any, ...]:
        """A task job's effective scheduling key (the scheduler's, or one
        inherited through a monitor if more urgent): what monitors compare."""
        key = self._key(job)
        inherited = job.inherited
        return inherited if inherited is not None and inherited < key else key

    def submit(self, job: "Job") -> None:
        """A job becomes ready (its task has no earlier unfinished job)."""
        self._ready.append(job)
        self._dispatch()

    def reschedule(self) -> None:
        """Decide again which job runs (a priority or deadline changed)."""
        self._dispatch()

    def set_speed(self, speed: float) -> None:
        """Change the CPU speed now (``ttSetKernelParameter('cpuscaling', ...)``):
        work done so far is counted at the old speed, the rest at the new."""
        _check_speed(self.name, speed)
        self.speed = float(speed)
        self._dispatch()

    def block(self, job: "Job", on: Any) -> None:
        """``job`` waits on ``on`` (a wait queue, or "sleep"): it leaves the
        ready jobs when its segment code returns. Only a task job's own code
        can block it."""
        if self._in_code is not job:
            raise SimulationError(f"{job!r} can only block from its own segment code")
        if job.task.is_handler:
            raise SimulationError(f"{job.task.source}: an interrupt handler cannot block")
        job.blocked = on

    def suspend(self, job: "Job", on: Any) -> None:
        """Take ``job`` out of the ready jobs until :meth:`wake` (a server
        throttling it); ``on`` must have a ``cancel(job)`` for kills."""
        if job in self._ready:
            self._ready.remove(job)
        job.blocked = on
        job.waiting = True
        self.sim.record("block", job.task.source, job=job.index,
                        on=getattr(on, "source", on))

    def ready_jobs(self) -> list["Job"]:
        """The ready jobs (the running one included), in no particular order."""
        return list(self._ready)

    def wake(self, job: "Job") -> None:
        """``job`` stops waiting and is ready again."""
        if job.finished:
            return
        job.blocked = None
        if job.waiting:
            job.waiting = False
            self.sim.record("wake", job.task.source, job=job.index)
            self._ready.append(job)
            self._dispatch()

    def kill(self, job: "Job") -> None:
        """End ``job`` now, wherever it is (``ttKillJob``): it leaves the
        ready jobs or what it waits on, gives back the monitors it holds, and
        its task's next queued job becomes ready."""
        if job.finished:
            return
        job.finished = True
        job.killed = True
        job.finish_s = self.sim.now
        if job in self._ready:
            self._ready.remove(job)
        on = job.blocked
        job.blocked = None
        job.waiting = False
        if on is not None and on != "sleep":
            on.cancel(job)
        for monitor in reversed(list(job.held)):
            monitor.exit(job)
        self.sim.record("kill", job.task.source, job=job.index)
        nxt = job.task.job_killed(job)
        if nxt is not None:
            self._ready.append(nxt)
        self._dispatch()

    def stop(self) -> None:
        """The node stops for good (its battery is empty): the CPU work so far
        is accounted, every ready job is killed, and no job runs again."""
        if not self.alive:
            return
        self._dispatch()
        self.alive = False
        self.sim.record("node_stopped", self.name)
        while self._ready:              # killing one readies its task's next: kill it too
            self.kill(self._ready[0])
        self._running = None
        self._token += 1

    def finishes_within(self, job: "Job", slack_s: float) -> bool:
        """Whether ``job`` is running its last piece of work and ends within
        ``slack_s`` (of simulated time)."""
        if job is not self._running or job.next_segment < len(job.task.segments):
            return False
        if self.context_switch_s > 0 and not job.task.is_handler and not job.switched_out:
            return False
        left = job.remaining_s / self._speed - (self.sim.now - self._run_start)
        return left <= slack_s

    def _on_segment_end(self, token: int) -> None:
        if token != self._token:
            return  # the job was preempted since this end was scheduled
        self._running.remaining_s = 0.0  # type: ignore[union-attr]
        self._dispatch()

    def _on_server_budget(self, token: int) -> None:
        if token != self._token:
            return  # the job left the CPU since; the server was charged then
        self._account()
        server = self._running.task.server  # type: ignore[union-attr]
        if server.budget_left_s <= _EPS_S:
            server.exhausted()
        self._dispatch()

    def _account(self) -> None:
        """Charge the running job (and its server) with the CPU time since it
        was last charged."""
        run = self._running
        if run is not None:
            now = self.sim.now
            elapsed = now - self._run_start
            work = elapsed * self._speed
            run.remaining_s -= work
            run.budget_s -= work
            run.exec_s += elapsed
            server = run.task.server
            if server is not None:
                server.charge(elapsed)
            if self.battery is not None:
                self.battery.cpu_ran(elapsed)
            self._run_start = now

    def _on_budget_end(self, token: int) -> None:
        if token != self._token:
            return  # the job left the CPU since; its budget was counted then
        job = self._running
        left = job.budget_s - (self.sim.now - self._run_start) * self._speed  # type: ignore
        if left <= _EPS_S and not job.finished and not job.overran:  # type: ignore
            job.overran = True  # type: ignore[union-attr]
            job.task.wcet_overrun(job)  # type: ignore[union-attr]

    def _dispatch(self) -> None:
        """Account the running job's progress, pick the most urgent ready job,
        run segment code that is due, and schedule the next segment end."""
        if self._dispatching:
            # Segment code released, woke or killed a job: decide again after it.
            self._again = True
            return
        if not self.alive:
            return
        self._dispatching = True
        sim = self.sim
        now = sim.now
        record = sim.record
        switch_s = self.context_switch_s
        try:
            self._account()
            run = self._running
            self._speed = self.speed
            ready = self._ready
            pick = self._key if self._plain else self.rank
            while True:
                self._again = False
                if not ready or not self.alive:
                    run = None
                    break
                best = ready[0] if len(ready) == 1 else min(ready, key=pick)
                if (best is not run and run is not None and not run.task.preemptible
                        and not run.finished and not run.waiting):
                    best = run   # ttNonPreemptible: it keeps the CPU until it ends or blocks
                server = best.task.server
                if server is not None and best is not run:
                    admitted = server.admit(best)
                    if admitted is not True:
                        continue  # suspended by its server, or its deadline moved
                if best is not run:
                    if run is not None and not run.finished and not run.waiting:
                        record("preempt", run.task.source, job=run.index,
                               by=best.task.source)
                    if best.started:
                        record("resume", best.task.source, job=best.index)
                    run = best
                task = best.task
                n_segments = len(task.segments)
                if not best.segment_started:
                    best.segment_started = True
                    if not best.started:
                        best.started = True
                        best.start_s = now
                        record("start", task.source, job=best.index)
                        if switch_s > 0 and not task.is_handler:
                            # switching in: the first segment starts after it
                            best.segment = -1
                            best.next_segment = 0
                            best.remaining_s = switch_s
                            continue
                    self._in_code = best
                    try:
                        exec_s = task.run_segment(best)
                    finally:
                        self._in_code = None
                    if best.finished:
                        continue  # its code killed it
                    if exec_s < 0:
                        best.next_segment = n_segments   # FINISHED: no more segments
                        exec_s = 0.0
                    best.remaining_s = exec_s
                    if best.blocked is not None:
                        ready.remove(best)
                        best.waiting = True
                        record("block", task.source, job=best.index,
                               on=getattr(best.blocked, "source", best.blocked))
                        run = None
                        continue
                    if self._again:
                        continue
                if best.remaining_s <= _EPS_S:
                    nxt = best.next_segment
                    if nxt < n_segments:
                        best.segment = nxt
                        best.segment_started = False
                        continue
                    if switch_s > 0 and not task.is_handler and not best.switched_out:
                        best.switched_out = True     # switching out, then done
                        best.segment = n_segments
                        best.remaining_s = switch_s
                        continue
                    best.finished = True
                    best.finish_s = now
                    ready.remove(best)
                    run = None
                    record("finish", task.source, job=best.index,
                           response_s=now - best.release_s,
                           release_latency_s=best.ready_s - best.release_s,
                           start_latency_s=best.start_s - best.release_s,
                           exec_s=best.exec_s)
                    for monitor in reversed(list(best.held)):
                        monitor.exit(best)    # a job may not end inside a monitor
                    nxt_job = task.job_finished(best)
                    if nxt_job is not None:
                        ready.append(nxt_job)
                    continue
                break
            self._running = run
            self._token += 1
            if run is not None:
                self._run_start = now
                speed = self._speed
                sim.call_in(run.remaining_s / speed, Phase.COMPLETE, self._on_segment_end,
                            self._token)
                if run.budget_s != math.inf and not run.overran:
                    sim.call_in(max(run.budget_s, 0.0) / speed, Phase.DEADLINE,
                                self._on_budget_end, self._token)
                server = run.task.server
                if server is not None and server.budget_left_s != math.inf:
                    sim.call_in(max(server.budget_left_s, 0.0), Phase.DEADLINE,
                                self._on_server_budget, self._token)
            if self.battery is not None:
                self.battery.cpu_busy(run is not None)
        finally:
            self._dispatching = False

    def __repr__(self) -> str:
        return f"Node({self.name!r}, {type(self.scheduler).__name__})"


def _check_speed(name: str, speed: float) -> None:
    if not 0 < speed < math.inf:
        raise ConfigurationError(f"node {name!r}: speed must be positive and finite, got {speed}")
