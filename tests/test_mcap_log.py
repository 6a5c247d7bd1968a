"""MCAP logs: read back, byte-identical for the same seed, readable after a kill."""
import io
import random
import subprocess
import sys

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from netsim.examples import servo_can
from netsim.logs import McapLogger, read_log, read_metadata
from netsim.logs import writer as writer_module
from netsim.logs.mcapfile import ChunkWriter
from procs import ENV, kill_once_written


def logged_run(path, seed, duration_s=0.5, task_events="records"):
    sim, _ = servo_can.build(seed=seed)
    log = McapLogger(sim, path, metadata={"seed": seed},
                     attachments={"experiment.yaml": b"x: 1\n"}, task_events=task_events)
    sim.run(duration_s)
    log.close()
    return sim


def test_log_reads_back_every_record(tmp_path):
    sim = logged_run(tmp_path / "run.mcap", seed=3)
    msgs = list(read_log(tmp_path / "run.mcap"))
    assert len(msgs) == len(sim.trace) > 1000
    for (topic, t_ns, payload), rec in zip(msgs, sim.trace.records):
        assert t_ns == rec.time_ns and payload["kind"] == rec.kind
    topics = {m[0] for m in msgs}
    assert {"/net/can/packets", "/sensor/sensor/sample", "/tasks/controller/hog"} <= topics
    assert read_metadata(tmp_path / "run.mcap") == {"seed": "3"}


def test_job_messages_hold_every_jobs_timing(tmp_path):
    """The default: one ``job`` message per finished job, with the times of its
    release, start and finish records and its preemptions."""
    sim = logged_run(tmp_path / "run.mcap", seed=3, task_events="jobs")
    jobs = [(t, p) for t, _, p in ((m[0], m[1], m[2]) for m in read_log(tmp_path / "run.mcap"))
            if p["kind"] == "job"]
    finished = {(r.source, r.data["job"]): r for r in sim.trace.of_kind("finish")}
    assert len(jobs) == len(finished) > 300
    for topic, p in jobs:
        source = topic[len("/tasks/"):]
        fin = finished[(source, p["job"])]
        rel = next(r for r in sim.trace.of_kind("release")
                   if r.source == source and r.data["job"] == p["job"])
        assert (p["release_s"], p["finish_s"]) == (rel.time_s, fin.time_s)
        assert p["response_s"] == fin.data["response_s"]
        assert p["preemptions"] == sum(1 for r in sim.trace.of_kind("preempt")
                                       if r.source == source and r.data["job"] == p["job"])
    assert sum(p["preemptions"] for _, p in jobs) > 0     # the servo example preempts
    others = sum(1 for r in sim.trace.records if r.kind not in
                 ("release", "start", "finish", "preempt", "resume"))
    assert sum(1 for _ in read_log(tmp_path / "run.mcap")) == len(jobs) + others


def test_same_seed_gives_byte_identical_logs(tmp_path):
    logged_run(tmp_path / "a.mcap", seed=5)
    logged_run(tmp_path / "b.mcap", seed=5)
    logged_run(tmp_path / "c.mcap", seed=6)
    a, b, c = ((tmp_path / n).read_bytes() for n in ("a.mcap", "b.mcap", "c.mcap"))
    assert a == b and a != c


def test_a_killed_run_keeps_its_flushed_chunks(tmp_path):
    path = tmp_path / "killed.mcap"
    code = ("from netsim.examples import servo_can\n"
            "from netsim.logs import McapLogger\n"
            "sim, _ = servo_can.build(seed=1)\n"
            f"log = McapLogger(sim, r'{path}', flush_period_s=0.5, task_events='records')\n"
            "sim.run(10_000.0)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], env=ENV)
    kill_once_written(proc, path, 200_000, timeout_s=60)
    msgs = list(read_log(path))
    assert len(msgs) > 1000
    # the file holds exactly the records up to one of the flushes (every 0.5 s) ...
    last_s = msgs[-1][1] / 1e9
    sim, _ = servo_can.build(seed=1)
    sim.run(last_s + 1.0)
    ref = sim.trace.records
    flush_counts = {sum(1 for r in ref if r.time_s <= 0.5 * k + 1e-12)
                    for k in range(1, 2 * int(last_s) + 4)}
    assert len(msgs) in flush_counts
    # ... and they are the run's records, in order
    for (topic, t_ns, payload), rec in zip(msgs, ref):
        assert t_ns == rec.time_ns and payload["kind"] == rec.kind


def _writer_calls(seed):
    """A random sequence of writer calls: schemas and channels registered
    between messages, flushes (some with an empty chunk), times that go back."""
    rng = random.Random(seed)
    calls = [("add_metadata", "run", {"seed": str(seed)}),
             ("add_attachment", 0, 0, "a.yaml", "application/octet-stream", b"x" * seed)]
    schemas = channels = t = 0
    for _ in range(rng.randint(0, 300)):
        p = rng.random()
        if p < 0.05 or channels == 0:
            schemas += 1
            calls.append(("register_schema", f"s{schemas}", "jsonschema", b"{}"))
            channels += 1
            calls.append(("register_channel", f"/t{channels}", "json", schemas))
        elif p < 0.1:
            calls.append(("flush",))
        else:
            t = max(0, t + rng.choice([0, 1000, 10 ** 9]) - rng.choice([0] * 9 + [500]))
            calls.append(("add_message", rng.randint(1, channels), t,
                          rng.randbytes(rng.randint(0, 60)), t, len(calls)))
    return calls


def _write(writer, calls):
    writer.start(profile="", library="netsim")
    for name, *args in calls:
        getattr(writer, name)(*args)
    writer.finish()


def test_chunk_writer_writes_the_bytes_of_mcaps_writer():
    """netsim's fast MCAP writer gives the same file as the mcap package's
    Writer (zstd, chunks ended by flushes) for the same calls, and mcap's
    own reader (with CRC checks) reads it."""
    for seed in range(60):
        calls = _writer_calls(seed)
        ours, theirs = io.BytesIO(), io.BytesIO()
        _write(ChunkWriter(ours), calls)
        _write(Writer(theirs, compression=CompressionType.ZSTD, chunk_size=1 << 30), calls)
        assert ours.getvalue() == theirs.getvalue(), seed
    ours.seek(0)
    reader = make_reader(ours, validate_crcs=True)
    sent = [c for c in calls if c[0] == "add_message"]
    got = [(m.channel_id, m.log_time, m.data)
           for _, _, m in reader.iter_messages(log_time_order=False)]
    assert got == [(c[1], c[2], c[3]) for c in sent] and len(sent) > 10
    assert reader.get_summary().statistics.message_count == len(sent)


def test_a_logged_run_is_the_file_mcaps_writer_would_write(tmp_path, monkeypatch):
    """The same run logged through mcap's Writer (the write path before) gives
    the same bytes."""
    logged_run(tmp_path / "ours.mcap", seed=5, task_events="jobs")
    monkeypatch.setattr(writer_module, "ChunkWriter", lambda stream: Writer(
        stream, compression=CompressionType.ZSTD, chunk_size=1 << 30))
    logged_run(tmp_path / "theirs.mcap", seed=5, task_events="jobs")
    assert (tmp_path / "ours.mcap").read_bytes() == (tmp_path / "theirs.mcap").read_bytes()
