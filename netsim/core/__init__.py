"""The kernel layer: time, events and computers.

Owns: the simulation and its same-instant phases (:mod:`.kernel`), the only
adapter to SimPy's internals (:mod:`.simpy_adapter`), seeds, the trace,
registries, nodes with their CPU, battery and scheduling policies, tasks, segments and
jobs, execution-time models, the truncated draws they and the delay models
share (:mod:`.draws`), clocks, mailboxes and the messages they hold,
and the disk cache of deterministic set-up results. Synchronisation and
servers belong here too.

May import: ``netsim.errors`` only (and SimPy, numpy, threadpoolctl).
"""
from .analysis import edf_schedulable, pip_blocking, processor_demand
from .battery import Battery
from .clock import Clock
from .exectime import (RETURNED, ConstantTime, ExecutionTime, GaussianTime, MeasuredTime,
                       ReturnedTime, UniformTime, as_exec_time, exec_time_from_spec,
                       exec_time_registry)
from .events import Event
from .handlers import Handler
from .jobs import FINISHED
from .kernel import Phase, Simulation
from .mailbox import Fifo, Mailbox, Register
from .messages import Measurement, Packet, unwrap
from .monitors import Monitor
from .node import Node
from .registry import Registry
from .scheduling import (DeadlineMonotonic, EarliestDeadlineFirst, FixedPriority, Scheduler,
                         as_scheduler, response_time_analysis, scheduler_registry)
from .seeding import SeedBank, spawn_key
from .semaphores import Semaphore
from .servers import ConstantBandwidthServer, Server, TotalBandwidthServer, server_registry
from .tasks import EventTask, Job, PeriodicTask, Segment, Task, TaskStats, make_task, segments_of
from .timers import Timer, create_periodic_timer, create_timer, remove_timer
from .trace import Trace, TraceRecord, to_ns
from .waiting import WaitQueue

__all__ = [name for name in dir() if not name.startswith("_")]
