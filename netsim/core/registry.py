"""Name registries for pluggable parts (networks, schedulers, controllers, ...).

Experiment files name components by string; a :class:`Registry` maps those names
to classes, the way ``scipy.integrate.solve_ivp`` maps ``method="RK45"`` to a
solver class. Wherever a name is accepted, the class itself is accepted too
(:meth:`Registry.resolve`).
"""
from __future__ import annotations

from typing import Any, Callable, Generic, TypeVar

from ..errors import ConfigurationError, RegistryError

T = TypeVar("T")


class Registry(Generic[T]):
    """A mapping from names to classes of one kind of component.

    Parameters
    ----------
    kind : str
        What the registry holds ("network", "scheduler", ...); used in errors.

    Notes
    -----
    Contract:

    1. :meth:`register` is a class decorator; a name maps to one class, and
       the class learns its name as ``registry_name``;
    2. :meth:`get` and :meth:`resolve` raise :class:`~netsim.errors.RegistryError`
       (a ``KeyError``) that lists the known names;
    3. :meth:`resolve` takes a name or a class (a subclass of ``base`` when one
       was given), so code and files can name a part either way.
    """

    def __init__(self, kind: str, base: type | None = None) -> None:
        self.kind = kind
        self.base = base
        self._entries: dict[str, type[T]] = {}

    def register(self, name: str) -> Callable[[type[T]], type[T]]:
        """Class decorator registering ``cls`` under ``name``."""

        def decorate(cls: type[T]) -> type[T]:
            if name in self._entries and self._entries[name] is not cls:
                raise ConfigurationError(f"{self.kind} name {name!r} is already registered "
                                         f"to {self._entries[name].__qualname__}")
            self._entries[name] = cls
            cls.registry_name = name  # type: ignore[attr-defined]
            return cls

        return decorate

    def unregister(self, name: str) -> type[T]:
        """Remove ``name`` (a plug-in unloaded, a test cleaning up); returns its class."""
        cls = self.get(name)
        del self._entries[name]
        return cls

    def get(self, name: str) -> type[T]:
        """The class registered as ``name``; a clear error lists the known names."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            known = ", ".join(sorted(self._entries)) or "(none)"
            raise RegistryError(f"unknown {self.kind} {name!r}; known: {known}") from None

    def resolve(self, value: "str | type[T]") -> type[T]:
        """The class for a registered name, or ``value`` itself if it is a class."""
        if isinstance(value, type):
            if self.base is not None and not issubclass(value, self.base):
                raise RegistryError(f"{value.__qualname__} is not a {self.kind} "
                                    f"(not a subclass of {self.base.__qualname__})")
            return value
        return self.get(value)

    def create(self, key: "str | type[T]", /, **params: Any) -> T:
        """Instantiate the class registered as ``key`` (or the class) with ``params``."""
        return self.resolve(key)(**params)

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.names()})"
