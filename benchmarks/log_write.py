"""Speed of logging a run's trace to MCAP: the old write path (the ``mcap``
package's ``Writer``, as ``netsim/logs/writer.py`` used it) against the new
one (``netsim/logs/mcapfile.py``'s ``ChunkWriter``), on the same records.

The trace records of a run of an experiment file (default: thesis 6.4 on
the E-PUCK replica, its full duration) are recorded once, with the simulated
times of the logger's flushes. Then each side logs them through the same
:class:`~netsim.logs.writer.McapLogger` (job folding, topics, the wall-clock
side file, orjson, the writer), flushing where the run flushed, and closes
the file; only the writer class differs. The sides alternate (old, new, old,
...), each timed in CPU time (``time.process_time``) from the first record to
the closed file; prints the medians and the ratio, and checks that both
wrote the same bytes.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _path import recorded_run_parser  # (benchmarks/dpc.py must not shadow the dpc package)

import numpy as np  # noqa: E402
from mcap.writer import CompressionType, Writer  # noqa: E402

from netsim.core.trace import TraceRecord  # noqa: E402
from netsim.experiments.runner import run_experiment  # noqa: E402
from netsim.logs import writer as writer_module  # noqa: E402



def old_writer(stream):
    """The write path before: mcap's Writer, chunks ended only by flushes."""
    return Writer(stream, compression=CompressionType.ZSTD, chunk_size=1 << 30)


def record_trace(path: Path, duration_s: float | None) -> tuple[list, list[int]]:
    """Run the file (with its log); every trace record the logger got, and
    the indexes of the records before which it flushed."""
    records: list[TraceRecord] = []
    flushes: list[int] = []
    on_records, flush = writer_module.McapLogger._on_records, writer_module.McapLogger.flush

    def rec_on_records(self, batch):
        records.extend(batch)
        on_records(self, batch)

    def rec_flush(self):
        self._trace.drain()      # (flush drains first: the records before it)
        flushes.append(len(records))
        flush(self)

    writer_module.McapLogger._on_records = rec_on_records
    writer_module.McapLogger.flush = rec_flush
    overrides = {("outputs", "figures"): False}
    if duration_s is not None:
        overrides[("duration_s",)] = duration_s
    try:
        with tempfile.TemporaryDirectory() as tmp:
            run_experiment(path, tmp, 0, overrides, progress=False)
    finally:
        writer_module.McapLogger._on_records = on_records
        writer_module.McapLogger.flush = flush
    return records, flushes


class _Sim:
    """What McapLogger asks of a simulation: a trace to subscribe to (and
    drain: the replay hands the records over itself) and a periodic flush
    (done here by the replay)."""

    class trace:  # noqa: N801
        @staticmethod
        def subscribe(listener, kinds=None, batched=False) -> None:
            pass

        @staticmethod
        def drain() -> None:
            pass

    @staticmethod
    def every(*args, **kwargs) -> None:
        pass


def log_once(records: list, flushes: list[int], out: Path, factory) -> tuple[float, bytes]:
    """CPU time of logging ``records`` to ``out`` with the writer ``factory``."""
    saved = writer_module.ChunkWriter
    writer_module.ChunkWriter = factory
    try:
        t0 = time.process_time()
        logger = writer_module.McapLogger(_Sim(), out, {"seed": "0"}, {"run.yaml": b"x" * 2000})
        at = 0
        for i in flushes:       # the run's drains: one per flush
            logger._on_records(records[at:i])
            logger.flush()
            at = i
        logger._on_records(records[at:])
        logger.close()
        spent = time.process_time() - t0
    finally:
        writer_module.ChunkWriter = saved
    return spent, out.read_bytes()


def main() -> None:
    parser = recorded_run_parser(__doc__)
    parser.add_argument("--repeat", type=int, default=7, help="runs of each side")
    args = parser.parse_args()
    records, flushes = record_trace(Path(args.file), args.duration)
    sides = {"old: mcap.writer.Writer": old_writer, "new: ChunkWriter": writer_module.ChunkWriter}
    times: dict[str, list[float]] = {k: [] for k in sides}
    outputs: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat + 1):   # the first round warms both sides, untimed
            for label, factory in sides.items():
                spent, data = log_once(records, flushes, Path(tmp) / "run.mcap", factory)
                if k:
                    times[label].append(spent)
                outputs[label] = data
    old, new = (float(np.median(t)) for t in times.values())
    same = len(set(outputs.values())) == 1
    print(f"{len(records)} trace records of {Path(args.file).name}, {len(flushes)} flushes, "
          f"{len(outputs[next(iter(sides))]):,} bytes of MCAP; CPU time of the whole logging "
          f"path, interleaved, median of {args.repeat}")
    for label, t in times.items():
        print(f"{label:24s}: median {1e3 * float(np.median(t)):8.1f} ms "
              f"({1e6 * float(np.median(t)) / len(records):.2f} us per record)")
    print(f"old / new: {old / new:.2f}x faster; same bytes: {'yes' if same else 'NO'}")
    if not same:
        raise SystemExit("the two write paths wrote different files")


if __name__ == "__main__":
    main()
