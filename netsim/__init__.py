"""netsim: a discrete-event co-simulator of networked control systems.

SimPy schedules sensor, network, controller and actuator tasks on nodes around
continuous plants, as TrueTime does inside Simulink. See ``docs/api.md``.
"""
from .actuators import Actuator
from .blocks import Measurement
from .clock import Clock
from .controllers import PID, Controller, ControlTask, StaticGain, controller_registry
from .exectime import (ConstantTime, ExecutionTime, GaussianTime, MeasuredTime, UniformTime,
                       exec_time_registry)
from .kernel import Phase, Simulation
from .loop import NetworkedLoop, networked_loop
from .mailbox import Mailbox
from .networks import (BernoulliLoss, CANBus, ConstantDelay, ConstantDelayNetwork, DelayModel,
                       DelayNetwork, EmpiricalDelay, EmpiricalDelayNetwork, GaussianDelay,
                       GaussianDelayNetwork, GilbertElliottLoss, IdealNetwork, LossModel,
                       Network, SharedMedium, TDMABus, loss_registry, make_network,
                       network_registry)
from .node import Node
from .noise import GaussianNoise, NoiseModel, noise_registry
from .packets import Packet
from .plants import (DiscreteLTIPlant, LTIPlant, ODEPlant, PeriodicDisturbance, Plant,
                     plant_registry, record_states)
from .registry import Registry
from .scheduling import (DeadlineMonotonic, EarliestDeadlineFirst, FixedPriority, Scheduler,
                         response_time_analysis,
                         scheduler_registry)
from .sensors import Sensor
from .tasks import EventTask, Job, PeriodicTask, Segment, Task, TaskStats
from .trace import Trace, TraceRecord

__version__ = "0.1.0"

__all__ = [name for name in dir() if not name.startswith("_")]
