"""Monte-Carlo sweeps (netsim sweep, netsim report): sweep files validated
before anything runs, seeds from the sweep seed and the replicate only, a
crash costs its run alone, kill -9 then --resume gives the uninterrupted
table, a Dask cluster gives the local pool's table, the report's statistics."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy import stats

from netsim.cli import main
from netsim.experiments import ExperimentError
from procs import ENV, alive, descendants
from netsim.sweeps import (Journal, analyse, compare_summaries, load, load_sweep, report, run_seed,
                           summary_table, t_interval)

ROOT = Path(__file__).resolve().parents[1]
TOY = Path(__file__).resolve().parent / "sweep_toy.py"

EXPERIMENT = """\
name: toy
seed: 0
duration_s: {duration}
networks:
  net: {{model: gaussian, mean_s: 0.02, std_s: 0.005}}
setup:
  kind: toy_loop
  sensor_network: net
"""


def toy_sweep(folder: Path, body: str, duration: float = 3.0, name: str = "sweep.yaml") -> Path:
    """A toy experiment and a sweep file over it in ``folder``."""
    (folder / "toy.yaml").write_text(EXPERIMENT.format(duration=duration))
    path = folder / name
    path.write_text(f"name: toy sweep\nbase: toy.yaml\nimports: [{TOY}]\n" + body)
    return path


GRID = """\
seed: 11
replicates: 5
variants:
  soft: {}
  stiff: {set: {setup.gain: 4.0}}
parameters:
  networks.net.mean_s: {values: [0.0, 0.05]}
metrics: [iae, final_abs]
"""


def rows(path: Path) -> list[dict]:
    return pq.read_table(path).to_pylist()


# -- seeds and expansion --------------------------------------------------------------------
def test_seeds_depend_on_the_sweep_seed_and_replicate_only(tmp_path):
    sweep = load_sweep(toy_sweep(tmp_path, GRID))
    assert len(sweep.runs) == 2 * 2 * 5
    for run in sweep.runs:
        expected = np.random.SeedSequence(11, spawn_key=(run.replicate,)).generate_state(1)[0]
        assert run.seed == int(expected) == run_seed(11, run.replicate)
    by_rep = {}
    for run in sweep.runs:
        by_rep.setdefault(run.replicate, set()).add(run.seed)
    assert all(len(s) == 1 for s in by_rep.values())           # shared by variants and points
    assert len({next(iter(s)) for s in by_rep.values()}) == 5  # distinct across replicates
    order = [r.run_id for r in sweep.execution_order()]
    assert order[:4] == ["p000-soft-r000", "p000-stiff-r000", "p001-soft-r000",
                         "p001-stiff-r000"]


def test_grid_range_group_and_latin_hypercube(tmp_path):
    body = """\
seed: 3
replicates: 2
parameters:
  setup.gain: {range: {start: 1, stop: 3, num: 5}}
  networks.net.mean_s: {values: [0.0, 0.1, 0.2], group: delay}
  networks.net.std_s: {values: [0.0, 0.02, 0.04], group: delay}
  setup.damping_gain: {sample: {low: 0.5, high: 1.5, n: 8, method: lhs}}
  setup.noise_std: {sample: {low: 0.001, high: 0.1, n: 8, method: lhs, scale: log}}
"""
    sweep = load_sweep(toy_sweep(tmp_path, body))
    assert sweep.grid["setup.gain"][0] == [1.0, 1.5, 2.0, 2.5, 3.0]
    assert len(sweep.points) == 5 * 3 * 8 and len(sweep.runs) == 240
    assert all(math.isclose(p["networks.net.std_s"], 0.2 * p["networks.net.mean_s"])
               for p in sweep.points)
    damping = np.array(sweep.sampled["setup.damping_gain"])
    noise = np.log(sweep.sampled["setup.noise_std"])
    for u in ((damping - 0.5) / 1.0, (noise - np.log(0.001)) / (np.log(0.1) - np.log(0.001))):
        assert sorted(np.floor(u * 8).astype(int)) == list(range(8))   # one sample per stratum
    again = load_sweep(tmp_path / "sweep.yaml")
    assert again.sampled == sweep.sampled                          # the sweep seed fixes them
    (tmp_path / "other.yaml").write_text((tmp_path / "sweep.yaml").read_text()
                                         .replace("seed: 3", "seed: 4"))
    assert load_sweep(tmp_path / "other.yaml").sampled != sweep.sampled
    # the resolved file (every value written out) gives the same runs
    import yaml
    (tmp_path / "resolved.yaml").write_text(yaml.safe_dump(sweep.resolved(), sort_keys=False))
    assert load_sweep(tmp_path / "resolved.yaml").fingerprint == sweep.fingerprint


# -- invalid sweep files --------------------------------------------------------------------
BROKEN = {
    "unknown_key": ("seed: 1\nreplicates: 2\nrepeats: 3\n", [(6, "repeats", "unknown key")]),
    "wrong_type": ("seed: 1\nreplicates: many\n", [(5, "replicates", "valid integer")]),
    "bad_yaml": ("seed: 1\nreplicates: [2\nparameters: {}\n", [(6, "(syntax)", "bad YAML")]),
    "bad_path": ("seed: 1\nreplicates: 2\nparameters:\n  networks.net.mean_sx: {values: [0.1]}\n",
                 [(7, "parameters.networks.net.mean_sx", "unknown parameter of network")]),
    "unknown_section": ("seed: 1\nreplicates: 2\nparameters:\n  setup.gian: {values: [1, 2]}\n",
                        [(7, "parameters.setup.gian", "unknown key")]),
    "bad_value": ("seed: 1\nreplicates: 2\nparameters:\n"
                  "  setup.gain: {values: [1.5, fast]}\n",
                  [(7, "parameters.setup.gain", "value 'fast'")]),
    "bad_variant": ("seed: 1\nreplicates: 2\nvariants:\n  a: {}\n  b:\n    set:\n"
                    "      setup.gain: -1\n",
                    [(10, "variants.b.set.setup.gain", "greater than 0")]),
    "two_kinds": ("seed: 1\nreplicates: 2\nparameters:\n"
                  "  setup.gain: {values: [1], range: {start: 1, stop: 2, num: 2}}\n",
                  [(7, "parameters.setup.gain", "exactly one of")]),
    "seed_param": ("seed: 1\nreplicates: 2\nparameters:\n  seed: {values: [1, 2]}\n",
                   [(7, "parameters.seed", "sets every run's seed")]),
    "no_base": ("seed: 1\nreplicates: 2\nvariants:\n  a: {experiment: missing.yaml}\n",
                [(7, "variants.a.experiment", "no such experiment file")]),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_invalid_sweep_files_fail_before_any_run(tmp_path, case, capsys):
    body, expected = BROKEN[case]
    path = toy_sweep(tmp_path, body)
    with pytest.raises(ExperimentError) as err:
        load_sweep(path)
    issues = err.value.issues
    for line, fld, words in expected:
        assert [i for i in issues if i.file == str(path) and i.line == line and i.field == fld
                and words in i.message], issues
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 1
    assert f"{path}:{expected[0][0]}:" in capsys.readouterr().err
    assert not out.exists()                                  # nothing written, nothing ran


def test_every_problem_at_once(tmp_path):
    body = ("seed: -1\nreplicates: 0\ncolour: red\nparameters:\n"
            "  setup.gian: {values: [1, 2]}\n  setup.gain: {values: [-1, 2]}\n")
    with pytest.raises(ExperimentError) as err:
        load_sweep(toy_sweep(tmp_path, body))
    issues = err.value.issues
    assert [(i.line, i.field) for i in issues] == [
        (4, "seed"), (5, "replicates"), (6, "colour"), (8, "parameters.setup.gian"),
        (9, "parameters.setup.gain")]
    assert issues[3].message == "setup.gian: unknown key (value 1, 2 in toy.yaml)"
    assert issues[4].message == "setup.gain: Input should be greater than 0 (value -1 in toy.yaml)"


def test_a_wall_clock_pattern_that_matches_nothing_is_refused(tmp_path):
    """'max(' matched no metric, silently: the pattern is checked as the
    metrics are, at its line; a good one loads."""
    with pytest.raises(ExperimentError) as err:
        load_sweep(toy_sweep(tmp_path, GRID + "wall_clock_metrics: ['max(', '*.solve_ms']\n"))
    [issue] = err.value.issues
    assert (issue.line, issue.field) == (12, "wall_clock_metrics.0")
    assert "a pattern of metric paths" in issue.message
    sweep = load_sweep(toy_sweep(tmp_path, GRID + "wall_clock_metrics: ['*.solve_ms']\n"))
    assert sweep.wall_clock_patterns[-1] == "*.solve_ms"
    # '*' took every metric out of the comparisons: the report had none
    for pattern in ("'*'", "'*.*'"):
        with pytest.raises(ExperimentError) as err:
            load_sweep(toy_sweep(tmp_path, GRID + f"wall_clock_metrics: [{pattern}]\n"))
        [issue] = err.value.issues
        assert issue.field == "wall_clock_metrics.0" and "names no metric" in issue.message


# -- local pool: crashes, timeouts, workers -------------------------------------------------
def test_a_dying_worker_costs_only_its_run(tmp_path):
    body = """\
seed: 5
replicates: 3
retries: 1
timeout_s: 3
variants:
  ok: {}
  crash: {set: {setup.exit_code: 3}}
  error: {set: {setup.raise_error: true}}
  hang: {set: {setup.sleep_s: 60}}
"""
    path = toy_sweep(tmp_path, body)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    table = {r["run_id"]: r for r in rows(out / "summary.parquet")}
    assert len(table) == 12
    for r in table.values():
        v = r["variant"]
        if v == "ok":
            assert r["status"] == "ok" and r["wall.attempts"] == 1 and r["metric.iae"] > 0
        elif v == "crash":        # retried once, then recorded
            assert (r["status"], r["wall.attempts"], r["error"]) == \
                ("failed", 2, "worker died with exit code 3")
        elif v == "error":        # deterministic: not retried
            assert r["status"] == "failed" and r["wall.attempts"] == 1
            assert r["error"].startswith("FloatingPointError: the toy loop diverged")
        else:
            assert (r["status"], r["wall.attempts"], r["error"]) == \
                ("failed", 2, "timed out after 3 s")
        assert r["metric.iae"] is None or v == "ok"
    journal = Journal(out / "journal.jsonl").read()
    assert "Traceback" in journal["p000-error-r000"]["traceback"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["complete"] and manifest["failed"] == 9


def test_results_do_not_depend_on_the_number_of_workers(tmp_path):
    path = toy_sweep(tmp_path, GRID)
    outs = {}
    for n in (0, 1, 2):
        outs[n] = tmp_path / f"w{n}"
        assert main(["sweep", str(path), "--out", str(outs[n]), "--workers", str(n),
                     "--quiet"]) == 0
    assert compare_summaries(outs[1] / "summary.parquet", outs[2] / "summary.parquet") == []
    assert compare_summaries(outs[0] / "summary.parquet", outs[2] / "summary.parquet") == []
    table = rows(outs[2] / "summary.parquet")
    assert [r["run_id"] for r in table] == sorted(r["run_id"] for r in table)
    assert len({r["metric.iae"] for r in table}) == 20        # seeds and parameters matter
    cols = pq.read_table(outs[2] / "summary.parquet").column_names
    assert cols[:8] == ["run_id", "point", "variant", "param.networks.net.mean_s", "replicate",
                        "seed", "status", "error"]
    assert "wall.run.wall_s" in cols and "metric.run.wall_s" not in cols
    assert "metric.packets.sensor.delay_mean_ms" in cols


def test_output_folder_rules(tmp_path, capsys):
    path = toy_sweep(tmp_path, GRID.replace("replicates: 5", "replicates: 1"))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    bar = capsys.readouterr().err                     # the progress bar, on stderr
    assert "] 0/4 runs  0 failed" in bar and "] 4/4 runs  0 failed" in bar and "eta" in bar
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 1
    assert "--resume" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet",
                 "--replicates", "2"]) == 1
    assert "different sweep" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    assert "0 run now, 4 done before" in capsys.readouterr().out
    # the resolved sweep continues the same sweep
    assert main(["sweep", str(out / "sweep.yaml"), "--out", str(out), "--resume",
                 "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["sessions"]) == 3 and manifest["seed"] == 11
    assert {"git_revision", "versions", "fingerprint", "wall_clock_columns"} <= set(manifest)
    assert "pyarrow" in manifest["versions"]


def test_resume_needs_a_sweep_and_force_starts_afresh(tmp_path, capsys):
    path = toy_sweep(tmp_path, GRID.replace("replicates: 5", "replicates: 1"))
    missing = tmp_path / "missing"
    assert main(["sweep", str(path), "--out", str(missing), "--resume", "--quiet"]) == 1
    assert "no sweep to resume here (no such folder)" in capsys.readouterr().err
    assert not missing.exists()                      # it did not start a new sweep
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("not a sweep")
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 1
    assert "no journal.jsonl or manifest.json" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 1      # not empty
    assert "--force to clear it" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--workers", "0",
                 "--force"]) == 0
    assert not (out / "notes.txt").exists()
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 1      # holds a sweep
    assert "--force starts it afresh" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--workers", "0",
                 "--force"]) == 0
    assert len((out / "journal.jsonl").read_text().splitlines()) == 4   # only the new runs
    assert len(json.loads((out / "manifest.json").read_text())["sessions"]) == 1
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--force"]) == 2
    # --force never deletes the sweep's own files
    assert main(["sweep", str(path), "--out", str(tmp_path), "--force", "--quiet"]) == 1
    assert "--force would delete" in capsys.readouterr().err and path.exists()


def test_a_retried_run_gives_the_uninterrupted_table(tmp_path):
    """A worker lost once (the run that first reaches 0.5 s ends its process):
    the run is retried, and every column but ``wall.*`` equals the table of a
    sweep in which no worker was lost; ``wall.attempts`` tells them apart."""
    tables = {}
    for name in ("whole", "retried"):
        marker = tmp_path / f"{name}.crashed"
        if name == "whole":
            marker.touch()                          # no run crashes
        body = GRID.replace("replicates: 5", "replicates: 2") + \
            f"set: {{setup.exit_once: {str(marker)!r}}}\n"
        path = toy_sweep(tmp_path, body, name=f"{name}.yaml")
        assert main(["sweep", str(path), "--out", str(tmp_path / name), "--workers", "2",
                     "--quiet"]) == 0
        tables[name] = tmp_path / name / "summary.parquet"
    attempts = sorted(r["wall.attempts"] for r in rows(tables["retried"]))
    assert attempts == [1] * 7 + [2]
    assert all(r["wall.attempts"] == 1 for r in rows(tables["whole"]))
    assert compare_summaries(tables["whole"], tables["retried"]) == []


def test_workers_and_fork_server_end_with_a_killed_sweep(tmp_path):
    """kill -9 of the sweep process while its workers are in (hung) runs: the
    fork server, the workers and the resource tracker are gone within 10 s
    (before, they lived until their runs ended, a minute here)."""
    path = toy_sweep(tmp_path, "seed: 1\nreplicates: 4\nset: {setup.sleep_s: 60}\n")
    proc = subprocess.Popen([sys.executable, "-m", "netsim.cli", "sweep", str(path), "--out",
                             str(tmp_path / "out"), "--workers", "2", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(descendants(proc.pid)) < 3:
            time.sleep(0.1)     # the fork server and two workers (and a resource tracker)
        time.sleep(2.0)         # the workers are asleep in their runs by now
        children = descendants(proc.pid)
        assert len(children) >= 3, children
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(alive(c) for c in children):
        time.sleep(0.1)
    survivors = [c for c in children if alive(c)]
    for c in survivors:          # leave nothing behind, whatever the outcome
        os.kill(c, signal.SIGKILL)
    assert survivors == []


def test_keep_logs_writes_each_runs_mcap(tmp_path):
    path = toy_sweep(tmp_path, GRID.replace("replicates: 5", "replicates: 1"))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2", "--keep-logs",
                 "--quiet"]) == 0
    logs = sorted(p.parent.name for p in (out / "runs").glob("*/run.mcap"))
    assert logs == sorted(r["run_id"] for r in rows(out / "summary.parquet"))
    m = json.loads((out / "runs" / logs[0] / "metrics.json").read_text())
    assert m["run"]["seed"] == run_seed(11, 0)


def test_torn_journal_line_is_ignored_and_cut(tmp_path):
    j = Journal(tmp_path / "journal.jsonl")
    j.path.write_text('{"run_id": "a", "status": "ok"}\n{"run_id": "b", "sta')
    assert list(j.read()) == ["a"]
    j.open()
    j.append({"run_id": "c", "status": "ok"})
    j.close()
    assert list(j.read()) == ["a", "c"]
    assert j.path.read_text().count("\n") == 2


@pytest.mark.slow
def test_kill_9_then_resume_equals_an_uninterrupted_sweep(tmp_path):
    body = GRID.replace("replicates: 5", "replicates: 50")        # 200 runs, >= 10 ms each
    body += "set: {setup.sleep_s: 0.01}\n"
    path = toy_sweep(tmp_path, body, duration=10.0)
    whole = tmp_path / "whole"
    t0 = time.perf_counter()
    assert main(["sweep", str(path), "--out", str(whole), "--workers", "2", "--quiet"]) == 0
    whole_s = time.perf_counter() - t0
    table = rows(whole / "summary.parquet")
    assert len(table) == 200 and all(r["status"] == "ok" for r in table)

    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "netsim.cli", "sweep", str(path), "--out",
                             str(killed), "--workers", "2", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    journal = killed / "journal.jsonl"

    def wait_for(lines: int) -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if journal.exists() and journal.read_bytes().count(b"\n") >= lines:
                return
            time.sleep(0.002)

    wait_for(1)
    # while it runs, the folder is locked
    assert main(["sweep", str(path), "--out", str(killed), "--resume", "--quiet"]) == 1
    wait_for(40)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_at_kill = len(Journal(journal).read())
    assert 40 <= done_at_kill < 200, (done_at_kill, whole_s)
    assert not (killed / "summary.parquet").exists()
    assert main(["sweep", str(path), "--out", str(killed), "--workers", "2", "--resume",
                 "--quiet"]) == 0
    assert compare_summaries(whole / "summary.parquet", killed / "summary.parquet") == []
    entries = journal.read_text().splitlines()
    assert len(entries) == 200        # every run once: the resumed sweep skipped what was done
    sessions = json.loads((killed / "manifest.json").read_text())["sessions"]
    assert len(sessions) == 2 and sessions[1]["to_run"] == 200 - done_at_kill


@pytest.mark.slow
def test_dask_local_cluster_gives_the_local_pools_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    path = toy_sweep(tmp_path, GRID)
    local, remote = tmp_path / "local", tmp_path / "dask"
    assert main(["sweep", str(path), "--out", str(local), "--workers", "2", "--quiet"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert main(["sweep", str(path), "--out", str(remote), "--scheduler",
                     cluster.scheduler_address, "--quiet"]) == 0
    assert compare_summaries(local / "summary.parquet", remote / "summary.parquet") == []
    workers = {r["wall.worker"] for r in rows(remote / "summary.parquet")}
    assert len(workers) >= 1
    manifest = json.loads((remote / "manifest.json").read_text())
    assert manifest["sessions"][0]["executor"].startswith("dask:tcp://")
    assert report(local, plots=False) == report(remote, plots=False)


# -- the report -----------------------------------------------------------------------------
def synthetic_sweep(folder: Path, n: int = 30) -> dict:
    """A summary with known numbers: variant b = a - 1 + small noise on the same seeds."""
    rng = np.random.default_rng(0)
    a = rng.normal(10.0, 2.0, n)
    b = a - 1.0 + rng.normal(0.0, 0.5, n)
    rows_ = []
    for r in range(n):
        for variant, values in (("a", a), ("b", b)):
            rows_.append({"run_id": f"p000-{variant}-r{r:03d}", "point": 0, "variant": variant,
                          "replicate": r, "seed": 1000 + r, "status": "ok", "error": None,
                          "wall.attempts": 1, "metric.settling_time_s": float(values[r])})
    rows_.append({"run_id": "p000-b-r999", "point": 0, "variant": "b", "replicate": 999,
                  "seed": 7, "status": "failed", "error": "worker died with exit code 9",
                  "wall.attempts": 2, "metric.settling_time_s": None})
    folder.mkdir()
    import pyarrow.parquet as pq_
    pq_.write_table(summary_table(rows_), folder / "summary.parquet")
    (folder / "sweep.yaml").write_text("name: synthetic\nvariants: {a: {}, b: {}}\n"
                                       "metrics: [settling_time_s]\n")
    return {"a": a, "b": b}


def test_report_confidence_intervals_match_scipy(tmp_path, capsys):
    values = synthetic_sweep(tmp_path / "s")
    data = load(tmp_path / "s")
    a = analyse(data, "settling_time_s")
    cells = {c["variant"]: c for c in a["cells"]}
    for v in ("a", "b"):
        x = values[v]
        lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
        c = cells[v]
        assert c["n"] == 30 and math.isclose(c["mean"], x.mean(), rel_tol=1e-12)
        assert math.isclose(c["ci_low"], lo, rel_tol=1e-12)
        assert math.isclose(c["ci_high"], hi, rel_tol=1e-12)
    assert cells["b"]["failed"] == 1 and cells["b"]["runs"] == 31
    d = values["b"] - values["a"]
    p = a["paired"][0]
    lo, hi = stats.t.interval(0.95, len(d) - 1, loc=d.mean(), scale=stats.sem(d))
    assert p["pairs"] == 30 and math.isclose(p["mean_diff"], d.mean(), rel_tol=1e-12)
    assert math.isclose(p["ci_low"], lo, rel_tol=1e-12) and math.isclose(p["ci_high"], hi,
                                                                         rel_tol=1e-12)
    assert p["lower"] == int(np.sum(d < 0)) and p["lower"] + p["higher"] + p["equal"] == 30
    assert math.isclose(p["wilcoxon_p"], stats.wilcoxon(d).pvalue)
    assert main(["report", str(tmp_path / "s")]) == 0
    text = capsys.readouterr().out
    assert f"{d.mean():.4g}" in text and f"[{lo:.4g}, {hi:.4g}]" in text
    assert "1 x worker died with exit code 9: p000-b-r999" in text
    pngs = sorted(p.name for p in (tmp_path / "s" / "report").glob("*.png"))
    assert pngs == ["box_settling_time_s.png", "cdf_settling_time_s.png"]
    assert all((tmp_path / "s" / "report" / f).stat().st_size > 5000 for f in pngs)
    assert (tmp_path / "s" / "report" / "table.csv").read_text().count("\n") == 3
    assert t_interval([3.0])[0] == 3.0 and math.isnan(t_interval([3.0])[1])


def test_report_of_a_grid_sweep(tmp_path, capsys):
    path = toy_sweep(tmp_path, GRID)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    assert main(["report", str(out), "--metric", "iae", "--metric",
                 "max(packets.*.delay_max_ms)"]) == 0
    text = capsys.readouterr().out
    assert "paired on the same seeds, variant - soft:" in text
    assert "max(packets.*.delay_max_ms)" in text
    # equal delays on both variants (the same seeds): the paired difference is exactly 0
    a = analyse(load(out), "max(packets.*.delay_max_ms)")
    assert all(p["equal"] == 5 and p["mean_diff"] == 0 for p in a["paired"])
    assert sorted(p.name for p in (out / "report").glob("trend_*.png")) == \
        ["trend_iae.png", "trend_max_packets_delay_max_ms.png"]
    assert main(["report", str(out), "--metric", "nosuch"]) == 1
    assert "no metric matches 'nosuch'" in capsys.readouterr().err


# -- the thesis's sweeps --------------------------------------------------------------------
def test_the_thesis_sweep_files_validate(capsys):
    for name, runs in (("dpc_vs_robust.yaml", 200), ("delay_sweep.yaml", 9 * 2 * 20)):
        assert main(["sweep", str(ROOT / "experiments" / "sweeps" / name), "--dry-run"]) == 0
        assert f"= {runs} runs" in capsys.readouterr().out


@pytest.mark.slow
def test_dpc_against_robust_dpc_short(tmp_path, capsys):
    outs = []
    for workers in ("2", "1"):
        outs.append(tmp_path / f"w{workers}")
        assert main(["sweep", str(ROOT / "experiments" / "sweeps" / "dpc_vs_robust.yaml"),
                     "--out", str(outs[-1]), "--replicates", "2", "--set", "duration_s=6",
                     "--workers", workers, "--quiet"]) == 0
    # every metric of the DPC runs but the wall-clock ones is a function of the seed
    assert compare_summaries(outs[0] / "summary.parquet", outs[1] / "summary.parquet") == []
    table = rows(outs[0] / "summary.parquet")
    assert len(table) == 4 and all(r["status"] == "ok" for r in table)
    assert main(["report", str(outs[0]), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "paired on the same seeds, variant - dpc:" in text
    robust = [r for r in table if r["variant"] == "robust_dpc"]
    assert all(r["metric.agents.agent1.qp_infeasible"] == 0 for r in robust)

def test_workers_that_cannot_start_stop_the_sweep(tmp_path, capfd):
    plugin = tmp_path / "parent_only.py"
    plugin.write_text("import multiprocessing\n"
                      "if multiprocessing.parent_process() is not None:\n"
                      "    raise ImportError('not in a worker')\n")
    path = toy_sweep(tmp_path, GRID)
    path.write_text(path.read_text().replace(f"imports: [{TOY}]",
                                             f"imports: [{TOY}, {plugin}]"))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2",
                 "--quiet"]) == 3     # the sweep cannot be carried out (was 1)
    # one line, the traceback in a file (it was printed from every worker)
    err = capfd.readouterr().err
    assert f"sweep workers fail to start: importing {plugin} raised ImportError: not in a " \
           "worker; traceback saved to " in err and "Traceback" not in err
    saved = Path(err.split("traceback saved to ")[1].split()[0])
    assert "raise ImportError('not in a worker')" in saved.read_text()
    assert Journal(tmp_path / "out" / "journal.jsonl").read() == {}


def test_a_worker_whose_imports_block_stops_the_pool(tmp_path):
    """A plug-in whose import blocks in the workers hung the sweep for ever
    (a run's timeout_s starts with the run); a worker not ready
    ``startup_s`` after it started stops the pool, within a few seconds of
    that bound (here 3 s, 120 s by default)."""
    from netsim.sweeps import PoolError
    from netsim.sweeps.local_pool import LocalPool

    plugin = tmp_path / "blocks.py"
    plugin.write_text("import multiprocessing, time\n"
                      "if multiprocessing.parent_process() is not None:\n"
                      "    time.sleep(3600)\n")
    pool = LocalPool(1, imports=[str(plugin)], startup_s=3.0)
    t0 = time.monotonic()
    with pytest.raises(PoolError, match="not ready 3 s after starting"):
        pool.run([{"run_id": "never"}], lambda result: None)
    assert 3.0 <= time.monotonic() - t0 < 30.0


def test_workers_run_with_one_blas_thread(tmp_path):
    plugin = tmp_path / "threads.py"
    plugin.write_text(f"""\
import os

from netsim.experiments import setup_registry
from netsim.sweeps import import_plugin

import_plugin({str(TOY)!r})      # once per process, as the sweep imports it


@setup_registry.register("toy_threads")
class Threads(setup_registry.get("toy_loop")):
    def build(self, sim, params, networks):
        run = super().build(sim, params, networks)
        metrics = run.metrics
        run.metrics = lambda: {{**metrics(), "omp": int(os.environ["OMP_NUM_THREADS"]),
                               "openblas": int(os.environ["OPENBLAS_NUM_THREADS"])}}
        return run
""")
    (tmp_path / "toy.yaml").write_text(EXPERIMENT.format(duration=1.0).replace(
        "toy_loop", "toy_threads"))
    path = tmp_path / "sweep.yaml"
    path.write_text(f"name: threads\nbase: toy.yaml\nimports: [{plugin}]\nseed: 1\n"
                    "replicates: 2\n")
    before = os.environ.get("OMP_NUM_THREADS")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2",
                 "--quiet"]) == 0
    assert all(r["metric.omp"] == 1 and r["metric.openblas"] == 1
               for r in rows(tmp_path / "out" / "summary.parquet"))
    assert os.environ.get("OMP_NUM_THREADS") == before       # this process keeps its own


def test_retry_failed_and_report_of_an_unfinished_sweep(tmp_path, capsys):
    body = ("seed: 2\nreplicates: 2\nretries: 0\nvariants:\n  ok: {}\n"
            "  error: {set: {setup.raise_error: true}}\nmetrics: [iae, nosuch]\n")
    path = toy_sweep(tmp_path, body)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--retry-failed",
                 "--quiet"]) == 0
    assert "2 ok, 2 failed of 4 runs (2 run now, 2 done before)" in capsys.readouterr().out
    lines = (out / "journal.jsonl").read_text().splitlines()
    assert len(lines) == 6 and [json.loads(x)["variant"] for x in lines[4:]] == ["error"] * 2
    # a sweep killed before its summary: the report writes one from the journal
    (out / "summary.parquet").unlink()
    (out / "journal.jsonl").write_text("\n".join(lines[:3]) + "\n")
    assert main(["report", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("toy sweep: 3 runs (2 ok, 1 failed)")
    assert "nosuch: left out: no metric matches 'nosuch'" in text


def test_the_sweep_page_code_block_reads_a_summary(tmp_path, monkeypatch):
    """docs/sweep.md's Python block, on a toy sweep written where it looks."""
    import re

    out = tmp_path / "runs" / "dpc_vs_robust"
    out.parent.mkdir()
    assert main([
        "sweep", str(toy_sweep(tmp_path, GRID.replace("replicates: 5", "replicates: 1"))),
        "--out", str(out), "--workers", "0", "--quiet"]) == 0
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "sweep.md").read_text(),
                        flags=re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "docs/sweep.md", "exec"), namespace)
    assert len(namespace["rows"]) == 2 * 2 * 1     # variants x points x replicates


def test_integer_samples_are_the_integers_of_the_range_each_as_likely():
    """integer: true rounded the draws of [low, high]: [100.2, 100.4] gave 100,
    outside the range, and the ends of [1, 3] got half the chance of 2. Now
    each integer in the range has 1/k of the draws (binomial: 3000 draws,
    1/3 each, standard deviation 25.8; 5 of them allowed), none outside,
    also on a log scale; a range without an integer is refused."""
    from collections import Counter

    from pydantic import ValidationError as PydanticValidationError

    from netsim.sweeps.seeds import sample
    from netsim.sweeps.spec import SampleSpec

    n = 3000
    for low, high, scale in ((1, 3, "linear"), (0.6, 3.4, "linear"), (1, 3, "log")):
        spec = SampleSpec(low=low, high=high, n=n, method="uniform", scale=scale, integer=True)
        values = sample({"x": spec}, 7, n, "uniform")["x"]
        counts = Counter(values)
        assert set(counts) == {1, 2, 3}, (low, high, counts)
        if scale == "linear":
            assert all(abs(c - n / 3) < 5 * 25.8 for c in counts.values()), counts
    with pytest.raises(PydanticValidationError, match="holds no integer"):
        SampleSpec(low=100.2, high=100.4, n=2, integer=True)


def test_a_plugin_that_exits_at_import_is_refused_at_its_line(tmp_path, capsys):
    """sys.exit(7) in a plug-in's import ended validate and sweep with exit 7
    and no message; it is the imports entry's problem, at its line."""
    plugin = tmp_path / "exits.py"
    plugin.write_text("import sys\nsys.exit(7)\n")
    path = toy_sweep(tmp_path, GRID)
    path.write_text(path.read_text().replace(f"imports: [{TOY}]", f"imports: [{plugin}]"))
    assert main(["validate", str(path)]) == 1
    assert f"{path}:3:" in (err := capsys.readouterr().err) and "SystemExit: 7" in err


def test_a_confidence_next_to_one_gives_a_finite_interval_and_no_warning():
    """At a level 1.1e-16 below 1, (1 + level) / 2 is 1.0 in floating point and
    its quantile infinite (an interval of [-inf, inf], and NaN with a
    RuntimeWarning for identical values). The tail's own probability keeps
    it finite: with two values the t law has one degree of freedom, the
    Cauchy law, whose upper quantile at p is cot(pi p) exactly."""
    import warnings

    level = 0.9999999999999999
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mean, lo, hi = t_interval([1.0, 2.0], level)
        assert t_interval([3.0, 3.0, 3.0], level) == (3.0, 3.0, 3.0)
    q = 1 / math.tan(math.pi * (1 - level) / 2)        # 5.7e15
    sd = math.sqrt(0.5)
    assert mean == 1.5 and math.isclose(hi - mean, q * sd / math.sqrt(2), rel_tol=1e-9)
    assert math.isclose(mean - lo, hi - mean, rel_tol=1e-12) and math.isfinite(lo)
