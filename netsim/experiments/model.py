"""The generic part of an experiment file, as pydantic models: name, seed,
duration, networks, outputs (the ``setup`` section belongs to a plug-in)."""
from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from ..core.exectime import exec_time_from_spec


class Strict(BaseModel):
    """A pydantic model that refuses unknown keys (every file model derives from it)."""

    model_config = ConfigDict(extra="forbid")


def _check_exec_time(spec: Any) -> Any:
    exec_time_from_spec(spec)     # ValueError -> a pydantic error at the field's line
    return spec


#: An execution time in a setup's parameters: seconds, or ``{model: name, ...}``
#: of :data:`netsim.core.exectime.exec_time_registry` (constant, uniform, gaussian,
#: measured); build it with :func:`netsim.core.exectime.exec_time_from_spec`.
ExecTimeSpec = Annotated[float | dict[str, Any], AfterValidator(_check_exec_time)]


class Outputs(Strict):
    """What a run writes."""

    mcap: bool = True
    figures: bool = True
    flush_period_s: float = Field(1.0, gt=0)
    wall_clock_in_log: bool = False
    """Put the wall-clock fields (QP solve times) into the MCAP itself; by
    default they go to ``run.wallclock.jsonl`` beside it, so that the same seed
    gives a byte-identical log."""


class ExperimentFile(Strict):
    """The top level of an experiment file."""

    name: str
    seed: int = Field(0, ge=0)
    duration_s: float = Field(gt=0)
    networks: dict[str, dict[str, Any]] = Field(default_factory=dict)
    setup: dict[str, Any]
    outputs: Outputs = Field(default_factory=Outputs)
