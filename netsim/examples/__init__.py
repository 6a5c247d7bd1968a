"""Built-in examples (``netsim example NAME``), after TrueTime's.

Owns: small complete models that show the kernel at work, each a module with
``build`` and ``run`` and a summary of what it measured.
May import: the public façade ``netsim`` (core, networks, plants, blocks)
and any layer below the CLI.
"""
from . import monitor, networked, servo, servo_can_entry, threeservos  # noqa: F401  (they register)
from .base import Example, ExampleResult, example_registry

__all__ = ["Example", "ExampleResult", "example_registry"]
