"""netsim: a discrete-event co-simulator of networked control systems.

SimPy schedules sensor, network, controller and actuator tasks on nodes around
continuous plants, as TrueTime does inside Simulink. See ``docs/api.md`` for
the API and ``docs/architecture.md`` for the layers:

``errors`` < ``core`` < ``networks`` < ``plants`` < ``blocks`` < ``logs`` <
``views`` < ``experiments`` < ``sweeps`` < ``examples``, ``cli``.

This package is the public façade: it re-exports the names a model builder
uses. No module inside netsim imports it; each imports the layer it needs.
"""
# ruff: noqa: E402  (the imports below come after the interrupt hook on purpose)
import sys as _sys

from .errors import interrupt_hook as _interrupt_hook

# Ctrl-C while the API below imports (most of a short command's first second)
# is told in one line, not with the import's traceback; the hook is the
# process's own again once the imports are done (netsim.cli keeps one until
# its handler takes over)
_sys.excepthook = _importing_hook = _interrupt_hook(_sys.excepthook)

from .blocks import (PID, Actuator, Controller, ControlTask, Inputs, NetworkedLoop, Port, Sensor,
                     StaticGain, controller_registry, networked_loop)
from .core import (FINISHED, RETURNED, Battery, Clock, ConstantTime, DeadlineMonotonic,
                   EarliestDeadlineFirst, Event, EventTask, ExecutionTime, Fifo, FixedPriority,
                   GaussianTime, Handler, Job, Mailbox, MeasuredTime, Measurement, Monitor, Node,
                   Packet, PeriodicTask, Phase, Register, Registry, Scheduler, Segment, Semaphore,
                   Simulation, Task, TaskStats, Timer, Trace, TraceRecord, UniformTime,
                   create_periodic_timer, create_timer, edf_schedulable, exec_time_registry,
                   pip_blocking, processor_demand, remove_timer, response_time_analysis,
                   scheduler_registry, segments_of, unwrap)
from .core import ConstantBandwidthServer, Server, TotalBandwidthServer, server_registry
from .errors import (ConfigurationError, LogError, NetsimError, NetworkError, OutputError,
                     RegistryError, ReportError, SchedulingError, SetupError, SimulationError,
                     SweepError, UsageError, ValidationError)
from .networks import (BROADCAST, BernoulliLoss, CANBus, ConstantDelay, ConstantDelayNetwork,
                       CSMACDBus, DelayModel, DelayNetwork, EmpiricalDelay,
                       EmpiricalDelayNetwork, FDMABus, FlexRayBus, GaussianDelay,
                       GaussianDelayNetwork, GilbertElliottLoss, IdealNetwork, LossModel,
                       Network, ProfinetIO, RoundRobinBus,
                       SharedMedium, SwitchedEthernet, TDMABus, loss_registry, make_network,
                       network_registry)
from .plants import (BoxCornerNoise, DiscreteLTIPlant, GaussianNoise, LTIPlant, NoiseModel,
                     ODEPlant, PeriodicDisturbance, Plant, noise_registry, record_states)

__version__ = "0.1.0"

if _sys.excepthook is _importing_hook:          # (unless something replaced it meanwhile)
    _sys.excepthook = _importing_hook.previous  # type: ignore[attr-defined]

__all__ = [name for name in dir() if not name.startswith("_")]
