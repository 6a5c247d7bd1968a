"""Interrupt handlers: code that runs above every task (TrueTime's
``ttCreateHandler``).

A handler is a task whose jobs (*invocations*) always beat task jobs on its
node, and among handlers the smaller ``priority`` wins (equal priorities in
invocation order). What invokes it:

- a timer (:mod:`.timers`, ``ttCreateTimer``, ``ttCreatePeriodicTimer``): its
  message is the timer's name;
- an external trigger (:meth:`Node.attach_trigger_handler`,
  ``ttAttachTriggerHandler``): the trigger's value;
- a network port (``triggers`` or :meth:`Node.attach_network_handler`,
  ``ttAttachNetworkHandler``): the packet;
- a task's overrun (``Task.deadline_handler``, ``ttAttachDLHandler``;
  ``Task.wcet_handler``, ``ttAttachWCETHandler``): the job that overran, so
  ``job.message.kill()`` is TrueTime's ``ttKillJob(ttGetInvoker)``;
- :meth:`Handler.trigger` from any code.

An invocation while one is unfinished is queued (TrueTime's pending
invocations). A handler's code cannot block; it may return its own execution
time and use the other :mod:`.jobs` primitives. Context switches are not
charged to handlers (TrueTime charges them in the hooks of user tasks only).
"""
from __future__ import annotations

from typing import Any, Iterable, Sequence

from .exectime import ExecutionTime
from .tasks import EventTask, Segment, SegmentCode

__all__ = ["Handler"]


class Handler(EventTask):
    """An interrupt handler (see the module docstring).

    Parameters
    ----------
    name : str
    segments : sequence of Segment, a Segment, or a callable
        Its code (a callable is one segment of ``exec_time``).
    priority : int
        Among handlers, smaller is more urgent; every handler beats every task.
    triggers : iterable of str
        Mailboxes of its node whose accepted posts invoke it.
    exec_time : ExecutionTime or float
        Used only when ``segments`` is a single callable.
    """

    is_handler = True

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 priority: int = 0, triggers: Iterable[str] = (),
                 exec_time: ExecutionTime | float = 0.0) -> None:
        super().__init__(name, segments, triggers, priority, exec_time=exec_time)

    def trigger(self, message: Any = None) -> Any:
        """Invoke the handler now with ``message`` (``ttGetInvoker``'s answer)."""
        return self.release(message)
