"""The ``netsim`` command's contract (docs/cli.md, "Exit status"): every bad
input ends with one clear line and its exit code, never a traceback; output
folders are never mixed; a killed run's log is recovered into a complete
MCAP; --version and help texts."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.logs import read_log
from procs import ENV, kill_once_written

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "experiments" / "thesis"
E61 = str(THESIS / "6_1_nominal_dpc.yaml")
SWEEP = str(ROOT / "experiments" / "sweeps" / "delay_sweep.yaml")
CSV = str(ROOT / "experiments" / "data" / "uwb_delay_table_3_1.csv")


def netsim(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m netsim.cli ARGS`` in a process of its own."""
    return subprocess.run([sys.executable, "-m", "netsim.cli", *args], capture_output=True,
                          text=True, env=ENV, timeout=timeout)


# (arguments, exit code, what stderr says); {tmp} is a fresh folder, {file} a file in it
CASES = {
    "run_missing_file": (["run", "/nonexistent.yaml", "--out", "{tmp}/o"], 1,
                         "/nonexistent.yaml:1:1: (file): cannot read: No such file or directory"),
    "run_a_folder": (["run", str(THESIS), "--out", "{tmp}/o"], 1, "Is a directory"),
    "validate_missing_file": (["validate", "/nonexistent.yaml"], 1, "No such file"),
    "validate_a_folder": (["validate", str(THESIS)], 1, "Is a directory"),
    "design_missing_file": (["design", "/nonexistent.yaml"], 1, "No such file"),
    "design_a_folder": (["design", str(THESIS)], 1, "Is a directory"),
    "out_under_proc": (["run", E61, "--out", "/proc/netsim-test/out", "--quiet", "--set",
                        "duration_s=1"], 1, "cannot use it as the output folder"),
    "out_onto_a_file": (["run", E61, "--out", "{file}", "--set", "duration_s=1"], 1,
                        "exists and is not a folder"),
    "sweep_missing_file": (["sweep", "/nonexistent.yaml", "--out", "{tmp}/o"], 1,
                           "No such file"),
    "sweep_a_folder": (["sweep", str(THESIS), "--out", "{tmp}/o"], 1, "Is a directory"),
    "replay_missing_file": (["replay", "/nonexistent.mcap", "--rrd", "{tmp}/x.rrd"], 1,
                            "No such file"),
    "replay_a_csv": (["replay", CSV, "--rrd", "{tmp}/x.rrd"], 1,
                     "not an MCAP log: text beginning '# Thesis"),
    "recover_a_csv": (["recover", CSV, "--out", "{tmp}/x.mcap"], 1, "not an MCAP log"),
    "resume_missing_folder": (["sweep", SWEEP, "--out", "{tmp}/o", "--resume"], 1,
                              "no sweep to resume here (no such folder)"),
    "set_without_equals": (["run", E61, "--out", "{tmp}/o", "--set", "duration_s"], 2,
                           "argument --set: --set needs key.path=value"),
    "set_bad_index": (["run", E61, "--out", "{tmp}/o", "--set", "setup.x0_deviation.99=1"],
                      2, "--set setup.x0_deviation.99=1: " + E61 + " has no such path"),
    "set_bad_index_design": (["design", E61, "--set", "setup.x0_deviation.99=1"], 2,
                             "has no such path"),
    "set_bad_index_sweep": (["sweep", SWEEP, "--dry-run", "--set", "setup.x0_deviation.99=1"],
                            2, "(command line):0:0: --set setup.x0_deviation.99"),
    "set_bad_yaml": (["run", E61, "--out", "{tmp}/o", "--set", "duration_s=[1"], 2,
                     "the value is not valid YAML"),
    "negative_workers": (["sweep", SWEEP, "--out", "{tmp}/o", "--workers", "-1"], 2,
                         "argument --workers: must be >= 0, got -1"),
    "resume_and_force": (["sweep", SWEEP, "--out", "{tmp}/o", "--resume", "--force"], 2,
                         "not allowed with argument --resume"),
    "unknown_option": (["run", E61, "--out", "{tmp}/o", "--colour"], 2,
                       "unrecognized arguments: --colour"),
    "infeasible_run": (["run", str(THESIS / "6_4_robust_dpc.yaml"), "--out", "{tmp}/o",
                        "--quiet", "--set", "setup.design.v_bound=[95,80]"], 3,
                       "cannot run: infeasible DPC design"),
    "infeasible_design": (["design", str(THESIS / "6_4_robust_dpc.yaml"), "--set",
                           "setup.design.v_bound=[95,80]"], 3, "the design is infeasible"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gets_one_clear_line_and_its_exit_code(case, tmp_path):
    args, code, says = CASES[case]
    (tmp_path / "a_file").write_text("not a folder\n")
    args = [a.format(tmp=tmp_path, file=tmp_path / "a_file") for a in args]
    done = netsim(*args)
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr and says in done.stderr, done.stderr
    if code != 2:        # argparse's usage lines come before its one error line
        assert len(done.stderr.strip().splitlines()) == 1 or case.endswith("_run"), done.stderr
    assert not (tmp_path / "o").exists()          # nothing written
    if case == "infeasible_design":               # the report itself still goes to stdout
        assert "INFEASIBLE" in done.stdout and "Xhat" in done.stdout


def test_version_and_design_ok():
    from importlib.metadata import version

    done = netsim("--version")
    assert (done.returncode, done.stdout.strip()) == (0, f"netsim {version('netsim')}")
    done = netsim("design", E61)
    assert done.returncode == 0 and "feasible: every set non-empty" in done.stdout


def test_help_has_no_markup_and_describes_every_argument(capsys, monkeypatch):
    """``netsim --help`` and each command's: no ``markup`` from docstrings,
    and every argument (positional or option) has its description."""
    monkeypatch.setenv("COLUMNS", "100")
    commands = ["example", "validate", "run", "replay", "recover", "design", "sweep", "report"]
    for argv in [["--help"]] + [[c, "--help"] for c in commands]:
        assert main(argv) == 0
        text = capsys.readouterr().out
        assert "``" not in text and ":class:" not in text and ":func:" not in text, argv
        lines = text.splitlines()
        section = None
        for i, line in enumerate(lines):
            if line and not line.startswith(" "):
                section = line if line.endswith(":") else None
                continue
            if section is None or not re.match(r"  \S", line):
                continue            # an argument's entry is indented by exactly two spaces
            described = re.search(r"\S {2,}\S", line.strip()) or (
                i + 1 < len(lines) and re.match(r" {3,}\S", lines[i + 1])
                and not re.match(r"  \S", lines[i + 1]))
            assert described, f"netsim {' '.join(argv)}: no description for {line.strip()!r}"
    assert main(["run", "--help"]) == 0
    assert "--force" in capsys.readouterr().out


def test_an_internal_error_names_its_saved_traceback(tmp_path, monkeypatch, capsys):
    import tempfile

    import netsim.experiments.runner as runner

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(runner, "run_experiment", broken)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert main(["run", E61, "--out", str(tmp_path / "o")]) == 4
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    saved = Path(re.search(r"traceback saved to (\S+)", err).group(1))
    assert saved.parent == tmp_path and "ZeroDivisionError: a bug" in saved.read_text()
    assert f"netsim run {E61}" in saved.read_text()
    assert main(["run", E61, "--out", str(tmp_path / "o"), "--debug"]) == 4
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "traceback printed above" in err


def test_out_must_be_empty_unless_force_clears_it(tmp_path, capsys):
    out = tmp_path / "out"
    short = ["--quiet", "--set", "duration_s=2", "--set", "outputs.figures=false"]
    assert main(["run", E61, "--out", str(out), *short]) == 0
    assert (out / "run.wallclock.jsonl").exists()
    (out / "figures").mkdir()
    (out / "figures" / "old.png").write_bytes(b"old")
    assert main(["run", E61, "--out", str(out), *short]) == 1
    assert "not empty (4 entries)" in capsys.readouterr().err
    # with the solve times in the log there is no side file: the old one must go
    assert main(["run", E61, "--out", str(out), *short, "--force", "--set",
                 "outputs.wall_clock_in_log=true"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "run.mcap"]
    # an infeasible design writes nothing, and so clears nothing
    assert main(["run", str(THESIS / "6_4_robust_dpc.yaml"), "--out", str(out), "--force",
                 "--quiet", "--set", "setup.design.v_bound=[95,80]"]) == 3
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "run.mcap"]
    # --force never deletes what the command reads
    mine = out / "mine.yaml"
    mine.write_text(Path(E61).read_text())
    assert main(["run", str(mine), "--out", str(out), "--force", *short]) == 1
    assert "--force would delete" in capsys.readouterr().err and mine.exists()


def test_a_killed_runs_log_is_recovered_for_any_mcap_reader(tmp_path, capsys):
    from mcap.reader import make_reader

    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "netsim.cli", "run",
                             str(THESIS / "6_2_dpc_with_delay.yaml"), "--out", str(out),
                             "--quiet", "--set", "duration_s=100000", "--set",
                             "outputs.figures=false"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    log = out / "run.mcap"
    kill_once_written(proc, log, 150_000)
    broken = list(read_log(log))
    assert len(broken) > 1000
    with log.open("rb") as fh, pytest.raises(Exception):   # the default reader needs a footer
        list(make_reader(fh).iter_messages())
    # replay copes, and says what to do
    assert main(["replay", str(log), "--rrd", str(tmp_path / "killed.rrd")]) == 0
    assert f"netsim recover {log}" in capsys.readouterr().err
    fixed = tmp_path / "fixed.mcap"
    done = netsim("recover", str(log), "--out", str(fixed))
    assert done.returncode == 0, done.stderr
    assert f"{len(broken)} messages" in done.stdout
    with fixed.open("rb") as fh:
        reader = make_reader(fh)
        messages = [(c.topic, m.log_time, json.loads(m.data))
                    for _, c, m in reader.iter_messages(log_time_order=False)]
        assert reader.get_summary().statistics.message_count == len(broken)
        assert {a.name for a in reader.iter_attachments()} >= {"experiment.yaml"}
        assert any(m.name == "run" for m in reader.iter_metadata())
    assert messages == broken
    assert (tmp_path / "fixed.wallclock.jsonl").exists()       # the side file comes along
    # the default place, and a log that needs nothing
    assert main(["recover", str(log)]) == 0
    assert (out / "run.recovered.mcap").exists()
    assert main(["recover", str(fixed)]) == 0
    assert "nothing to recover" in capsys.readouterr().out


def test_replay_refuses_an_mcap_of_another_writer(tmp_path, capsys):
    from mcap.writer import Writer

    other = tmp_path / "other.mcap"
    with other.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="someone-else")
        w.finish()
    assert main(["replay", str(other), "--rrd", str(tmp_path / "x.rrd")]) == 1
    assert "not a netsim log (written by 'someone-else')" in capsys.readouterr().err
    assert not (tmp_path / "x.rrd").exists()
    (tmp_path / "empty.mcap").write_bytes(b"")
    assert main(["replay", str(tmp_path / "empty.mcap"), "--rrd", str(tmp_path / "x.rrd")]) == 1
    assert "empty file" in capsys.readouterr().err


def test_python_dash_m_netsim_is_the_command():
    """``python -m netsim`` runs the same entry point as the ``netsim`` script."""
    from netsim import __version__

    done = subprocess.run([sys.executable, "-m", "netsim", "--version"], capture_output=True,
                          text=True, timeout=120, env=ENV)
    assert done.returncode == 0, done.stderr
    assert __version__ in done.stdout
