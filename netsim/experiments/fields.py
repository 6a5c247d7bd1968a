"""The field types of input files: numbers and references, each checked once
here so that every file model (netsim's, a plug-in's, a sweep's) means the
same by them.

- :data:`Real`: a finite number. ``.inf`` and ``.nan`` make no sense as a
  duration, a delay, a mass or a gain (an infinite duration never ends, a NaN
  delay never passes a truncation), and YAML's ``true`` is not 1.0.
- :data:`Integer`: an integer, not a bool (a float without a fractional part,
  such as a sweep range's ``3.0``, is that integer).
- :data:`LogPeriod`: a period of a run's bookkeeping (recording, flushing),
  at least :data:`MIN_LOG_PERIOD_S`.
- :data:`NetworkRef`: the name of a network of the file's ``networks``
  section; :func:`netsim.experiments.validate` passes the names defined
  there in the validation context (:data:`NETWORKS`), so that a typo is an
  error at its line instead of a run without that network.
- :func:`file_hint`: a constructor's type hint with ``float`` and ``int``
  read as :data:`Real` and :data:`Integer`, for the parameters of registry
  classes (networks, loss models, execution times).
"""
from __future__ import annotations

import math
import types
import typing
from typing import Annotated, Any

from pydantic import AfterValidator, AllowInfNan, BeforeValidator, Field, ValidationInfo
from pydantic_core import PydanticCustomError

from ..core.kernel import LONGEST_RUN_S

#: Key of the validation context that holds the names of the file's networks.
NETWORKS = "networks"


def _not_bool(value: Any) -> Any:
    # bool is a subclass of int: pydantic's lax mode would read true as 1
    if isinstance(value, bool):
        raise PydanticCustomError("bool_not_number",
                                  "expected a number, got {value} (a boolean)",
                                  {"value": str(value).lower()})
    return value


def _finite(value: Any) -> Any:
    # before bounds are checked: NaN is not "not greater than 0", it is no number
    if isinstance(value, float) and not math.isfinite(value):
        raise PydanticCustomError("finite_number", "Input should be a finite number")
    return _not_bool(value)


#: A finite real number (not a bool, not .inf or .nan; a text that reads as
#: a number, such as YAML 1.1's ``1.0e6``, is that number).
Real = Annotated[float, BeforeValidator(_finite), AllowInfNan(False)]
#: An integer (not a bool).
Integer = Annotated[int, BeforeValidator(_not_bool)]

#: The shortest period of a run's own bookkeeping (recording states, flushing
#: the log), in seconds: finer, a 60 s run makes 6e4 events a field and more
#: (1e-12 s made a run that never ends).
MIN_LOG_PERIOD_S = 1e-3
#: A period of recording or flushing: a :data:`Real` of at least
#: :data:`MIN_LOG_PERIOD_S`, and at most the longest run (``LONGEST_RUN_S``).
LogPeriod = Annotated[Real, Field(ge=MIN_LOG_PERIOD_S, le=LONGEST_RUN_S)]


def _defined_network(name: str, info: ValidationInfo) -> str:
    known = (info.context or {}).get(NETWORKS)
    if known is not None and name not in known:    # no context: a model built in code
        raise PydanticCustomError("unknown_network", "{message}", {
            "message": f"no network {name!r} in networks; defined: "
                       + (", ".join(sorted(known)) or "(none)")})
    return name


#: The name of a network defined in the file's ``networks`` section.
NetworkRef = Annotated[str, AfterValidator(_defined_network)]


def file_hint(hint: Any) -> Any:
    """``hint`` with every ``float`` read as :data:`Real` and every ``int`` as
    :data:`Integer` (inside unions, optionals, sequences, tuples, mappings)."""
    if hint is float:
        return Real
    if hint is int:
        return Integer
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if not args:
        return hint
    mapped = tuple(file_hint(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return typing.Union[mapped]
    if origin is Annotated:
        return Annotated[(mapped[0], *hint.__metadata__)]
    try:
        return origin[mapped]
    except TypeError:      # a generic that cannot be subscripted again: as written
        return hint
