"""What a built-in example is (``netsim example NAME``) and the registry
the CLI looks names up in."""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Mapping, Protocol

import netsim as ns

__all__ = ["Example", "ExampleResult", "example_registry"]


class ExampleResult(Protocol):
    """What an example's run gives back."""

    def summary(self) -> str:
        """One or a few lines for the terminal."""


class Example(ABC):
    """A built-in example, after one of TrueTime's.

    Contract:

    1. a subclass is registered in :data:`example_registry` under the name
       ``netsim example`` takes;
    2. :attr:`modes` names its variants (TrueTime's init arguments), the
       first being the default, and :attr:`duration_s` its default length;
    3. :attr:`options` names the numeric parameters it also takes
       (``netsim example networked --share 0.5``), with their defaults;
       :meth:`run` receives them as keywords;
    4. :meth:`run` builds a fresh simulation for ``mode``, runs it for
       ``duration_s`` with ``seed`` and returns a result whose
       ``summary()`` states what it measured; the same seed gives the same
       result;
    5. :attr:`min_duration_s` and :attr:`max_duration_s` bound the durations
       its summary measures (:meth:`check_duration`): shorter, it has nothing
       to measure yet (a settling value of no samples); longer than the
       maximum, an example is no longer one (``inf`` never ends).
    """

    modes: tuple[str, ...] = ("default",)
    duration_s: float = 1.0
    min_duration_s: float = 0.5
    max_duration_s: float = 1000.0
    options: Mapping[str, float] = {}

    @abstractmethod
    def run(self, mode: str, duration_s: float, seed: int = 0, **options: Any
            ) -> ExampleResult:
        """Run the example in ``mode`` (one of :attr:`modes`) with ``options``
        (names of :attr:`options`)."""

    def check_options(self, given: Mapping[str, float]) -> dict[str, float]:
        """``given`` over the defaults of :attr:`options`; an option this
        example does not take is a usage error."""
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            takes = ", ".join(self.options) or "none"
            raise ns.UsageError(f"example {type(self).registry_name!r} takes no option "  # type: ignore
                                f"{', '.join(unknown)} (its options: {takes})")
        return {**self.options, **given}

    def check_duration(self, duration_s: float | None) -> float:
        """``duration_s``, or the default one; one outside
        [:attr:`min_duration_s`, :attr:`max_duration_s`] is a usage error."""
        if duration_s is None:
            return self.duration_s
        if not self.min_duration_s <= duration_s <= self.max_duration_s:
            raise ns.UsageError(f"example {type(self).registry_name!r} runs from "  # type: ignore
                                f"{self.min_duration_s:g} s to {self.max_duration_s:g} s; "
                                f"not --duration {duration_s:g}")
        return duration_s

    def check_mode(self, mode: str | None) -> str:
        """``mode``, or the default one; an unknown mode is a usage error."""
        if mode is None:
            return self.modes[0]
        if mode not in self.modes:
            raise ns.UsageError(f"example {type(self).registry_name!r} has modes "  # type: ignore
                                f"{', '.join(self.modes)}; not {mode!r}")
        return mode


example_registry: ns.Registry[Example] = ns.Registry("example", Example)
