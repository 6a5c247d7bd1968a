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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv``; returns the exit code."""
    args = build_parser().parse_args(argv)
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
