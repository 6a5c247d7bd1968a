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
``NetworkError``          ``ValueError``              a ``ConfigurationError`` of a network's
                                                      parameter found while it runs (a frame
                                                      longer than a slot), naming the parameter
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
``OutputError``           ``OSError``                 an output path cannot be used (an existing
                                                      file, a folder that is not empty)
``UsageError``            ``ValueError``              the command line is wrong (a ``--set``
                                                      path the file does not have)
========================  ==========================  ==========================================

Each class also says how the ``netsim`` command ends when it stops on one:
its :attr:`NetsimError.exit_status`, one of the ``EXIT_*`` codes below
(docs/cli.md has the table); :func:`exit_status` maps any exception, also one
netsim did not raise on purpose, to its code.

This module imports nothing of netsim: every layer may import it.
"""
from __future__ import annotations

import sys
from types import TracebackType
from typing import Callable

#: The exit codes of the ``netsim`` command (docs/cli.md, "Exit status").
EXIT_OK = 0
#: An input or output named on the command line cannot be used: a missing or
#: invalid file (``file:line:column`` messages), an output folder that is in
#: the way, a log that is not netsim's.
EXIT_INVALID = 1
#: The command line itself is wrong (argparse's own errors, a bad ``--set``).
EXIT_USAGE = 2
#: Valid input that cannot be carried out: an infeasible design, an initial
#: state outside the feasible region, a run that cannot go on.
EXIT_CANNOT_RUN = 3
#: An exception netsim did not raise on purpose (a bug): its traceback is saved.
EXIT_INTERNAL = 4
#: Ctrl-C (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130

#: What ``sys.excepthook`` is: called with an uncaught exception's class, value, traceback.
ExceptHook = Callable[[type[BaseException], BaseException, "TracebackType | None"], object]


def interrupt_hook(previous: ExceptHook) -> ExceptHook:
    """An excepthook that reports an uncaught ``KeyboardInterrupt`` in one
    line (``netsim: interrupted``) and hands any other exception to
    ``previous``. For the second or so of a command in which its modules
    import, before the command's own handler is in place: Ctrl-C there
    would otherwise print the traceback of the import it stopped. The
    process still ends by SIGINT, as CPython ends on an uncaught interrupt,
    which shells report as status 130 (:data:`EXIT_INTERRUPTED`)."""
    def hook(kind: type[BaseException], value: BaseException,
             tb: TracebackType | None) -> object:
        if issubclass(kind, KeyboardInterrupt):
            print("netsim: interrupted", file=sys.stderr)
            return None
        return previous(kind, value, tb)
    hook.previous = previous  # type: ignore[attr-defined]
    return hook


class NetsimError(Exception):
    """Root of every exception netsim and its plug-ins raise on purpose.

    A subclass of a plug-in that sets no :attr:`exit_status` of its own
    inherits :data:`EXIT_CANNOT_RUN`: an error raised on purpose by a valid
    experiment's code is a run that cannot be carried out."""

    #: How the ``netsim`` command exits when it stops on this error.
    exit_status: int = EXIT_CANNOT_RUN


class ConfigurationError(NetsimError, ValueError):
    """A component was given values it cannot work with."""

    exit_status = EXIT_INVALID


class NetworkError(ConfigurationError):
    """A network's parameter that a packet shows to be wrong while the network
    runs (a frame that fits no slot, a sender that owns none). It names the
    network and the parameter (:attr:`field`, a place in the network's spec),
    so that a run from a file reports the parameter's line."""

    def __init__(self, network: str, field: tuple[str | int, ...], message: str) -> None:
        super().__init__(f"network {network!r}: {message}")
        self.network = network
        self.field = field


class RegistryError(NetsimError, KeyError):
    """A name that its registry does not know; the message lists the known names."""

    exit_status = EXIT_INVALID

    def __str__(self) -> str:   # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SchedulingError(NetsimError, ValueError):
    """An event scheduled before the current time."""


class SimulationError(NetsimError, RuntimeError):
    """A run cannot go on (an integration failed, a task is not on a node)."""


class ValidationError(NetsimError, ValueError):
    """An input file is invalid."""

    exit_status = EXIT_INVALID


class SetupError(NetsimError, RuntimeError):
    """A setup cannot be built for a stated reason (an infeasible design, an
    initial state outside the feasible region): reported, not a traceback."""


class LogError(NetsimError, ValueError):
    """A file that is not a log netsim can read."""

    exit_status = EXIT_INVALID


class SweepError(NetsimError, RuntimeError):
    """A sweep cannot be run or resumed in its output folder (the message
    names the folder and the reason)."""

    exit_status = EXIT_INVALID


class ReportError(NetsimError, ValueError):
    """A sweep folder cannot be reported on."""

    exit_status = EXIT_INVALID


class OutputError(NetsimError, OSError):
    """An output path cannot be used as it is (the message names it)."""

    exit_status = EXIT_INVALID

    def __str__(self) -> str:   # OSError would format errno and filename
        return str(self.args[0]) if self.args else ""


class UsageError(NetsimError, ValueError):
    """The command line is wrong in a way its parser cannot see (a ``--set``
    path that the experiment file does not have)."""

    exit_status = EXIT_USAGE


def exit_status(exc: BaseException) -> int:
    """The exit code of the ``netsim`` command that stops on ``exc``.

    Parameters
    ----------
    exc
        Any exception.

    Returns
    -------
    int
        ``exc.exit_status`` for a :class:`NetsimError`;
        :data:`EXIT_INTERRUPTED` for Ctrl-C; :data:`EXIT_INVALID` for an
        ``OSError`` (a path named on the command line that is missing, a
        folder, unwritable: the file system's answer, not a bug);
        :data:`EXIT_INTERNAL` for anything else.
    """
    if isinstance(exc, NetsimError):
        return exc.exit_status
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, OSError):
        return EXIT_INVALID
    return EXIT_INTERNAL
