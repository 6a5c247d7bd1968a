"""The sweep view (``netsim report DIR --rrd``): the worst run of each variant
overlaid in one Rerun recording, read back from the .rrd file itself: the
runs chosen are the worst by the metric (worked out here from
summary.parquet), each under its own entity prefix, the replay's panels with
one unit each, no bookkeeping series plotted, and in every panel the curves
of every run (as many as the run's own replay has there); failed runs and
runs without a log are named and skipped."""
from __future__ import annotations

import math
import re
import sys
from collections import defaultdict
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from netsim.cli import main
from netsim.views.panels import BOOKKEEPING_FIELDS
from test_sweep import GRID, toy_sweep

ROOT = Path(__file__).resolve().parents[1]
DPC_VS_ROBUST = ROOT / "experiments/sweeps/dpc_vs_robust.yaml"
IAE = "sum(agents.*.axes.*.iae_mm_s)"
IAE_COLUMN = re.compile(r"metric\.agents\.[^.]+\.axes\.[^.]+\.iae_mm_s")


# -- reading an .rrd back ----------------------------------------------------------------------
def _entities(rrd: Path) -> dict[str, dict]:
    """Every entity of the recording, with the static values logged on it
    (the curve's ``unit``, ``source``, ``field``, ``SeriesLines:names``...)."""
    from rerun.chunk import RrdReader

    out: dict[str, dict] = defaultdict(dict)
    for chunk in RrdReader(rrd).store().stream():
        batch = chunk.to_record_batch()
        values = out[str(chunk.entity_path)]
        if chunk.is_static:
            for name in batch.schema.names:
                if name != "rerun.controls.RowId":
                    values[name] = batch.column(name).to_pylist()[0]
    return dict(out)


def _views(rrd: Path) -> list[tuple[str, str, str]]:
    """(class, name, origin) of every view of the file's blueprint."""
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    found: dict[str, dict] = defaultdict(dict)
    for chunk in reader.store(store=reader.blueprints()[0]).stream():
        batch = chunk.to_record_batch()
        for key in ("class_identifier", "display_name", "space_origin"):
            col = f"ViewBlueprint:{key}"
            if col in batch.schema.names:
                found[str(chunk.entity_path)][key] = batch.column(col).to_pylist()[-1][0]
    return sorted((v["class_identifier"], v["display_name"], v["space_origin"])
                  for v in found.values())


def _unit(title: str) -> str:
    return re.search(r"\(([^()]*)\)$", title).group(1)


def _drawn(entities: dict[str, dict], origin: str) -> set[str]:
    """The drawn entities (curves and levels) of panel ``origin``, below it."""
    return {path[len(origin) + 1:] for path, values in entities.items()
            if "SeriesLines:names" in values and path.startswith(origin + "/")}


# -- the worst run of each variant, worked out from the summary ----------------------------------
def _worst(summary: Path, value) -> dict[tuple[int, str], dict]:
    """The ok run of largest ``value(row)`` per (point, variant), NaN the
    largest, the first replicate on a tie."""
    best: dict[tuple[int, str], tuple[float, dict]] = {}
    for row in sorted(pq.read_table(summary).to_pylist(), key=lambda r: r["replicate"]):
        if row["status"] != "ok":
            continue
        v = value(row)
        v = math.inf if math.isnan(v) else v
        key = (row["point"], row["variant"])
        if key not in best or v > best[key][0]:
            best[key] = (v, row)
    return {k: row for k, (_, row) in best.items()}


@pytest.fixture(scope="module")
def dpc_sweep(tmp_path_factory):
    """Thesis 6.3 against 6.4 on 3 seeds, 3 simulated s, logs kept."""
    out = tmp_path_factory.mktemp("sweepview") / "dpc"
    assert main(["sweep", str(DPC_VS_ROBUST), "--out", str(out), "--replicates", "3",
                 "--set", "duration_s=3", "--workers", "0", "--keep-logs", "--quiet"]) == 0
    return out


def test_the_sweep_view_overlays_the_worst_run_of_each_variant(dpc_sweep, tmp_path, capsys):
    from netsim.views.replay import mcap_to_rrd

    rrd = tmp_path / "view.rrd"
    assert main(["report", str(dpc_sweep), "--no-plots", "--metric", IAE, "--rrd",
                 str(rrd)]) == 0
    text = capsys.readouterr().out
    worst = _worst(dpc_sweep / "summary.parquet", lambda r: sum(
        v for k, v in r.items() if IAE_COLUMN.fullmatch(k)))
    assert sorted(v for _, v in worst) == ["dpc", "robust_dpc"]
    runs = [f"{row['variant']}/seed{row['seed']}" for row in worst.values()]
    for row, run in zip(worst.values(), runs):
        assert re.search(rf"^  {re.escape(run)} +{row['run_id']} +{re.escape(IAE)} = ", text,
                         re.M), text
    entities = _entities(rrd)
    # the runs chosen, and nothing else: every entity under one run's prefix
    assert {p.split("/")[2] + "/" + p.split("/")[3] for p in entities
            if p.startswith("/runs/")} == set(runs)
    prefixes = re.compile(r"^/(plots/[^/]+/[^/]+|arena|events|limits|runs)/(?P<run>[^/]+/[^/]+)"
                          r"(/|$)")
    for path in entities:
        if path != "/__properties":
            m = prefixes.match(path)
            assert m and m["run"] in runs, path
    for run in runs:     # the arena draws each run's robots and paths
        assert {f"/arena/{run}/robot1_path", f"/arena/{run}/robot2_path",
                f"/arena/{run}/link_robot1_robot2", f"/events/{run}"} <= set(entities)
    # the replay's panels, each run's replay read back from its own .rrd
    single = {}
    for row, run in zip(worst.values(), runs):
        own = tmp_path / f"{row['run_id']}.rrd"
        mcap_to_rrd(dpc_sweep / "runs" / row["run_id"] / "run.mcap", own)
        single[run] = (_entities(own), _views(own))
    views = _views(rrd)
    assert {(k, o) for k, _, o in views} == {(k, o) for _, vs in single.values()
                                             for k, _, o in vs}
    for kind, name, origin in views:     # a title gives every run's words (tube ±40|±122)
        for _, own in single.values():
            for title in (n for k, n, o in own if o == origin):
                words = name.split(" ")
                assert len(words) == len(title.split(" ")) and all(
                    w in m.split("|") for w, m in zip(title.split(" "), words)), (name, title)
    panels = [(name, origin) for kind, name, origin in views if kind == "TimeSeries"]
    assert len(panels) > 20 and {kind for kind, _, _ in views} == {"TimeSeries", "2D",
                                                                  "TextLog"}
    for name, origin in panels:
        unit = _unit(name)
        drawn = _drawn(entities, origin)
        by_run = {run: {c[len(run) + 1:] for c in drawn if c.startswith(run + "/")}
                  for run in runs}
        assert sum(len(c) for c in by_run.values()) == len(drawn), name   # no curve outside
        for run in runs:
            # the run's own replay's curves and levels there, no more, no fewer
            own = _drawn(single[run][0], origin)
            assert own and by_run[run] == own, (name, run)
        # runs x series per run (their numbers differ only where one run has a
        # curve the other lacks, such as a link that dropped no packet)
        assert len(drawn) == sum(len(_drawn(single[r][0], origin)) for r in runs), name
        colours = []
        for run in runs:
            curves = [entities[f"{origin}/{run}/{c}"] for c in by_run[run]]
            for values in curves:
                assert values["unit"] == [unit], (name, run, values)
                assert values["field"][0] not in BOOKKEEPING_FIELDS or unit == "count", \
                    (name, values)      # seq is only counted, in the packets panel
                if values["source"] != ["level"]:
                    assert values["source"][0].startswith(f"/runs/{run}/")
                    assert values["SeriesLines:names"][0].startswith(run.replace("/", " "))
            colours.append({tuple(v["SeriesLines:colors"]) for v in curves
                            if v["source"] != ["level"]})
        assert not set.intersection(*colours), name     # runs told apart by colour


def test_default_metric_failed_runs_and_missing_logs(tmp_path, capsys):
    """The toy sweep: 2 points x 3 variants, one that always fails; the
    default metric is the sweep file's first (iae); one chosen run's log is
    deleted."""
    body = GRID.replace("replicates: 5", "replicates: 3").replace(
        "  stiff: {set: {setup.gain: 4.0}}\n",
        "  stiff: {set: {setup.gain: 4.0}}\n  broken: {set: {setup.raise_error: true}}\n")
    out = tmp_path / "toy"
    assert main(["sweep", str(toy_sweep(tmp_path, body, duration=1.0)), "--out", str(out),
                 "--workers", "0", "--keep-logs", "--quiet"]) == 0
    capsys.readouterr()
    worst = _worst(out / "summary.parquet", lambda r: r["metric.iae"])
    assert len(worst) == 4                           # 2 points x the 2 variants that run
    gone = worst[(1, "stiff")]["run_id"]
    (out / "runs" / gone / "run.mcap").unlink()
    assert main(["report", str(out), "--no-plots", "--rrd"]) == 0
    text = capsys.readouterr().out
    assert "by iae:" in text
    failed = sorted(r["run_id"] for r in pq.read_table(out / "summary.parquet").to_pylist()
                    if r["status"] != "ok")
    assert len(failed) == 6 and f"skipped 6 failed run(s): {', '.join(failed)}" in text
    assert re.search(rf"^skipped {gone}: no log .*--keep-logs; this run alone: netsim run ",
                     text, re.M)
    shown = {f"p{p:03d}/{v}/seed{row['seed']}" for (p, v), row in worst.items()
             if row["run_id"] != gone}
    entities = _entities(out / "report" / "sweep.rrd")
    assert {"/".join(p.split("/")[2:5]) for p in entities if p.startswith("/runs/")} == shown
    assert "-> " + str(out / "report" / "sweep.rrd") + ": 3 runs" in text
    # --runs names them instead; a run the sweep lacks, or --runs alone, is refused
    named = worst[(0, "soft")]["run_id"]
    assert main(["report", str(out), "--no-plots", "--rrd", str(tmp_path / "named.rrd"),
                 "--runs", f"{named},{failed[0]}"]) == 0
    text = capsys.readouterr().out
    assert "the runs named by --runs" in text and f"skipped 1 failed run(s): {failed[0]}" in text
    assert {"/".join(p.split("/")[2:5]) for p in _entities(tmp_path / "named.rrd")
            if p.startswith("/runs/")} == {f"p000/soft/seed{worst[(0, 'soft')]['seed']}"}
    assert main(["report", str(out), "--rrd", "--runs", "p000-soft-r999"]) == 1
    assert "p000-soft-r999" in capsys.readouterr().err
    assert main(["report", str(out), "--runs", named]) == 2
    assert "use it with --rrd" in capsys.readouterr().err
    assert main(["report", str(out), "--rrd", str(tmp_path)]) == 1      # a folder
    assert "--rrd (the sweep view) takes a .rrd file" in capsys.readouterr().err
    # nothing to show: every chosen run without a log
    for row in worst.values():
        (out / "runs" / row["run_id"] / "run.mcap").unlink(missing_ok=True)
    assert main(["report", str(out), "--no-plots", "--rrd"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no run to show in the sweep view" in err


def test_without_rerun_sdk_report_rrd_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rerun", None)      # import rerun -> ImportError
    assert main(["report", str(tmp_path), "--rrd"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install -e '.[viewer]'" in err
    assert err.startswith("netsim report --rrd needs the Rerun viewer")
    assert not (tmp_path / "report").exists()


def test_the_union_of_layouts_keeps_units_apart():
    """Two runs' panels: a panel both have keeps its place and gives both
    titles' differing words; one with another unit is refused."""
    from netsim.errors import ConfigurationError
    from netsim.views.panels import Layout, Panel, Series, Tab

    def tab(title, unit="mm", key="e_x"):
        return Tab("tube", "tube (mm)", (Panel(key, title, unit, (Series("e", "/a/b/x"),)),))

    a = Layout((tab("e_x, tube ±43 (mm)"),))
    b = Layout((tab("e_x, tube ±122 (mm)"), Tab("qp", "QP", ())))
    merged = a.union(b).union(b)
    assert [t.key for t in merged.tabs] == ["tube", "qp"]
    assert [p.title for p in merged.tabs[0].panels] == ["e_x, tube ±43|±122 (mm)"]
    assert a.union(Layout((tab("e_y (mm)", key="e_y"),))).tabs[0].panels[1].key == "e_y"
    with pytest.raises(ConfigurationError, match="tube/e_x is in mm in one run and in mN"):
        a.union(Layout((tab("e_x (mN)", "mN"),)))
