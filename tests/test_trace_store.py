"""The trace's store: rows added on the hot paths (``Trace.add_row``) and
records given as dicts (``Trace.record``) come out of ``records`` as the same
``TraceRecord`` objects, in the order they happened, whatever the mode
(everything kept, a kind filter, listeners, ``retain``)."""
from __future__ import annotations

import copy
import gc
import pickle

import netsim as ns
from netsim.core.trace import Trace, TraceRecord

F2 = ("a", "b")


def fill(trace: Trace, n: int) -> list[tuple]:
    """n rounds of a row, a dict record and a one-field row; what each
    record must read back as (time, kind, source, data)."""
    want = []
    for i in range(n):
        t = i * 0.5
        trace.add_row((t, "row", "s1", F2, i, f"v{i}"))
        want.append((t, "row", "s1", {"a": i, "b": f"v{i}"}))
        trace.record(t, "dict", "s2", {"x": [i, i + 1]})
        want.append((t, "dict", "s2", {"x": [i, i + 1]}))
        trace.add_row((t, "one", "s1", ("k",), -i))
        want.append((t, "one", "s1", {"k": -i}))
    return want


def as_tuples(records) -> list[tuple]:
    return [(r.time_s, r.kind, r.source, r.data) for r in records]


def test_rows_and_dicts_read_back_in_order_and_the_same_objects_twice():
    trace = Trace()
    want = fill(trace, 50)
    got = trace.records
    assert all(type(r) is TraceRecord for r in got)
    assert as_tuples(got) == want and len(trace) == 150
    assert list(got[0].data) == ["a", "b"]            # the fields' order
    again = trace.records
    assert again is got and all(a is b for a, b in zip(again, got))
    # read in the middle, then more: the first ones are kept, the new ones follow
    more = fill(trace, 3)
    assert as_tuples(trace.records) == want + more
    assert trace.count("row") == 53 and trace.count("dict", "s2") == 53
    assert trace.count("row", "s2") == 0 and trace.sources("one") == ["s1"]
    assert as_tuples(trace.of_kind("one")) == [w for w in want + more if w[1] == "one"]


def test_a_kept_row_leaves_no_object_for_the_garbage_collector():
    """While everything is kept and nobody listens, a row costs no object
    that outlives it: the number of objects the GC tracks does not grow with
    the records (it grows by two per record when each is a TraceRecord of a
    dict, as ``record`` makes them: checked too, so the count can see it)."""
    trace = Trace()
    n = 20_000
    gc.collect()
    gc.disable()        # no collection in between: it would untrack tuples of atoms
    try:
        before = len(gc.get_objects())
        for i in range(n):
            trace.add_row((i * 1e-3, "finish", "node/task", F2, i, i * 2e-3))
        rows_growth = len(gc.get_objects()) - before
    finally:
        gc.enable()
    assert rows_growth < 100, rows_growth
    records = trace.records                   # read: now they are records
    assert len(records) == n and records[-1].data == {"a": n - 1, "b": (n - 1) * 2e-3}
    gc.collect()
    before = len(gc.get_objects())
    sink: list = []
    for i in range(n):
        sink.append(TraceRecord(i * 1e-3, "finish", "node/task", {"a": i, "b": [i]}))
    assert len(gc.get_objects()) - before >= 2 * n


def test_the_kind_filter_and_listeners_see_rows_as_records():
    trace = Trace(kinds={"row", "dict"})
    heard: list[TraceRecord] = []
    trace.subscribe(heard.append, kinds={"row"})
    want = fill(trace, 10)
    kept = [w for w in want if w[1] in ("row", "dict")]
    assert as_tuples(trace.records) == kept
    assert as_tuples(heard) == [w for w in want if w[1] == "row"]
    assert all(type(r) is TraceRecord for r in heard)
    # a listener that subscribes after rows were stored plainly: both in order
    plain = Trace()
    first = fill(plain, 2)
    later: list[TraceRecord] = []
    plain.subscribe(later.append)
    second = fill(plain, 2)
    assert as_tuples(plain.records) == first + second
    assert as_tuples(later) == second


def test_retain_trims_rows_and_counts_them():
    trace = Trace()
    fill(trace, 4)                     # 12 records kept, then trimmed by retain
    trace.retain({"row": ["b"], "dict": None})
    after = fill(trace, 2)
    recs = trace.records
    assert [r.kind for r in recs] == ["row", "dict"] * 6
    # records kept before retain keep their fields; later ones only those named
    assert recs[0].data == {"a": 0, "b": "v0"} and recs[-1].data == {"x": [1, 2]}
    assert recs[-2].data == {"b": after[3][3]["b"]}
    assert trace.count("one") == 6 and trace.count("row", "s1") == 6
    trace.enabled = False
    fill(trace, 1)
    assert len(trace) == 12 and trace.count("one") == 6


def test_a_run_reads_the_same_records_as_the_hot_paths_made_them():
    """A ping-pong over an ideal network: the job and packet records built
    from rows carry the fields and values a reader expects."""
    sim = ns.Simulation(seed=0)
    net = ns.IdealNetwork(sim, "net")
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")

    def code(job: ns.Job) -> None:
        if job.message.payload < 3:
            net.send(job.node, b if job.node is a else a, "in", job.message.payload + 1, 8)

    a.add_task(ns.EventTask("p", code, triggers=["in"]))
    b.add_task(ns.EventTask("p", code, triggers=["in"]))
    sim.call_at(0.0, ns.Phase.RELEASE, net.send, b, a, "in", 0, 8)
    sim.run()
    kinds = [r.kind for r in sim.trace.records]
    assert kinds.count("sent") == 4 and kinds.count("finish") == 4
    sent = sim.trace.of_kind("sent")[1]
    assert sent.data == {"seq": 2, "src": "a", "dst": "b", "port": "in", "size_bits": 8,
                         "priority": 1}
    delivered = sim.trace.of_kind("delivered")[0]
    assert delivered.data == {"seq": 1, "src": "b", "dst": "a", "sent_s": 0.0, "delay_s": 0.0}
    finish = sim.trace.of_kind("finish")[0]
    assert finish.source == "a/p" and list(finish.data) == [
        "job", "response_s", "release_latency_s", "start_latency_s", "exec_s"]
    assert sim.trace.of_kind("release")[2].data == {"job": 1}
    assert sim.trace.of_kind("start")[3].data == {"job": 1}


def test_a_copied_or_unpickled_trace_records_into_its_own_store():
    """add_row may be bound to the store's own list: a deep copy or an
    unpickled trace must add to its own, not to the original's."""
    for make in (lambda: Trace(), lambda: Trace(kinds={"row"})):
        trace = make()
        trace.add_row((0.0, "row", "s", F2, 1, 2))
        for twin in (copy.deepcopy(trace), pickle.loads(pickle.dumps(trace))):
            twin.add_row((1.0, "row", "s", F2, 3, 4))
            assert [r.data for r in twin.records] == [{"a": 1, "b": 2}, {"a": 3, "b": 4}]
        assert [r.data for r in trace.records] == [{"a": 1, "b": 2}]


def test_a_batched_listener_gets_every_record_once_in_order_in_drains(monkeypatch):
    """A batched listener (the logger) gets in its drains exactly what a live
    listener of all kinds gets one by one: every record once, in order,
    whether the drains come from reads, from the listener itself, or from
    the staging limit; counts under ``retain`` see every record; a record
    made by the batched listener itself reaches it in the next drain."""
    from netsim.core import trace as trace_module

    # a round of fill() stages 6 + 5 + 5 items: 40 are reached at the 8th record
    monkeypatch.setattr(trace_module, "DRAIN_ITEMS", 40)
    trace = Trace()
    trace.retain({"dict": None})
    live: list[TraceRecord] = []
    batches: list[list[TraceRecord]] = []

    def batched(records: list[TraceRecord]) -> None:
        batches.append(records)
        if len(batches) == 2:         # recording inside a drain: staged for the next one
            trace.record(99.0, "echo", "b", {"n": 1})

    trace.subscribe(live.append, kinds={"row"})
    trace.subscribe(batched, batched=True)
    want = fill(trace, 10)
    assert [len(b) for b in batches[:2]] == [8, 8]          # the limit drained
    trace.drain()
    got = [r for b in batches for r in b]
    echo = [g for g in got if g.kind == "echo"]
    assert len(echo) == 1 and echo[0].data == {"n": 1}
    assert as_tuples(g for g in got if g.kind != "echo") == want
    assert as_tuples(live) == [w for w in want if w[1] == "row"]
    # the counts see every record, drained or not yet; only "dict" is kept
    fill(trace, 1)
    assert trace.count("row") == 11 and trace.count("one", "s1") == 11
    assert trace.count("echo") == 1
    assert [r.kind for r in trace.records] == ["dict"] * 11
    # a batched listener of some kinds; one that subscribes late gets only what follows
    picky: list[TraceRecord] = []
    trace.subscribe(lambda rs: picky.extend(rs), kinds={"one"}, batched=True)
    after = fill(trace, 2)
    trace.drain()
    assert as_tuples(picky) == [w for w in after if w[1] == "one"]
    assert sum(len(b) for b in batches) == 30 + 1 + 3 + 6


def test_a_staging_trace_holds_at_most_its_drain_limit(monkeypatch):
    """A trace that counts and keeps nothing (a run's, under retain({})) with
    a live listener stages at most DRAIN_ITEMS items between drains, so its
    memory stays flat however many records are made; every one is counted."""
    from netsim.core import trace as trace_module

    monkeypatch.setattr(trace_module, "DRAIN_ITEMS", 100)
    trace = Trace()
    trace.retain({})
    trace.subscribe(lambda r: None, kinds={"dict"})
    most = 0
    for i in range(2000):
        trace.add_row((i, "row", "s1", F2, i, i))
        trace.record(i, "dict", "s2", {"x": i})
        most = max(most, len(trace.__dict__["_flat"]))
    assert 95 <= most < 100 + 6           # a row of 6 items can pass the limit by 5
    assert trace.count("row") == 2000 and trace.count("dict", "s2") == 2000
    assert trace.records == []


def test_random_interleavings_of_records_drains_reads_and_subscriptions(monkeypatch):
    """200 random programs of rows, dict records, reads, drains, counts,
    subscriptions (live and batched, with and without kinds) and retains,
    with drains forced every few records, checked against a plain model:
    every listener gets exactly the records made after it subscribed, of
    its kinds, in order; the kept records are what the retains in force
    said (a record is kept, with the fields named, if its kind was kept when
    it was made and by every retain since); every record is counted, kept
    or not, even after a retain(None)."""
    import random

    from netsim.core import trace as trace_module

    kinds = ("a", "b", "c")
    ops = 0
    for program in range(200):
        rnd = random.Random(program)
        monkeypatch.setattr(trace_module, "DRAIN_ITEMS", rnd.choice((8, 20, 1 << 16)))
        trace = Trace()
        made: list[tuple] = []                 # every record, in order
        kept: list[tuple] = []                 # the model of trace.records
        keep = None
        listeners: list[tuple[list, frozenset | None, int]] = []

        def made_one(record: tuple) -> None:
            made.append(record)
            if keep is None:
                kept.append(record)
            elif record[1] in keep:
                fields = keep[record[1]]
                kept.append(record if fields is None else
                            record[:3] + ({f: record[3][f] for f in fields if f in record[3]},))

        for _ in range(rnd.randint(5, 60)):
            ops += 1
            op = rnd.random()
            k = rnd.choice(kinds)
            n = len(made)
            if op < 0.35:
                trace.add_row((float(n), k, "s1", F2, n, k))
                made_one((float(n), k, "s1", {"a": n, "b": k}))
            elif op < 0.6:
                trace.record(float(n), k, "s2", {"x": n})
                made_one((float(n), k, "s2", {"x": n}))
            elif op < 0.7:
                got: list = []
                want = frozenset(rnd.sample(kinds, rnd.randint(1, 2))) if rnd.random() < 0.5 \
                    else None
                batched = rnd.random() < 0.5
                trace.subscribe((lambda rs, got=got: got.extend(rs)) if batched else got.append,
                                want, batched=batched)
                listeners.append((got, want, n))
            elif op < 0.78:
                new = rnd.choice((None, {}, {"a": None}, {"b": ["b"]}))
                trace.retain(new)
                keep = None if new is None else {
                    kk: None if f is None else tuple(f) for kk, f in new.items()}
                if keep is not None:
                    kept[:] = [r for r in kept if r[1] in keep]
            elif op < 0.88:
                trace.drain()
            elif op < 0.94:
                assert as_tuples(trace.records) == kept
            else:
                assert trace.count(k) == sum(1 for m in made if m[1] == k)
                assert trace.count(k, "s2") == sum(1 for m in made if m[1] == k and m[2] == "s2")
        trace.drain()
        for got, want, since in listeners:
            assert as_tuples(got) == [m for m in made[since:] if want is None or m[1] in want]
        assert as_tuples(trace.records) == kept
        for k in kinds:
            assert trace.count(k) == sum(1 for m in made if m[1] == k)
            assert trace.sources(k) == sorted({m[2] for m in made if m[1] == k})
    assert ops > 5000
