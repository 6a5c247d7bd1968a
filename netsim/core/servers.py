"""Bandwidth servers: the constant bandwidth server (``ttCreateCBS``,
``ttAttachCBS``, ``ttSetCBSParameters``) and the total bandwidth server
(``ttCreateTBS``, ``ttAttachTBS``), as in TrueTime's kernel.

A server gives the tasks attached to it a share of an EDF node's CPU. Its
jobs are ordered by a deadline the server assigns:

- a **CBS** (budget Q, period T) has one deadline ``d_s`` for all its jobs
  and a budget ``c_s`` charged with the CPU time they use. A job arriving
  at an idle server resets it (``d_s = now + T``, ``c_s = Q``) when
  ``c_s >= (d_s - now) Q / T``. When the budget is used up a *soft* CBS
  (TrueTime's default, type 0) postpones ``d_s`` by T and recharges; a
  *hard* CBS (type 1) suspends its jobs until ``d_s``, then recharges and
  moves ``d_s`` one period on. A job that takes the CPU after ``d_s`` has
  passed resets the server. Only EDF nodes read ``d_s``; the budget holds
  on any node. The budget counts simulated CPU time (not work: a slower
  CPU uses it up as fast).
- a **TBS** (utilisation U) gives each arriving job the deadline
  ``max(now, d_prev) + WCET / U``; the job's own absolute deadline becomes
  it (misses and deadline handlers follow it), and its task needs a finite
  ``wcet_s``.

Servers are named in :data:`server_registry` (``"cbs"``, ``"tbs"``).
"""
from __future__ import annotations

import math
from abc import ABC
from typing import TYPE_CHECKING

from ..errors import ConfigurationError
from .kernel import Phase
from .trace import on_ns_grid
from .registry import Registry

if TYPE_CHECKING:
    from .jobs import Job
    from .node import Node
    from .tasks import Task

__all__ = ["ConstantBandwidthServer", "Server", "TotalBandwidthServer", "server_registry"]

server_registry: Registry["Server"] = Registry("server")


class Server(ABC):
    """Base of bandwidth servers.

    Contract (the node and tasks call these; the defaults do nothing):

    1. :meth:`attach` puts a task of the server's node under the server
       (``task.server``); a task has at most one server;
    2. :meth:`arrival` is called at every release of a served job, before its
       deadline check is scheduled, so the server may set the job's absolute
       deadline; :meth:`departure` when the job finishes or is killed;
    3. :meth:`key_deadline` is the absolute deadline EDF orders a served job by;
    4. while a served job runs, the node :meth:`charge` s the server with the
       CPU time it used, and calls :meth:`exhausted` when
       :attr:`budget_left_s` (infinite: never) has run out;
    5. :meth:`admit` is asked when a served job takes the CPU: True runs it,
       False means the server suspended it (:meth:`Node.suspend`; it wakes it
       later), None that the server moved its deadline and the node must
       choose again;
    6. a suspended job that is killed is :meth:`cancel` led.
    """

    def __init__(self, node: "Node", name: str) -> None:
        self.node = node
        self.name = name
        self.source = f"{node.name}/{name}"
        self.tasks: list["Task"] = []
        node.add_server(self)

    def attach(self, task: "Task") -> None:
        """Serve ``task`` (``ttAttachCBS``, ``ttAttachTBS``)."""
        self.node._own(task)
        if task.is_handler:
            raise ConfigurationError(f"server {self.source!r}: {task.name!r} is a handler")
        if task.server is not None:
            raise ConfigurationError(f"task {task.source!r} already has server "
                                     f"{task.server.source!r}")
        task.server = self
        self.tasks.append(task)
        self.node.reschedule()

    budget_left_s: float = math.inf

    def arrival(self, job: "Job") -> None:
        """A served job was released."""

    def departure(self, job: "Job") -> None:
        """A served job finished or was killed."""

    def key_deadline(self, job: "Job") -> float:
        """The absolute deadline EDF orders ``job`` by."""
        return job.deadline_abs_s

    def charge(self, elapsed_s: float) -> None:
        """A served job used ``elapsed_s`` of CPU time."""

    def exhausted(self) -> None:
        """The budget has run out (only called when it is finite)."""

    def admit(self, job: "Job") -> bool | None:
        """May ``job`` take the CPU now (contract item 5)?"""
        return True

    def cancel(self, job: "Job") -> None:
        """A job this server suspended was killed."""


@server_registry.register("cbs")
class ConstantBandwidthServer(Server):
    """A constant bandwidth server (module docstring).

    Parameters
    ----------
    node : Node
    name : str
    budget_s, period_s : float
        Q and T: the server's share is Q / T.
    hard : bool
        A hard CBS (TrueTime's type 1) idles its jobs until the next period
        when the budget is used up; a soft one (default) postpones its
        deadline and goes on.

    Attributes
    ----------
    deadline_s : float
        The server deadline ``d_s``.
    budget_left_s : float
        The budget ``c_s``.
    periods, overruns : int
        How often it was reset or recharged, and how often its budget ran out.
    """

    def __init__(self, node: "Node", name: str, budget_s: float, period_s: float,
                 hard: bool = False) -> None:
        super().__init__(node, name)
        self.hard = bool(hard)
        self.set_parameters(budget_s, period_s)
        self.deadline_s = 0.0
        self.budget_left_s = 0.0
        self.periods = 0
        self.overruns = 0
        self._jobs = 0
        self._throttled = False
        self._suspended: list["Job"] = []

    def set_parameters(self, budget_s: float, period_s: float) -> None:
        """New Q and T (``ttSetCBSParameters``), used from the next reset on."""
        if not 0 < budget_s <= period_s < math.inf:
            raise ConfigurationError(f"server {self.source!r}: need 0 < budget <= period, "
                                     f"got {budget_s} and {period_s}")
        self.budget_s = float(budget_s)
        self.period_s = float(period_s)

    def _reset(self, now: float) -> None:
        self.deadline_s = on_ns_grid(now + self.period_s)
        self.budget_left_s = self.budget_s
        self.periods += 1

    def arrival(self, job: "Job") -> None:
        now = self.node.sim.now
        if self._jobs == 0 and not self._throttled and (
                self.budget_left_s * self.period_s
                >= (self.deadline_s - now) * self.budget_s):
            self._reset(now)
        self._jobs += 1

    def departure(self, job: "Job") -> None:
        self._jobs -= 1

    def key_deadline(self, job: "Job") -> float:
        return self.deadline_s

    def charge(self, elapsed_s: float) -> None:
        self.budget_left_s -= elapsed_s

    def exhausted(self) -> None:
        self.overruns += 1
        node = self.node
        node.sim.record("server_exhausted", self.source, deadline_s=self.deadline_s)
        if not self.hard:
            self.deadline_s = on_ns_grid(self.deadline_s + self.period_s)
            self.budget_left_s = self.budget_s
            return
        self._throttled = True
        wake_s = self.deadline_s
        self.deadline_s = on_ns_grid(self.deadline_s + self.period_s)
        for job in node.ready_jobs():
            if job.task.server is self:
                self._suspend(job)
        node.sim.call_at(wake_s, Phase.RELEASE, self._reactivate)

    def _suspend(self, job: "Job") -> None:
        self._suspended.append(job)
        self.node.suspend(job, self)

    def _reactivate(self) -> None:
        self._throttled = False
        self.budget_left_s = self.budget_s
        self.periods += 1
        jobs, self._suspended = self._suspended, []
        for job in jobs:
            self.node.wake(job)

    def admit(self, job: "Job") -> bool | None:
        if self._throttled:
            self._suspend(job)
            return False
        now = self.node.sim.now
        if now >= self.deadline_s:
            self._reset(now)
            return None
        return True

    def cancel(self, job: "Job") -> None:
        if job in self._suspended:
            self._suspended.remove(job)


@server_registry.register("tbs")
class TotalBandwidthServer(Server):
    """A total bandwidth server (module docstring).

    Parameters
    ----------
    node : Node
    name : str
    utilisation : float
        U, in (0, 1].
    """

    def __init__(self, node: "Node", name: str, utilisation: float) -> None:
        if not 0 < utilisation <= 1:
            raise ConfigurationError(f"server {node.name}/{name}: utilisation must be in "
                                     f"(0, 1], got {utilisation}")
        super().__init__(node, name)
        self.utilisation = float(utilisation)
        self.last_deadline_s = 0.0

    def attach(self, task: "Task") -> None:
        if task.wcet_s == math.inf:
            raise ConfigurationError(f"server {self.source!r}: task {task.name!r} needs a "
                                     "finite wcet_s (ttSetWCET)")
        super().attach(task)

    def arrival(self, job: "Job") -> None:
        now = self.node.sim.now
        deadline = on_ns_grid(max(now, self.last_deadline_s) + job.task.wcet_s / self.utilisation)
        self.last_deadline_s = deadline
        job.deadline_abs_s = deadline
