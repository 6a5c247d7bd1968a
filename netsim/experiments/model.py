"""The generic part of an experiment file, as pydantic models: name, seed,
duration, networks, outputs (the ``setup`` section belongs to a plug-in)."""
from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, TypeAdapter
from pydantic import ValidationError as PydanticValidationError
from pydantic_core import PydanticCustomError

from ..core.exectime import exec_time_from_spec, exec_time_registry
from ..core.kernel import LONGEST_RUN_S
from .components import check_component, problems_text
from .fields import Integer, LogPeriod, Real


class Strict(BaseModel):
    """A pydantic model that refuses unknown keys (every file model derives from it)."""

    model_config = ConfigDict(extra="forbid")


_SECONDS = TypeAdapter(Real)


def _check_exec_time(spec: Any) -> Any:
    # every problem becomes a pydantic error at the field's line
    if isinstance(spec, dict):
        problems, checked = check_component(exec_time_registry, spec)
        if problems:
            raise _spec_error(problems_text(problems))
        return checked
    try:
        seconds = _SECONDS.validate_python(spec)
        if seconds > LONGEST_RUN_S:     # (1e300 s: no time of the kernel's grid)
            raise ValueError(f"at most {LONGEST_RUN_S:.0f} s (2**22 s, the longest run), "
                             f"got {seconds:g}")
        exec_time_from_spec(seconds)
    except PydanticValidationError as exc:
        raise _spec_error(exc.errors()[0]["msg"] + " (seconds, or {model: <name>, ...} of "
                          + ", ".join(exec_time_registry.names()) + ")") from None
    except ValueError as exc:
        raise _spec_error(str(exc)) from None
    return seconds


def _spec_error(message: str) -> PydanticCustomError:
    return PydanticCustomError("component", "{message}", {"message": message})


#: An execution time in a setup's parameters: seconds, or ``{model: name, ...}``
#: of :data:`netsim.core.exectime.exec_time_registry` (constant, uniform, gaussian,
#: measured); build it with :func:`netsim.core.exectime.exec_time_from_spec`.
ExecTimeSpec = Annotated[Any, AfterValidator(_check_exec_time)]


def _check_duration(seconds: float) -> float:
    if seconds > LONGEST_RUN_S:
        raise _spec_error(f"at most {LONGEST_RUN_S:.0f} s (2**22 s, 48.5 days): past it a "
                          "float's spacing nears a nanosecond, and event times no longer "
                          f"snap to the kernel's nanosecond grid exactly; got {seconds:g}")
    return seconds


#: A run's duration: positive, at most :data:`~netsim.core.kernel.LONGEST_RUN_S`.
Duration = Annotated[Real, Field(gt=0), AfterValidator(_check_duration)]


class Outputs(Strict):
    """What a run writes."""

    mcap: bool = True
    figures: bool = True
    flush_period_s: LogPeriod = 1.0
    wall_clock_in_log: bool = False
    """Put the wall-clock fields (QP solve times) into the MCAP itself; by
    default they go to ``run.wallclock.jsonl`` beside it, so that the same seed
    gives a byte-identical log."""


class ExperimentFile(Strict):
    """The top level of an experiment file."""

    name: str
    seed: Integer = Field(0, ge=0)
    duration_s: Duration
    """Simulated seconds, at most :data:`~netsim.core.kernel.LONGEST_RUN_S`
    (2**22 s, 48.5 days: the nanosecond grid of event times holds up to there)."""
    networks: dict[str, dict[str, Any]] = Field(default_factory=dict)
    setup: dict[str, Any]
    outputs: Outputs = Field(default_factory=Outputs)
