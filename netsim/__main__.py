"""``python -m netsim``: the ``netsim`` command (docs/cli.md)."""
from .cli import entry

if __name__ == "__main__":
    entry()
