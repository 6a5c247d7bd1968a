"""The setup plug-in contract: how a package (the case study's ``dpc``)
teaches netsim a kind of experiment.

A plug-in module registers :class:`Setup` subclasses in :data:`setup_registry`
and is declared under the ``netsim.setups`` entry-point group of its
distribution, so that ``setup: {kind: <name>, ...}`` in an experiment file
finds it without netsim importing the plug-in by name.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Mapping

from pydantic import BaseModel

from ..core.kernel import Simulation
from ..core.registry import Registry
from ..networks.base import Network


class Run(ABC):
    """What :meth:`Setup.build` returns: an experiment built in a simulation,
    ready to run.

    Contract:

    1. it was built in the :class:`~netsim.core.kernel.Simulation` passed to
       ``build``; ``sim.run(duration_s)`` is the experiment;
    2. :meth:`metrics` is called once after the run (also after an
       interrupted one) and returns a JSON-compatible mapping: it becomes
       ``metrics.json``, and the sweep summary's columns;
    3. :meth:`figures` writes PNG files into a folder, only when the file's
       ``outputs.figures`` asks for them;
    4. :meth:`topic_aliases` renames trace sources in the log's topics
       (``{"agent1/controller": "ctrl1"}``) without renaming components,
       whose names key the random streams; default none;
    5. :meth:`attachments` are files attached to the MCAP log (a design
       report, the Rerun arena description); default none;
    6. :meth:`trace_needs` names the trace records (kinds, and the data
       fields of each) that :meth:`metrics` and :meth:`figures` read from
       ``sim.trace.records``; the runner keeps only those in memory
       (:meth:`~netsim.core.trace.Trace.retain`: every record still reaches
       the log, and :meth:`~netsim.core.trace.Trace.count` counts them all).
       Default None: every record is kept, and memory grows with the run.
    """

    @abstractmethod
    def metrics(self) -> dict[str, Any]:
        """The run's metrics, after it ran."""

    def figures(self, folder: Path) -> None:
        """Write the run's figures into ``folder`` (default: none)."""

    def topic_aliases(self) -> dict[str, str]:
        """Trace source -> topic name (default: none)."""
        return {}

    def attachments(self) -> dict[str, bytes]:
        """Attachment name -> content (default: none)."""
        return {}

    def trace_needs(self) -> Mapping[str, tuple[str, ...] | None] | None:
        """Record kind -> the data fields read after the run (None: all of
        the kind's); None (default): every record of every kind."""
        return None


@dataclass(frozen=True)
class DesignReport:
    """What :meth:`Setup.design_report` returns.

    Attributes
    ----------
    text
        What ``netsim design`` prints.
    feasible
        Whether the design can be run; ``netsim design`` exits with status 3
        when it cannot (the text says why).
    """

    text: str
    feasible: bool


class Setup(ABC):
    """A kind of experiment (the ``setup`` section of a file).

    Contract:

    1. ``Params`` is a pydantic model of the ``setup`` section without its
       ``kind`` key, refusing unknown keys; validation errors are located at
       their line;
    2. :meth:`build` builds the experiment in ``sim`` from validated params and
       the file's networks (by name) and returns a :class:`Run`; a valid file
       that cannot be carried out (an infeasible design) raises
       :class:`~netsim.errors.SetupError` with the reason, before anything is
       written;
    3. :meth:`design_report` returns a :class:`DesignReport` (the text
       ``netsim design`` prints and whether the design is feasible), or None
       if the kind has no design; it raises only for a design that cannot
       even be computed (a :class:`~netsim.errors.NetsimError`);
    4. the class is registered in :data:`setup_registry` under the name files
       give as ``kind``, by a module declared under the ``netsim.setups``
       entry-point group;
    5. :meth:`own_networks` names the networks ``build`` makes itself (their
       names are components of the simulation, so the file's networks must
       not take them); default none;
    6. :meth:`unread` names the fields a file gives that the run its params
       make would not read (a controller's option under another
       controller) or could not use (a network that drops what the setup
       sends over it), each with the reason; validation refuses them at
       their line, so that no file silently runs another experiment than it
       reads as; default none.
    """

    Params: type[BaseModel]

    @abstractmethod
    def build(self, sim: Simulation, params: BaseModel, networks: dict[str, Network]) -> Run:
        """The experiment, built in ``sim``."""

    def design_report(self, params: BaseModel) -> DesignReport | None:
        """The design report of ``params`` (default: this kind has none)."""
        return None

    def own_networks(self, params: BaseModel) -> set[str]:
        """Names of the networks :meth:`build` makes itself (default: none)."""
        return set()

    def unread(self, params: BaseModel, given: Mapping[str, Any],
               networks: Mapping[str, Network]) -> list[tuple[tuple, str]]:
        """The fields of ``given`` (the ``setup`` section as the file wrote
        it, without ``kind``; ``params`` its validated model) that the run
        would not read or could not use, with the file's ``networks`` (by
        name, each built in a scratch simulation: its class and
        ``least_delay_s`` are its own): each as (its path below ``setup``,
        why). Default none."""
        return []


setup_registry: Registry[Setup] = Registry("experiment setup", Setup)
_plugins_loaded = False


def load_plugins() -> None:
    """Import the setup plug-ins declared under the ``netsim.setups`` entry points."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in entry_points(group="netsim.setups"):
        ep.load()
