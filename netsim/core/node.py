"""Nodes: computers with one or more CPUs, a scheduler, a clock and mailboxes.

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
   (deadline checks forgive float round-off);
7. a node with ``cpus`` > 1 (``ttSetNumberOfCPUs``) runs the ``cpus`` most
   urgent ready jobs at once, each job on one CPU at a time: a task pinned
   to a CPU (:attr:`~netsim.core.tasks.Task.cpu`, ``ttSetCPUAffinity``)
   runs only there, an unpinned one on any CPU (global scheduling), so
   pinning every task is partitioned scheduling. The choice is greedy in
   the order of item 2: a job gets a CPU if one it may use is left, a
   running job stays on its CPU when it keeps one, and a job that must move
   to another CPU (a pinned job took its own) is traced as ``migrate``.

Why this module is long: the dispatch loop and the primitives that change
what it may run (block, wake, kill, reschedule, speed, budgets) share the
CPU's private state (the ready jobs, the running job and its start, the
token that voids stale segment ends); split, that state would be public.
"""
from __future__ import annotations

import math
from bisect import insort
from operator import attrgetter
from typing import TYPE_CHECKING, Any

from ..errors import ConfigurationError, SimulationError
from .clock import Clock
from .kernel import Phase, Simulation
from .mailbox import Fifo, Mailbox, Register
from .scheduling import Scheduler, as_scheduler
from .trace import FINISH_FIELDS as _FINISH, JOB_CPU_FIELDS as _JOB_CPU, JOB_FIELDS as _JOB

if TYPE_CHECKING:
    from .battery import Battery
    from .jobs import Job
    from .servers import Server
    from .tasks import Task
    from .timers import Timer

#: Remaining execution below this is treated as done (float round-off).
_EPS_S = 1e-12

_KEY = attrgetter("key")

# Phase members as module constants: looking one up on the enum goes through
# EnumType.__getattr__'s slow attribute hook (~0.15 us), for every job or message.
_COMPLETE, _DEADLINE = Phase.COMPLETE, Phase.DEADLINE


class Node:
    """A computer with preemptive CPUs (TrueTime's kernel block).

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
    cpus : int
        Number of CPUs (``ttSetNumberOfCPUs``), which share the ready jobs
        (item 7 of the module's contract).

    Attributes
    ----------
    number : int
        1 for the simulation's first node, 2 for the next, ... (TrueTime's
        node numbers): the default network priority of what it sends.
    """

    def __init__(self, sim: Simulation, name: str,
                 scheduler: Scheduler | str = "fixed_priority",
                 clock: Clock | None = None, context_switch_s: float = 0.0,
                 speed: float = 1.0, cpus: int = 1) -> None:
        if isinstance(cpus, bool) or not isinstance(cpus, int) or not 1 <= cpus <= 64:
            raise ConfigurationError(f"node {name!r}: cpus must be an integer from 1 to 64 "
                                     f"(TrueTime's limit), got {cpus!r}")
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
        self.cpus = cpus
        self.tasks: dict[str, Task] = {}
        self.mailboxes: dict[str, Mailbox] = {}
        self.timers: dict[str, "Timer"] = {}
        self.trigger_handlers: dict[str, list[Any]] = {}
        self.servers: dict[str, "Server"] = {}
        self._key = self.scheduler.key
        # plain scheduler keys until a handler or a monitor needs ranks
        self._plain = True
        # whether the ready jobs are kept sorted (_sorted), kept as a flag: it is
        # read for every job, and changes only when _plain or the servers do
        self._in_order = True
        self._ready: list["Job"] = []
        # the job on each CPU (None: idle) as the last dispatch left it
        self._runs: list["Job | None"] = [None] * cpus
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
        if task.cpu is not None and task.cpu >= self.cpus:
            raise ConfigurationError(f"node {self.name!r} has {self.cpus} CPU(s): task "
                                     f"{task.name!r} cannot be pinned to cpu {task.cpu} "
                                     f"(0 to {self.cpus - 1})")
        self.tasks[task.name] = task
        if task.is_handler:
            self._plain = False
            self._in_order = self._sorted()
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
        self._in_order = self._sorted()

    def add_server(self, server: "Server") -> None:
        """Register ``server`` under its name (:class:`~netsim.core.servers.Server`
        does, on construction)."""
        if server.name in self.servers:
            raise ConfigurationError(f"node {self.name!r} already has a server "
                                     f"{server.name!r}")
        self.servers[server.name] = server
        self._in_order = self._sorted()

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
        """The job on the (first) CPU now, if any."""
        return self._runs[0]

    @property
    def running_jobs(self) -> tuple["Job | None", ...]:
        """The job on each CPU now (None: idle), by CPU number from 0."""
        return tuple(self._runs)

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
        self._make_ready(job)
        self._dispatch()

    def reschedule(self) -> None:
        """Decide again which job runs (a priority or deadline changed)."""
        if self._in_order:
            key = self._key
            for job in self._ready:
                job.key = key(job)
            self._ready.sort(key=_KEY)
        self._dispatch()

    def _sorted(self) -> bool:
        """Whether the ready jobs are kept sorted by a key cached on each job:
        when only :meth:`reschedule` can change keys (no handler, monitor or
        bandwidth server on the node, whose keys move by themselves)."""
        return self._plain and not self.servers

    def _make_ready(self, job: "Job") -> None:
        if self._in_order:
            job.key = self._key(job)
            insort(self._ready, job, key=_KEY)
        else:
            self._ready.append(job)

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
            self._make_ready(job)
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
            self._make_ready(nxt)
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
        self._runs = [None] * self.cpus
        self._token += 1

    def finishes_within(self, job: "Job", slack_s: float) -> bool:
        """Whether ``job`` is running its last piece of work and ends within
        ``slack_s`` (of simulated time)."""
        if job not in self._runs or job.next_segment < len(job.task.segments):
            return False
        if self.context_switch_s > 0 and not job.task.is_handler and not job.switched_out:
            return False
        left = job.remaining_s / self._speed - (self.sim.now - self._run_start)
        return left <= slack_s

    def _on_segment_end(self, token: int, cpu: int) -> None:
        if token != self._token:
            return  # the job was preempted since this end was scheduled
        self._runs[cpu].remaining_s = 0.0  # type: ignore[union-attr]
        self._dispatch()

    def _on_server_budget(self, token: int, cpu: int) -> None:
        if token != self._token:
            return  # the job left the CPU since; the server was charged then
        self._account()
        server = self._runs[cpu].task.server  # type: ignore[union-attr]
        if server.budget_left_s <= _EPS_S:
            server.exhausted()
        self._dispatch()

    def _account(self) -> None:
        """Charge the running jobs (and their servers) with the CPU time since
        they were last charged."""
        now = self.sim.now
        elapsed = now - self._run_start
        self._run_start = now
        if elapsed <= 0.0:
            return
        work = elapsed * self._speed
        for run in self._runs:
            if run is not None:
                run.remaining_s -= work
                run.budget_s -= work
                run.exec_s += elapsed
                server = run.task.server
                if server is not None:
                    server.charge(elapsed)
                if self.battery is not None:
                    self.battery.cpu_ran(elapsed)

    def _on_budget_end(self, token: int, cpu: int) -> None:
        if token != self._token:
            return  # the job left the CPU since; its budget was counted then
        job = self._runs[cpu]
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
        trace = sim.trace
        tracing = trace.enabled
        switch_s = self.context_switch_s
        try:
            if now != self._run_start:
                self._account()         # (no time since the last charge: nothing to charge)
            self._speed = self.speed
            runs = self._runs
            ready = self._ready
            single = self.cpus == 1
            while True:
                self._again = False
                if not ready or not self.alive:
                    runs[:] = [None] * len(runs)
                    break
                # segment code may have added a handler or a server since
                in_order = self._in_order
                pick = self._key if self._plain else self.rank
                if single:
                    run = runs[0]
                    best = ready[0] if in_order or len(ready) == 1 else min(ready, key=pick)
                    if (best is not run and run is not None and not run.task.preemptible
                            and not run.finished and not run.waiting):
                        best = run   # ttNonPreemptible: it keeps the CPU until it ends or blocks
                    server = best.task.server
                    if server is not None and best is not run:
                        if server.admit(best) is not True:
                            continue  # suspended by its server, or its deadline moved
                    if best is not run:
                        if tracing:
                            if run is not None and not run.finished and not run.waiting:
                                trace.record(now, "preempt", run.task.source,
                                             {"job": run.index, "by": best.task.source})
                            if best.started:
                                trace.add_row((now, "resume", best.task.source, _JOB,
                                               best.index))
                        runs[0] = best
                    chosen: list["Job | None"] | tuple["Job", ...] = (best,)
                else:
                    chosen = self._choose(pick, in_order)
                    if not self._admit(chosen):
                        continue  # a job was suspended by its server, or its deadline moved
                    self._switch(chosen)
                restart = False
                for cpu, best in enumerate(chosen):
                    if best is None:
                        continue
                    task = best.task
                    n_segments = len(task.segments)
                    if not best.segment_started:
                        best.segment_started = True
                        if not best.started:
                            best.started = True
                            best.start_s = now
                            if tracing:
                                trace.add_row((now, "start", task.source, _JOB, best.index)
                                              if single else (now, "start", task.source,
                                                              _JOB_CPU, best.index, cpu))
                            if switch_s > 0 and not task.is_handler:
                                # switching in: the first segment starts after it
                                best.segment = -1
                                best.next_segment = 0
                                best.remaining_s = switch_s
                                restart = True
                                break
                        self._in_code = best
                        try:
                            exec_s = task.run_segment(best)
                        finally:
                            self._in_code = None
                        if best.finished:
                            runs[cpu] = None
                            restart = True  # its code killed it
                            break
                        if exec_s < 0:
                            best.next_segment = n_segments   # FINISHED: no more segments
                            exec_s = 0.0
                        best.remaining_s = exec_s
                        if best.blocked is not None:
                            ready.remove(best)
                            best.waiting = True
                            if tracing:
                                trace.record(now, "block", task.source, {
                                    "job": best.index,
                                    "on": getattr(best.blocked, "source", best.blocked)})
                            runs[cpu] = None
                            restart = True
                            break
                        if self._again:
                            restart = True
                            break
                    if best.remaining_s <= _EPS_S:
                        restart = True
                        nxt = best.next_segment
                        if nxt < n_segments:
                            best.segment = nxt
                            best.segment_started = False
                            break
                        if switch_s > 0 and not task.is_handler and not best.switched_out:
                            best.switched_out = True     # switching out, then done
                            best.segment = n_segments
                            best.remaining_s = switch_s
                            break
                        best.finished = True
                        best.finish_s = now
                        ready.remove(best)
                        runs[cpu] = None
                        if tracing:
                            release_s = best.release_s
                            trace.add_row((now, "finish", task.source, _FINISH, best.index,
                                           now - release_s, best.ready_s - release_s,
                                           best.start_s - release_s, best.exec_s))
                        if best.held:
                            for monitor in reversed(list(best.held)):
                                monitor.exit(best)    # a job may not end inside a monitor
                        nxt_job = task.job_finished(best)
                        if nxt_job is not None:
                            self._make_ready(nxt_job)
                        break
                if not restart:
                    break
            self._token += 1
            token = self._token
            speed = self._speed
            busy = 0
            for cpu, run in enumerate(runs):
                if run is None:
                    continue
                busy += 1
                sim.call_in(run.remaining_s / speed, _COMPLETE, self._on_segment_end,
                            token, cpu)
                if run.budget_s != math.inf and not run.overran:
                    sim.call_in(max(run.budget_s, 0.0) / speed, _DEADLINE,
                                self._on_budget_end, token, cpu)
                server = run.task.server
                if server is not None and server.budget_left_s != math.inf:
                    sim.call_in(max(server.budget_left_s, 0.0), _DEADLINE,
                                self._on_server_budget, token, cpu)
            if self.battery is not None:
                self.battery.cpu_busy(busy)
        finally:
            self._dispatching = False

    # -- several CPUs (item 7 of the contract) --------------------------------
    def _choose(self, pick: Any, in_order: bool) -> list["Job | None"]:
        """The job each CPU runs: greedy in ``pick`` order, pinned jobs on
        their own CPU, running jobs kept where they are when they may stay."""
        m = self.cpus
        runs = self._runs
        chosen: list["Job | None"] = [None] * m
        taken = 0
        for cpu, run in enumerate(runs):
            if (run is not None and not run.task.preemptible and not run.finished
                    and not run.waiting):
                chosen[cpu] = run   # ttNonPreemptible: it keeps its CPU
                taken += 1
        floating: list["Job"] = []
        for job in (self._ready if in_order else sorted(self._ready, key=pick)):
            if taken == m:
                break
            if not job.task.preemptible and job in chosen:
                continue
            cpu = job.task.cpu
            if cpu is None:
                floating.append(job)
                taken += 1
            elif chosen[cpu] is None:
                chosen[cpu] = job
                taken += 1
        moving = []
        for job in floating:
            cpu = runs.index(job) if job in runs else -1
            if cpu >= 0 and chosen[cpu] is None:
                chosen[cpu] = job          # it stays where it runs
            else:
                moving.append(job)
        if moving:
            free = [cpu for cpu in range(m) if chosen[cpu] is None]
            for job, cpu in zip(moving, free):
                chosen[cpu] = job
        return chosen

    def _admit(self, chosen: list["Job | None"]) -> bool:
        """Ask the servers of jobs about to get a CPU; False if one said no."""
        runs = self._runs
        for job in chosen:
            if job is not None and job.task.server is not None and job not in runs:
                if job.task.server.admit(job) is not True:
                    return False
        return True

    def _switch(self, chosen: list["Job | None"]) -> None:
        """Trace what changes between the CPUs' jobs and ``chosen``, and make
        ``chosen`` the running jobs."""
        record = self.sim.record
        runs = self._runs
        for cpu, run in enumerate(runs):
            if (run is not None and run not in chosen and not run.finished
                    and not run.waiting):
                by = chosen[cpu]
                record("preempt", run.task.source, job=run.index, cpu=cpu,
                       by=None if by is None else by.task.source)
        for cpu, job in enumerate(chosen):
            if job is None or runs[cpu] is job:
                continue
            if job in runs:
                record("migrate", job.task.source, job=job.index, cpu=cpu,
                       from_cpu=runs.index(job))
            elif job.started:
                record("resume", job.task.source, job=job.index, cpu=cpu)
        runs[:] = chosen

    def __repr__(self) -> str:
        return f"Node({self.name!r}, {type(self.scheduler).__name__})"


def _check_speed(name: str, speed: float) -> None:
    if not 0 < speed < math.inf:
        raise ConfigurationError(f"node {name!r}: speed must be positive and finite, got {speed}")
