"""netsim run: an experiment file to run.mcap, metrics.json and figures."""
import json
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.logs import read_log, read_metadata
from procs import ENV

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "experiments" / "thesis"


def run(tmp_path, name, *extra):
    out = tmp_path / name
    assert main(["run", str(THESIS / name), "--out", str(out), "--quiet", *extra]) == 0
    return out, json.loads((out / "metrics.json").read_text())


def test_run_writes_log_metrics_and_figures(tmp_path):
    out, metrics = run(tmp_path, "6_1_nominal_dpc.yaml")
    assert {p.name for p in (out / "figures").iterdir()} == {
        "tracking_2d.png", "tracking_xy.png", "inputs.png"}
    msgs = list(read_log(out / "run.mcap"))
    assert len(msgs) == metrics["run"]["log_messages"] > 1000
    topics = {m[0] for m in msgs}
    assert {"/robot1/state", "/robot2/state", "/robot1/meas", "/robot2/meas", "/ctrl1/qp",
            "/ctrl2/plan", "/net/peers/packets", "/tasks/agent1/controller"} <= topics
    meas = [m[2] for m in msgs if m[0] == "/robot2/meas"]
    assert len(meas) == metrics["run"]["simulated_s"] / 0.2    # no delay: one per period
    assert all(m["sample_s"] == m["sent_s"] == m["arrival_s"] for m in meas)
    plan = next(m[2] for m in msgs if m[0] == "/ctrl2/plan")
    assert {"x_hat", "x_ref", "x_plan", "x_ref_plan", "u_hat"} <= set(plan)
    side = (out / "run.wallclock.jsonl").read_text().splitlines()
    assert len(side) == sum(1 for m in msgs if m[2]["kind"] == "qp")   # solve times, aside
    meta = read_metadata(out / "run.mcap")
    assert meta["seed"] == "0" and meta["experiment"] == "6.1 nominal DPC"
    assert "version.numpy" in meta and meta["git_revision"]


def test_6_1_settles_without_overshoot_and_6_2_overshoots_and_settles_later(tmp_path):
    _, m61 = run(tmp_path, "6_1_nominal_dpc.yaml")
    axes61 = m61["agents"]["agent2"]["axes"]
    assert axes61["x"]["overshoot_mm"] == 0.0 and axes61["y"]["overshoot_mm"] == 0.0
    assert m61["max_violation"] == {"position_mm": 0.0, "velocity_mm_s": 0.0, "force_mN": 0.0}
    for seed in range(3):       # a folder each: --out must be new or empty
        _, m62 = run(tmp_path / f"seed{seed}", "6_2_dpc_with_delay.yaml", "--seed", str(seed))
        axes62 = m62["agents"]["agent2"]["axes"]
        assert axes62["x"]["overshoot_mm"] > 1.0
        assert m62["settling_time_s"] > m61["settling_time_s"]
        assert m62["packets"]["uwb"]["delay_mean_ms"] > 150
    # with the delay, a measurement arrives (arrival - sent) after it is sent,
    # and its topic carries all three instants
    out, _ = run(tmp_path / "log", "6_2_dpc_with_delay.yaml", "--seed", "1")
    meas = [m[2] for m in read_log(out / "run.mcap") if m[0] == "/robot1/meas"]
    delays = [m["arrival_s"] - m["sent_s"] for m in meas]
    assert all(m["sent_s"] == m["sample_s"] for m in meas)
    assert 0.18 < sum(delays) / len(delays) < 0.23 and min(delays) > 0


def test_solve_times_in_the_log_on_request(tmp_path):
    out, _ = run(tmp_path, "6_1_nominal_dpc.yaml", "--set", "outputs.wall_clock_in_log=true",
                 "--set", "duration_s=4", "--set", "outputs.figures=false")
    qps = [m[2] for m in read_log(out / "run.mcap") if m[0] == "/ctrl1/qp"]
    assert len(qps) == 20 and all(0 < q["solve_time_s"] < 1 for q in qps)
    assert not (out / "run.wallclock.jsonl").exists()


def test_same_seed_same_log_bytes(tmp_path):
    a, _ = run(tmp_path / "a", "6_2_dpc_with_delay.yaml", "--seed", "4")
    b, _ = run(tmp_path / "b", "6_2_dpc_with_delay.yaml", "--seed", "4")
    assert (a / "run.mcap").read_bytes() == (b / "run.mcap").read_bytes()


def test_ctrl_c_stops_cleanly_with_the_log_finished(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from mcap.reader import make_reader

    out = tmp_path / "interrupted"
    # the child's output goes to files, not pipes nobody reads while it runs (a
    # child that writes more than a pipe holds would block there), and they say
    # what it was doing if it does not stop
    err_path = tmp_path / "stderr.txt"
    with err_path.open("w") as err_file:
        # the child starts with Python's own Ctrl-C handler: a process that
        # inherits SIGINT ignored keeps it ignored (as a shell's background job
        # should), and in the clean-clone CI this test's parent, a pytest worker,
        # had it so: the SIGINT sent 1.5 s into the run, with 156 kB logged, went
        # unheard for 120 s (twice), while the test passes alone and under load
        argv = ["netsim", "run", str(THESIS / "6_2_dpc_with_delay.yaml"), "--out", str(out),
                "--quiet", "--set", "duration_s=100000"]
        child = ("import runpy, signal, sys; "
                 "signal.signal(signal.SIGINT, signal.default_int_handler); "
                 f"sys.argv = {argv!r}; runpy.run_module('netsim.cli', run_name='__main__')")
        proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.DEVNULL,
                                stderr=err_file, text=True, env=ENV)
        deadline = time.time() + 120
        log = out / "run.mcap"
        while time.time() < deadline and (not log.exists() or log.stat().st_size < 100_000):
            time.sleep(0.1)
        waited = time.time() - (deadline - 120)
        log_bytes = log.stat().st_size if log.exists() else None
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=120)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            pytest.fail(f"no exit 120 s after SIGINT (sent after {waited:.1f} s, log "
                        f"{log_bytes} bytes); stderr: {err_path.read_text()[-2000:]}")
    stderr = err_path.read_text()
    assert proc.returncode == 130, stderr
    with log.open("rb") as fh:
        summary = make_reader(fh).get_summary()      # a finished file has its summary
    assert summary is not None and summary.statistics.message_count > 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["run"]["interrupted"] and 0 < metrics["run"]["simulated_s"] < 100000


#: A child that raises KeyboardInterrupt where Ctrl-C would land in a short
#: command: while ``netsim`` imports its API (when ``netsim.plants`` is
#: first imported), as the SIGINT of a user's Ctrl-C would.
_INTERRUPTED_IMPORT = """
import sys
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "netsim.plants":
            raise KeyboardInterrupt
sys.meta_path.insert(0, Interrupt())
{body}
"""


@pytest.mark.parametrize("body", ["import netsim", "from netsim.cli import entry; entry()"])
def test_ctrl_c_while_netsim_imports_is_one_line_not_a_traceback(body):
    import signal
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED_IMPORT.format(body=body)],
                          capture_output=True, text=True, env=ENV, timeout=120)
    assert proc.stderr == "netsim: interrupted\n"
    # CPython ends on an uncaught interrupt by SIGINT: a shell's status 130
    assert proc.returncode == -signal.SIGINT


def test_netsim_leaves_the_excepthook_as_it_found_it_once_imported():
    import subprocess
    import sys

    child = ("import sys; before = sys.excepthook; import netsim; "
             "print(sys.excepthook is before)")
    proc = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True,
                          env=ENV, timeout=120)
    assert proc.stdout == "True\n", proc.stderr


def test_interrupt_hook_tells_an_interrupt_and_passes_the_rest_on(capsys):
    from netsim.errors import interrupt_hook

    seen = []
    hook = interrupt_hook(lambda *exc: seen.append(exc[0]))
    hook(KeyboardInterrupt, KeyboardInterrupt(), None)
    hook(ValueError, ValueError("x"), None)
    assert capsys.readouterr().err == "netsim: interrupted\n"
    assert seen == [ValueError]


def test_infeasible_design_is_reported_not_a_traceback(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["run", str(THESIS / "6_4_robust_dpc.yaml"), "--out", str(out), "--quiet",
                 "--set", "setup.design.v_bound=[95,80]"])
    err = capsys.readouterr().err
    assert code == 3            # valid input that cannot be carried out (was 1)
    assert "cannot run: infeasible DPC design" in err and "Xhat is empty" in err
    assert "Traceback" not in err and not out.exists()
