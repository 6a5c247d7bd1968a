"""``netsim sweep``: the command (:func:`main`, called by :mod:`netsim.cli`)
and what its ``--dry-run`` prints (:func:`describe`)."""
from __future__ import annotations

import sys
from typing import Any

from ..errors import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, UsageError
from .loading import load_sweep
from .runner import run_sweep
from .runs import Sweep
from .seeds import run_seed


def describe(sweep: Sweep) -> str:
    """What ``--dry-run`` prints: the expansion, without running anything."""
    lines = [f"{sweep.file}: {sweep.spec.name}",
             f"  {len(sweep.points)} points x {len(sweep.variants)} variants "
             f"({', '.join(sweep.variants)}) x {sweep.spec.replicates} replicates "
             f"= {len(sweep.runs)} runs; sweep seed {sweep.spec.seed}"]
    for path in sweep.parameters:
        values = sweep.grid[path][0] if path in sweep.grid else sweep.sampled[path]
        shown = ", ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in values[:8])
        more = f", ... ({len(values)} values)" if len(values) > 8 else ""
        how = "sampled" if path in sweep.sampled else (
            f"group {sweep.grid[path][1]}" if sweep.grid[path][1] else "grid")
        lines.append(f"  {path} ({how}): {shown}{more}")
    for v, exp in sweep.experiments.items():
        sets = ", ".join(f"{k}={val!r}" for k, val in sweep.variant_sets[v].items())
        lines.append(f"  variant {v}: {exp}" + (f" with {sets}" if sets else ""))
    seeds = ", ".join(str(run_seed(sweep.spec.seed, r)) for r in range(
        min(3, sweep.spec.replicates)))
    lines.append(f"  seeds of replicates 0, 1, 2: {seeds}")
    return "\n".join(lines)


def main(args: Any) -> int:
    """``netsim sweep`` (called by :mod:`netsim.cli` with its parsed arguments);
    returns the exit status. Errors propagate: the command line reports them
    (:func:`netsim.errors.exit_status`)."""
    if not args.dry_run and not args.out:
        print("netsim sweep: error: --out DIR is required (or --dry-run)", file=sys.stderr)
        return EXIT_USAGE
    if args.retry_failed and not args.resume:
        raise UsageError("--retry-failed runs a resumed sweep's failed runs again: use it "
                         "with --resume")
    if args.dry_run:
        print(describe(load_sweep(args.file, args.set, args.replicates)))
        return EXIT_OK
    try:
        o = run_sweep(args.file, args.out, workers=args.workers, scheduler=args.scheduler,
                      resume=args.resume, retry_failed=args.retry_failed,
                      keep_logs=args.keep_logs, overrides=args.set,
                      replicates=args.replicates, progress=not args.quiet, force=args.force)
    except KeyboardInterrupt:
        print(f"\ninterrupted; the finished runs are in {args.out}/journal.jsonl and "
              f"summary.parquet; --resume continues", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"{args.file}: {o.ok} ok, {o.failed} failed of {o.total} runs ({o.ran} run now, "
          f"{o.skipped} done before) in {o.wall_s:.1f} s -> {o.out}/summary.parquet")
    return EXIT_OK
