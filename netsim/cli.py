"""The ``netsim`` command line: parsing arguments and calling the layers.

Every command returns an exit status of :mod:`netsim.errors` (the table is in
docs/cli.md). Whatever a command raises is reported in one place,
:func:`report_error`: one line per problem, never a traceback for a user's
mistake; an internal error (an exception that is not a
:class:`~netsim.errors.NetsimError`) gets one line naming the file its
traceback was saved to, or the traceback itself with ``--debug``.

Why this module is long: every command's arguments and help texts live in
one parser (:func:`build_parser`), with the checks that come before any
work (no viewer installed, no display), so that ``--help`` and docs/cli.md
list what each command accepts in one place; the commands themselves are
thin calls into the layers.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import traceback
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import (EXIT_CANNOT_RUN, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK,
                     EXIT_USAGE, LogError, NetsimError, OutputError, ReportError, SweepError,
                     RegistryError, UsageError, ValidationError, exit_status, interrupt_hook)

DESCRIPTION = ("Discrete-event co-simulation of networked control systems: check, design, "
               "run and replay experiment files, run Monte-Carlo sweeps and report on them "
               "(docs/cli.md).")
#: What ``netsim CMD --help`` says each command does (also its line in ``netsim --help``).
COMMAND_HELP = {
    "example": "run a built-in example and print its summary",
    "validate": "check experiment and sweep files; every problem as file:line:column",
    "run": "run an experiment: DIR/run.mcap, metrics.json, figures/",
    "replay": "convert a netsim MCAP log to Rerun; open it or write an .rrd",
    "recover": "make the log of a killed run a complete MCAP file that any MCAP reader opens",
    "design": "print the design report of an experiment file; exit 3 if it is infeasible",
    "sweep": "run a Monte-Carlo sweep file: DIR/journal.jsonl, summary.parquet (docs/sweep.md)",
    "report": "tables (means, CIs, paired differences) and plots of a sweep's summary.parquet; "
              "with --rrd, its worst runs in Rerun",
}
SET_HELP = ("override a field of the experiment, the value read as YAML "
            "(setup.design.kaux_decay=0.98, setup.x0_deviation.4=100); repeatable")
NO_DISPLAY = ("no display to open a Rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset): "
              "{hint}")


def _version() -> str:
    try:
        return importlib_metadata.version("netsim")
    except importlib_metadata.PackageNotFoundError:   # a source tree that is not installed
        from . import __version__
        return __version__


def _set_text(text: str) -> str:
    """An argparse type: a ``--set`` that parses (``key.path=value``, the
    value valid YAML); the text itself, which the commands parse again."""
    from .experiments.validation import parse_override

    try:
        parse_override(text)
    except ValidationError as exc:      # (a value's YAML is read by a file's rules)
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _count(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer of at least ``minimum``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


def _number(low: float, high: float | None = None, inclusive: bool = False
            ) -> Callable[[str], float]:
    """An argparse type: a number above ``low`` (and below ``high``), or from
    ``low`` to ``high`` if ``inclusive``."""
    above, below = ((lambda v: v >= low), (lambda v: high is None or v <= high)) if inclusive \
        else ((lambda v: v > low), (lambda v: high is None or v < high))
    gt, lt = (">=", "<=") if inclusive else (">", "<")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (above(value) and below(value)):
            raise argparse.ArgumentTypeError(
                f"must be {gt} {low:g}" + (f" and {lt} {high:g}" if high is not None else "")
                + f", got {value:g}")
        return value

    return parse


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command; every argument has its help text."""
    parser = argparse.ArgumentParser(prog="netsim", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"netsim {_version()}",
                        help="print netsim's version and exit")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help="on an error, print its traceback too (an internal error's is "
                             "otherwise saved to a file)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                title="commands",
                                help="one of these; netsim COMMAND --help tells more")

    def command(name: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=COMMAND_HELP[name], description=COMMAND_HELP[name],
                              parents=[common])

    ex = command("example")
    ex.add_argument("name", help="which example: servo-can, threeservos, servo, monitor or "
                                 "networked (after TrueTime's; docs/cli.md)")
    ex.add_argument("--mode", help="the example's variant (its first one by default): "
                                   "threeservos dm, edf, edf-kill, edf-skip, cbs, tbs; servo "
                                   "periodic, sleep, timer; monitor inheritance, "
                                   "no-inheritance; networked csma-cd, can; servo-can "
                                   "interference, quiet")
    ex.add_argument("--duration", type=_number(0.0), default=None,
                    help="simulated seconds (default: the example's own)")
    ex.add_argument("--seed", type=_count(0), default=0, help="the simulation's seed")
    ex.add_argument("--no-interference", action="store_true",
                    help="servo-can: leave the interfering node out (--mode quiet)")
    ex.add_argument("--share", type=_number(0.0, 1.0, inclusive=True), default=None,
                    help="networked: the interfering node's share of the bandwidth, 0 to 1 "
                         "(default 0)")
    ex.add_argument("--cpu-load", type=_number(0.0, 1.0, inclusive=True), default=None,
                    help="networked: the dummy task's share of the controller's CPU, 0 to 1 "
                         "(default 0)")
    va = command("validate")
    va.add_argument("files", nargs="+", metavar="FILE", help="experiment files")
    ru = command("run")
    ru.add_argument("file", help="the experiment file")
    ru.add_argument("--out", required=True, metavar="DIR",
                    help="output folder: new or empty (see --force)")
    ru.add_argument("--force", action="store_true",
                    help="clear --out first if it is not empty")
    ru.add_argument("--seed", type=_count(0), default=None, help="replace the file's seed")
    ru.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    type=_set_text, help=SET_HELP)
    ru.add_argument("--quiet", action="store_true", help="no progress bar")
    ru.add_argument("--live", action="store_true",
                    help="stream to a Rerun viewer while running (spawned unless --connect)")
    ru.add_argument("--connect", default=None, metavar="URL",
                    help="stream live to this viewer or proxy, e.g. "
                         "rerun+http://127.0.0.1:9876/proxy (implies --live)")
    ru.add_argument("--live-rrd", default=None, metavar="FILE",
                    help="save the live stream to this .rrd (implies --live)")
    rp = command("replay")
    rp.add_argument("log", help="a run's MCAP log (DIR/run.mcap)")
    rp.add_argument("--rrd", default=None, metavar="FILE",
                    help="only write this .rrd file (no viewer)")
    rc = command("recover")
    rc.add_argument("log", help="the MCAP log of a run that was killed")
    rc.add_argument("--out", default=None, metavar="FILE",
                    help="where to write the complete log (default: RUN.recovered.mcap "
                         "beside it)")
    de = command("design")
    de.add_argument("file", help="the experiment file")
    de.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    type=_set_text, help=SET_HELP)
    sw = command("sweep")
    sw.add_argument("file", help="the sweep file")
    sw.add_argument("--out", default=None, metavar="DIR",
                    help="output folder (required unless --dry-run): new or empty, "
                         "or a sweep's with --resume")
    sw.add_argument("--workers", type=_count(0), default=None, metavar="N",
                    help="local worker processes (default: one per core; 0: in this process)")
    sw.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="run on this Dask distributed scheduler instead")
    again = sw.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="continue the sweep in --out (it must be there)")
    again.add_argument("--force", action="store_true",
                       help="clear --out first if it is not empty (even of a sweep)")
    sw.add_argument("--retry-failed", action="store_true",
                    help="with --resume: run the failed runs again too")
    sw.add_argument("--keep-logs", action="store_true",
                    help="keep each run's run.mcap and metrics.json in DIR/runs/RUN_ID/")
    sw.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    type=_set_text, help="override a field of every variant's experiment, "
                                         "the value read as YAML; repeatable")
    sw.add_argument("--replicates", type=_count(1), default=None, metavar="N",
                    help="replace the file's replicates")
    sw.add_argument("--dry-run", action="store_true",
                    help="validate and print the runs, run nothing")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    rr = command("report")
    rr.add_argument("dir", help="a sweep's output folder")
    rr.add_argument("--metric", action="append", default=[], metavar="EXPR",
                    help="a metric path or max/min/sum/mean(pattern); repeatable")
    rr.add_argument("--confidence", type=_number(0.0, 1.0), default=0.95,
                    help="level of the intervals (default 0.95)")
    rr.add_argument("--no-plots", action="store_true", help="tables only")
    rr.add_argument("--rrd", nargs="?", const="", default=None, metavar="OUT.rrd",
                    help="also write the sweep view: chosen runs overlaid in one Rerun "
                         "recording (default DIR/report/sweep.rrd; the runs need "
                         "sweep --keep-logs)")
    rr.add_argument("--runs", action="append", default=[], metavar="RUN_ID[,RUN_ID...]",
                    help="with --rrd: these runs (p000-dpc-r003) instead of the worst of "
                         "each variant by the first --metric; repeatable")
    return parser


def _no_viewer(what: str) -> bool:
    """rerun-sdk is missing: said in one line (True)."""
    from .views.available import missing_viewer

    message = missing_viewer(what)
    if message:
        print(message, file=sys.stderr)
    return message is not None


def _no_display() -> bool:
    """A Linux machine without a display, where a spawned viewer cannot open."""
    return sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _overrides(file: str, texts: list[str]) -> dict[tuple, Any]:
    """The ``--set`` overrides of ``file``, each path checked against it: a
    path the file does not have (an index past a list's end, a field inside
    a number) is a :class:`UsageError`, before anything runs."""
    import copy

    from .experiments import load_yaml, parse_override, parse_overrides, set_path

    overrides = parse_overrides(texts)
    if overrides:
        data, _ = load_yaml(file)
        given = {parse_override(t)[0]: t for t in texts}    # each path's last text
        for loc, value in overrides.items():
            try:
                set_path(copy.deepcopy(data), loc, value)
            except (IndexError, KeyError, TypeError, AttributeError) as exc:
                raise UsageError(f"--set {given[loc]}: {file} has no such path "
                                 f"({type(exc).__name__}: {exc})") from None
    return overrides


def _run(args: argparse.Namespace) -> int:
    from .experiments.runner import run_experiment

    if (args.live or args.connect or args.live_rrd) and _no_viewer("netsim run --live"):
        return EXIT_USAGE
    if args.live and not (args.connect or args.live_rrd) and _no_display():
        print(NO_DISPLAY.format(hint="stream with --connect URL to a viewer elsewhere, or "
                                     "save the stream with --live-rrd FILE"), file=sys.stderr)
        return EXIT_USAGE
    overrides = _overrides(args.file, args.set)
    if args.seed is not None and ("seed",) in overrides:    # (the --seed won, silently)
        raise UsageError("--seed and --set seed= both set the seed: give one")
    metrics = run_experiment(args.file, args.out, args.seed, overrides, command_line=True,
                             progress=not args.quiet, live=args.live, live_url=args.connect,
                             live_rrd=args.live_rrd, force=args.force)
    run = metrics["run"]
    print(f"{args.file}: {run['simulated_s']:g} simulated s in {run['wall_s']:.1f} s, "
          f"{run['log_messages']} log messages -> {args.out}")
    return EXIT_INTERRUPTED if run["interrupted"] else EXIT_OK


def _validate(args: argparse.Namespace) -> int:
    from .experiments import load_yaml
    from .experiments.validation import validate
    from .sweeps.loading import load_sweep

    status = EXIT_OK
    for path in args.files:       # every file, each problem reported
        try:
            data, _ = load_yaml(path)
            # a sweep file names a base experiment and has no setup of its own
            if isinstance(data, dict) and "base" in data and "setup" not in data:
                sweep = load_sweep(path)
                print(f"{path}: ok (sweep {sweep.spec.name!r}, {len(sweep.runs)} runs)")
                continue
            exp, _, _ = validate(path)
        except (NetsimError, OSError) as exc:
            status = max(status, report_error(exc, args, path))
            continue
        print(f"{path}: ok ({exp.name})")
    return status


def _design(args: argparse.Namespace) -> int:
    from .experiments.validation import validate

    _, plugin, params = validate(args.file, _overrides(args.file, args.set), command_line=True)
    report = plugin.design_report(params)   # the report belongs to the plug-in
    if report is None:
        print(f"{args.file}: setup {type(plugin).__name__} has no design report",
              file=sys.stderr)
        return EXIT_INVALID
    print(report.text)
    if not report.feasible:
        print(f"{args.file}: the design is infeasible (above: which set is empty and by how "
              "much)", file=sys.stderr)
        return EXIT_CANNOT_RUN
    return EXIT_OK


def _replay(args: argparse.Namespace) -> int:
    from .experiments.out_dir import check_out_file
    from .logs import check_log, wall_clock_file
    from .views.replay import mcap_to_rrd

    # The file first: a wrong file is the user's first mistake to hear about,
    # whatever the display.
    info = check_log(args.log)
    if args.rrd is not None:
        check_out_file(args.rrd, ".rrd", "--rrd", [args.log, wall_clock_file(args.log)])
    if _no_viewer("netsim replay"):
        return EXIT_USAGE
    if args.rrd is None and _no_display():
        print(NO_DISPLAY.format(hint="write a file with --rrd OUT.rrd and open it where "
                                     "there is one"), file=sys.stderr)
        return EXIT_USAGE
    rows = mcap_to_rrd(args.log, args.rrd, spawn=args.rrd is None)
    print(f"{args.log}: {len(rows)} series, {sum(rows.values())} rows"
          + (f" -> {args.rrd}" if args.rrd else ""))
    if not info.complete:
        print(f"{args.log}: the log is truncated (its run was killed): replayed up to its "
              f"last whole chunk; `netsim recover {args.log}` makes a complete copy that "
              "other MCAP readers open", file=sys.stderr)
    return EXIT_OK


def _recover(args: argparse.Namespace) -> int:
    from .experiments.out_dir import check_out_file
    from .logs import check_log, records, recover_log, recovered_path, wall_clock_file

    out = args.out if args.out is not None else recovered_path(args.log)
    # another log is never written over; the copy this command made before is
    check_out_file(out, ".mcap", "--out", [args.log, wall_clock_file(args.log)],
                   replace=Path(out).resolve() == recovered_path(args.log).resolve())
    if check_log(args.log).complete:
        for _ in records(args.log):     # every record readable, or LogError: damaged
            pass
        print(f"{args.log}: complete (its writer closed it): nothing to recover")
        return EXIT_OK
    out, messages = recover_log(args.log, args.out)
    print(f"{args.log}: {messages} messages up to the last whole chunk -> {out}")
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from .sweeps.sweep_command import main as sweep_main
    return sweep_main(args)


def _report(args: argparse.Namespace) -> int:
    from .sweeps.report_command import main as report_main

    if args.rrd is not None and _no_viewer("netsim report --rrd"):
        return EXIT_USAGE
    return report_main(args)


def _example(args: argparse.Namespace) -> int:
    from .examples import example_registry
    try:
        example = example_registry.get(args.name)()
    except RegistryError as exc:
        raise UsageError(str(exc).strip("'\"")) from None
    if args.no_interference and args.mode not in (None, "quiet"):
        raise UsageError(f"--no-interference is --mode quiet: not with --mode {args.mode}")
    mode = "quiet" if args.no_interference else args.mode
    mode = example.check_mode(mode)
    given = {k: v for k, v in (("share", args.share), ("cpu_load", args.cpu_load))
             if v is not None}
    options = example.check_options(given)
    duration_s = example.check_duration(args.duration)
    print(example.run(mode, duration_s, args.seed, **options).summary())
    return EXIT_OK


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "example": _example, "validate": _validate, "run": _run, "replay": _replay,
    "recover": _recover, "design": _design, "sweep": _sweep, "report": _report}
#: The argument each command's messages start with (what the error is about).
SUBJECTS = {"example": "name", "validate": "files", "run": "file", "replay": "log",
            "recover": "log", "design": "file", "sweep": "file", "report": "dir"}
#: Errors whose message starts with the file or folder it is about.
SELF_LOCATED = (ValidationError, LogError, SweepError, ReportError, OutputError)


def error_message(exc: BaseException, command: str, subject: str) -> str:
    """The message of an error that stops ``netsim COMMAND`` (about the file
    ``subject``): one line, or one per located problem."""
    status = exit_status(exc)
    if isinstance(exc, KeyboardInterrupt):
        return f"{subject}: interrupted"
    if isinstance(exc, UsageError):
        return f"netsim {command}: error: {exc}"
    if status == EXIT_CANNOT_RUN:
        return f"{subject}: cannot run: {exc}"
    if isinstance(exc, SELF_LOCATED):
        return str(exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return f"{subject}: {exc}"


def report_error(exc: BaseException, args: argparse.Namespace, subject: str | None = None
                 ) -> int:
    """Report the error ``exc`` that stopped ``args.command``; returns its exit
    status (:func:`netsim.errors.exit_status`).

    An internal error's traceback goes to a file in the temporary folder,
    whose name the message gives; ``--debug`` prints every error's traceback.
    """
    status = exit_status(exc)
    if subject is None:
        value = getattr(args, SUBJECTS[args.command])
        subject = " ".join(value) if isinstance(value, list) else str(value)
    if args.debug:
        traceback.print_exception(exc, file=sys.stderr)
    if status != EXIT_INTERNAL:
        print(error_message(exc, args.command, subject), file=sys.stderr)
        return status
    first = (str(exc).splitlines() or [""])[0]
    where = "printed above"
    if not args.debug:
        fd, name = tempfile.mkstemp(prefix=f"netsim-{args.command}-", suffix=".traceback.txt")
        with os.fdopen(fd, "w") as fh:
            fh.write(f"netsim {' '.join(args.argv)}\n")
            traceback.print_exception(exc, file=fh)
        where = f"saved to {name}"
    print(f"{subject}: internal error (a bug in netsim or a plug-in, not in your input): "
          f"{type(exc).__name__}: {first}; traceback {where}", file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit
    status, also for argparse's own errors (2), ``--help`` and ``--version`` (0)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    except KeyboardInterrupt:
        print("netsim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    args.argv = argv        # for the traceback file of an internal error
    try:
        return COMMANDS[args.command](args)
    except (Exception, KeyboardInterrupt) as exc:   # noqa: BLE001 - reported, by class
        return report_error(exc, args)


def entry() -> None:
    """Console-script entry point. Ctrl-C before :func:`main`'s handlers (the
    imports of ``netsim`` itself are covered by its own hook) is told in one
    line too (:func:`netsim.errors.interrupt_hook`)."""
    sys.excepthook = interrupt_hook(sys.excepthook)
    sys.exit(main())


if __name__ == "__main__":
    entry()
