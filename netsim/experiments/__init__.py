"""Experiment files (the layer above logs and views): YAML in, a run out.

Owns: YAML loading with node marks and located issues, the field types of
files (finite numbers, network references), the checks of components named
by registry, the generic file model, validation, the setup plug-in contract
and its registry, the runner (``netsim run``), the rules of output folders,
and the metric functions runs
and sweeps share.
May import: every layer below (``core``, ``networks``, ``plants``,
``blocks``, ``logs``, ``views``) and ``netsim.errors``; never a plug-in.
"""
from ..errors import SetupError
from .fields import MIN_LOG_PERIOD_S, Integer, LogPeriod, NetworkRef, Real
from .issues import ExperimentError, Issue, field_name, locate, pydantic_issues
from .model import ExecTimeSpec, ExperimentFile, Outputs, Strict
from .plugin import DesignReport, Run, Setup, load_plugins, setup_registry
from .validation import parse_override, parse_overrides, set_path, validate
from .yaml_loader import load_yaml

__all__ = [name for name in dir() if not name.startswith("_")]
