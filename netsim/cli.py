"""The ``netsim`` command line."""
from __future__ import annotations

import argparse
import sys
from typing import Sequence


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="netsim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("example", help="run a built-in example and print its summary")
    ex.add_argument("name", choices=["servo-can"], help="which example")
    ex.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    ex.add_argument("--seed", type=int, default=0)
    ex.add_argument("--no-interference", action="store_true",
                    help="servo-can: leave the interfering node out")
    va = sub.add_parser("validate", help="check experiment files; exit 1 with every error")
    va.add_argument("files", nargs="+")
    ru = sub.add_parser("run", help="run an experiment: DIR/run.mcap, metrics.json, figures/")
    ru.add_argument("file")
    ru.add_argument("--out", required=True, help="output folder")
    ru.add_argument("--seed", type=int, default=None)
    ru.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    ru.add_argument("--quiet", action="store_true", help="no progress bar")
    ru.add_argument("--live", action="store_true",
                    help="stream to a Rerun viewer while running (spawned unless --connect)")
    ru.add_argument("--connect", default=None, metavar="URL",
                    help="stream live to this viewer or proxy, e.g. "
                         "rerun+http://127.0.0.1:9876/proxy (implies --live)")
    ru.add_argument("--live-rrd", default=None, metavar="FILE",
                    help="save the live stream to this .rrd (implies --live)")
    rp = sub.add_parser("replay", help="convert an MCAP log to Rerun; open it or write an .rrd")
    rp.add_argument("log")
    rp.add_argument("--rrd", default=None, help="only write this .rrd file")
    de = sub.add_parser("design", help="print the DPC design report of an experiment file")
    de.add_argument("file")
    de.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    sw = sub.add_parser("sweep", help="run a Monte-Carlo sweep file: DIR/journal.jsonl, "
                        "summary.parquet (docs/sweep.md)")
    sw.add_argument("file")
    sw.add_argument("--out", default=None, help="output folder (required unless --dry-run)")
    sw.add_argument("--workers", type=int, default=None,
                    help="local worker processes (default: one per core; 0: in this process)")
    sw.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="run on this Dask distributed scheduler instead")
    sw.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    sw.add_argument("--retry-failed", action="store_true",
                    help="with --resume: run the failed runs again too")
    sw.add_argument("--keep-logs", action="store_true",
                    help="keep each run's run.mcap and metrics.json in DIR/runs/RUN_ID/")
    sw.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a field of every variant's experiment")
    sw.add_argument("--replicates", type=int, default=None, help="replace the file's replicates")
    sw.add_argument("--dry-run", action="store_true",
                    help="validate and print the runs, run nothing")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    rr = sub.add_parser("report", help="tables (means, CIs, paired differences) and plots "
                        "of a sweep's summary.parquet")
    rr.add_argument("dir")
    rr.add_argument("--metric", action="append", default=[], metavar="EXPR",
                    help="a metric path or max/min/sum/mean(pattern); repeatable")
    rr.add_argument("--confidence", type=float, default=0.95, help="level of the intervals")
    rr.add_argument("--no-plots", action="store_true", help="tables only")
    return parser


def _no_display() -> bool:
    """A Linux machine without a display, where a spawned viewer cannot open."""
    import os

    return sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


NO_DISPLAY = ("no display to open a Rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset): "
              "{hint}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv``; returns the exit code."""
    args = build_parser().parse_args(argv)
    if args.command == "run" and args.live and not (args.connect or args.live_rrd) \
            and _no_display():
        print(NO_DISPLAY.format(hint="stream with --connect URL to a viewer elsewhere, or "
                                     "save the stream with --live-rrd FILE"), file=sys.stderr)
        return 2
    if args.command == "replay" and args.rrd is None and _no_display():
        print(NO_DISPLAY.format(hint="write a file with --rrd OUT.rrd and open it where "
                                     "there is one"), file=sys.stderr)
        return 2
    if args.command == "run":
        from .errors import SetupError
        from .experiments.issues import ExperimentError
        from .experiments.runner import run_experiment
        from .experiments.validation import parse_override

        try:
            overrides = dict(parse_override(s) for s in args.set)
            metrics = run_experiment(args.file, args.out, args.seed, overrides,
                                     progress=not args.quiet, live=args.live,
                                     live_url=args.connect, live_rrd=args.live_rrd)
        except ExperimentError as exc:
            print(str(exc), file=sys.stderr)
            return 1
        except SetupError as exc:
            print(f"{args.file}: cannot run: {exc}", file=sys.stderr)
            return 1
        run = metrics["run"]
        print(f"{args.file}: {run['simulated_s']:g} simulated s in {run['wall_s']:.1f} s, "
              f"{run['log_messages']} log messages -> {args.out}")
        return 130 if run["interrupted"] else 0
    if args.command == "replay":
        from .views.replay import mcap_to_rrd

        rows = mcap_to_rrd(args.log, args.rrd, spawn=args.rrd is None)
        print(f"{args.log}: {len(rows)} series, {sum(rows.values())} rows"
              + (f" -> {args.rrd}" if args.rrd else ""))
        return 0
    if args.command in ("validate", "design"):
        from .experiments.issues import ExperimentError
        from .experiments.validation import parse_override, validate

        files = args.files if args.command == "validate" else [args.file]
        failed = False
        for path in files:
            try:
                overrides = dict(parse_override(s) for s in getattr(args, "set", []))
                exp, plugin, params = validate(path, overrides)
            except ExperimentError as exc:
                print(str(exc), file=sys.stderr)
                failed = True
                continue
            except (OSError, ValueError) as exc:
                print(f"{path}: {exc}", file=sys.stderr)
                failed = True
                continue
            if args.command == "validate":
                print(f"{path}: ok ({exp.name})")
            else:
                text = plugin.design_report(params)   # the report belongs to the plug-in
                if text is None:
                    print(f"{path}: setup {type(plugin).__name__} has no design report",
                          file=sys.stderr)
                    failed = True
                else:
                    print(text)
        return 1 if failed else 0
    if args.command == "sweep":
        from .sweeps.sweep_command import main as sweep_main
        return sweep_main(args)
    if args.command == "report":
        from .sweeps.report_command import main as report_main
        return report_main(args)
    if args.command == "example":
        from .examples import servo_can
        result = servo_can.run(duration_s=args.duration, seed=args.seed,
                               interference=not args.no_interference)
        print(result.summary())
        return 0
    return 2


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    entry()
