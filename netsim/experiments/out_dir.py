"""The rules of an output folder (``--out`` of ``netsim run`` and ``netsim
sweep``): new or empty, so that old and new files never mix, or cleared on
request (``--force``), never when that would delete what the command reads;
and of an output file (``replay --rrd``, ``recover --out``, ``report
--rrd``): of its kind's suffix, never one of the command's inputs, in a
folder that exists."""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Iterable

from ..errors import OutputError


def check_out_dir(out: str | Path, force: bool = False, inputs: Iterable[str | Path] = ()
                  ) -> None:
    """Check, before anything runs, that ``out`` can take a run's (or a
    sweep's) files without mixing them with older ones.

    Parameters
    ----------
    out
        The output folder; it need not exist.
    force
        A folder that is not empty will be cleared (:func:`make_out_dir`):
        allowed unless it holds one of ``inputs``, the working directory or
        the home directory, which clearing would delete.
    inputs
        The files the command reads (the experiment or sweep file).

    Raises
    ------
    OutputError
        ``out`` is a file, or a folder that is not empty (without ``force``),
        or one that ``force`` must not clear.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder: choose another --out")
    if not out.is_dir() or not any(out.iterdir()):
        return
    if not force:
        raise OutputError(f"{out}: not empty ({sum(1 for _ in out.iterdir())} entries); old and "
                          "new files would mix: choose another --out, or --force to clear it")
    here = out.resolve()
    precious = [Path.cwd(), Path.home(), *(Path(i) for i in inputs)]
    for p in precious:
        # a link inside --out is deleted itself, wherever it points: its own place counts
        if p.resolve().is_relative_to(here) or Path(os.path.abspath(p)).is_relative_to(here):
            raise OutputError(f"{out}: --force would delete {p}: choose another --out")


def make_out_dir(out: str | Path, clear: bool = False, keep: Iterable[str] = ()) -> Path:
    """Create the output folder ``out`` (and its parents), first emptying it
    with ``clear`` (but the entries named in ``keep``); call
    :func:`check_out_dir` first.

    Raises
    ------
    OutputError
        The folder cannot be created or cleared (the file system's reason).
    """
    out = Path(out)
    try:
        if clear and out.is_dir():
            for entry in out.iterdir():
                if entry.name in keep:
                    continue
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry)
                else:
                    entry.unlink()
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise OutputError(f"{out}: cannot use it as the output folder: "
                          f"{exc.strerror or exc}") from None
    return out


def check_out_file(out: str | Path, suffix: str, option: str,
                   inputs: Iterable[str | Path] = (), replace: bool = True,
                   made: Path | None = None) -> Path:
    """Check, before anything is written, that the file ``out`` (given as
    ``option``) can be written: it ends in ``suffix`` (so that a log or a
    sweep's records, whose suffixes differ, are never taken for it), is
    none of ``inputs`` (the files the command reads) and is not a folder,
    and its folder exists and the file can be written there. An existing
    file of that kind is replaced (an output made before) if ``replace``,
    else refused. A file inside ``made``, a folder the command makes before
    it writes (a run's ``--out``), is checked for its name only.

    Raises
    ------
    OutputError
        Naming the path and the rule it breaks.
    """
    out = Path(out)
    if out.suffix != suffix:
        raise OutputError(f"{out}: {option} takes a {suffix} file (a name ending in "
                          f"{suffix}), so that no other file is written over")
    for i in inputs:
        if Path(i).exists() and out.exists() and out.resolve() == Path(i).resolve():
            raise OutputError(f"{out}: {option} would write over {i}, which this command "
                              "reads: choose another name")
    if out.is_dir():
        raise OutputError(f"{out}: {option} names a folder: give a file name")
    if out.exists() and not replace:
        raise OutputError(f"{out}: exists: choose another {option}, or delete it first")
    if made is not None and Path(os.path.abspath(out)).is_relative_to(os.path.abspath(made)):
        return out
    folder = out.parent
    if not folder.is_dir():
        raise OutputError(f"{out}: {option}'s folder {folder} does not exist")
    existed = out.exists()
    try:        # (os.access says yes to root where the file system says no: /proc)
        with out.open("ab"):
            pass
    except OSError as exc:
        raise OutputError(f"{out}: cannot be written ({exc.strerror or exc})") from None
    if not existed:
        out.unlink()
    return out
