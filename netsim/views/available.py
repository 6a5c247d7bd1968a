"""Whether the viewer is installed: ``rerun-sdk`` is the ``[viewer]`` extra,
and a command that needs it says so in one line instead of a traceback."""
from __future__ import annotations

NO_VIEWER = ("{what} needs the Rerun viewer, the [viewer] extra: "
             "python3 -m pip install -e '.[viewer]' (or pip install rerun-sdk)")


def missing_viewer(what: str) -> str | None:
    """The one-line message when rerun-sdk is missing, else None."""
    try:
        import rerun  # noqa: F401
    except ImportError:
        return NO_VIEWER.format(what=what)
    return None
