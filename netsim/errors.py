"""The exceptions of netsim (and of the plug-ins built on it), under one root.

Every error netsim raises on purpose is a :class:`NetsimError`, so a caller
can catch all of them at once. Each subclass also derives from the builtin
exception that fits it, so code that catches ``ValueError`` or ``KeyError``
keeps working:

========================  ==========================  ==========================================
class                     also a                      raised when
========================  ==========================  ==========================================
``ConfigurationError``    ``ValueError``              a component is built with values it cannot
                                                      work with (a negative delay, an empty TDMA
                                                      schedule, a matrix of the wrong shape)
``RegistryError``         ``KeyError``                a registry has no entry of that name
``SchedulingError``       ``ValueError``              an event is scheduled in the past
``SimulationError``       ``RuntimeError``            a run cannot go on (an integration failed,
                                                      a task used before it is on a node)
``ValidationError``       ``ValueError``              an input file is invalid (experiment files:
                                                      :class:`netsim.experiments.ExperimentError`
                                                      with ``file:line:col`` issues)
``SetupError``            ``RuntimeError``            a valid experiment cannot be carried out for
                                                      a stated reason (an infeasible design)
``LogError``              ``ValueError``              a file is not a log netsim can read
``SweepError``            ``RuntimeError``            a sweep cannot be run or resumed
``ReportError``           ``ValueError``              a sweep folder cannot be reported on
========================  ==========================  ==========================================

This module imports nothing of netsim: every layer may import it.
"""
from __future__ import annotations


class NetsimError(Exception):
    """Root of every exception netsim and its plug-ins raise on purpose."""


class ConfigurationError(NetsimError, ValueError):
    """A component was given values it cannot work with."""


class RegistryError(NetsimError, KeyError):
    """A name that its registry does not know; the message lists the known names."""

    def __str__(self) -> str:   # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SchedulingError(NetsimError, ValueError):
    """An event scheduled before the current time."""


class SimulationError(NetsimError, RuntimeError):
    """A run cannot go on (an integration failed, a task is not on a node)."""


class ValidationError(NetsimError, ValueError):
    """An input file is invalid."""


class SetupError(NetsimError, RuntimeError):
    """A setup cannot be built for a stated reason (an infeasible design, an
    initial state outside the feasible region): reported, not a traceback."""


class LogError(NetsimError, ValueError):
    """A file that is not a log netsim can read."""


class SweepError(NetsimError, RuntimeError):
    """A sweep cannot be run or resumed (its reason is the message)."""


class ReportError(NetsimError, ValueError):
    """A sweep folder cannot be reported on."""
