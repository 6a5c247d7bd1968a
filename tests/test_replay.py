"""netsim replay: MCAP to Rerun, series with as many rows as messages."""
import json
import os
import subprocess
from collections import Counter
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.logs import read_log
from procs import ENV, kill_once_written

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(["run", str(ROOT / "experiments/thesis/6_2_dpc_with_delay.yaml"), "--out",
                 str(out), "--quiet", "--set", "outputs.figures=false"]) == 0
    return out


def test_replay_writes_an_rrd_that_verifies(run_dir, capsys):
    rrd = run_dir / "run.rrd"
    assert main(["replay", str(run_dir / "run.mcap"), "--rrd", str(rrd)]) == 0
    assert "series" in capsys.readouterr().out
    _verify(rrd)


def test_series_rows_equal_mcap_messages(run_dir):
    from netsim.views import series_of

    series, events = series_of(run_dir / "run.mcap")
    counts = Counter(topic for topic, _, _ in read_log(run_dir / "run.mcap"))
    assert len(series["/robot1/state/x"][0]) == counts["/robot1/state"] == 300
    assert len(series["/robot2/meas/arrival_s"][0]) == counts["/robot2/meas"]
    assert len(series["/net/uwb/packets/sent/seq"][0]) + \
        len(series["/net/uwb/packets/delivered/seq"][0]) == counts["/net/uwb/packets"]
    qp_rows = len(series["/ctrl2/qp/iterations"][0])
    assert qp_rows == counts["/ctrl2/qp"]
    assert any("fallback" in e[1] or "candidate" in e[1] for e in events)


def test_the_arena_is_drawn_from_the_state(run_dir):
    from netsim.views import mcap_to_rrd

    rows = mcap_to_rrd(run_dir / "run.mcap", run_dir / "arena.rrd")
    counts = Counter(topic for topic, _, _ in read_log(run_dir / "run.mcap"))
    assert rows["/arena/robot1"] == rows["/arena/robot2"] == counts["/robot1/state"]
    assert rows["/arena/link_robot1_robot2"] == counts["/robot1/state"]
    # a tube and a planned path around every nominal state the controllers logged
    assert rows["/arena/tube2"] == rows["/arena/plan2"] == counts["/ctrl2/plan"]
    # QP solve times come from the wall-clock side file, one per QP
    assert rows["/ctrl2/qp/solve_time_s"] == counts["/ctrl2/qp"]


def test_live_stream_matches_the_log(tmp_path):
    """``--live`` (here to a file sink: no viewer on a test machine) streams the
    same rows as the replay of the run's log, and the stream verifies."""
    from netsim.views import mcap_to_rrd

    out = tmp_path / "live"
    live = tmp_path / "live.rrd"
    assert main(["run", str(ROOT / "experiments/thesis/6_5_robust_path_tracking.yaml"), "--out",
                 str(out), "--quiet", "--set", "outputs.figures=false", "--set",
                 "duration_s=20", "--live-rrd", str(live)]) == 0
    _verify(live)
    counts = Counter(topic for topic, _, _ in read_log(out / "run.mcap"))
    replayed = mcap_to_rrd(out / "run.mcap", tmp_path / "replay.rrd")
    assert replayed["/arena/goal1"] == 5        # the five waypoints of 6.5
    assert replayed["/arena/tube1"] == counts["/ctrl1/plan"] == 98
    # live skips only the routine task events (releases, completions)
    live_rows = json.loads((out / "metrics.json").read_text())["run"]["live_rows"]
    assert live_rows == sum(n for e, n in replayed.items() if not e.startswith("/tasks"))


def test_live_stream_to_a_grpc_proxy(tmp_path):
    """``--connect URL`` to a headless Rerun gRPC server (what a viewer connects to)."""
    import socket
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    # its own session: the ``rerun`` script starts the real binary as a child
    server = subprocess.Popen(["rerun", "--serve-grpc", "--port", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    try:
        for _ in range(100):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        out = tmp_path / "grpc"
        assert main(["run", str(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml"), "--out",
                     str(out), "--quiet", "--set", "outputs.figures=false", "--set",
                     "duration_s=10", "--connect",
                     f"rerun+http://127.0.0.1:{port}/proxy"]) == 0
        assert server.poll() is None
    finally:
        os.killpg(server.pid, 15)
        server.wait(timeout=30)


def _verify(rrd):
    env = dict(os.environ)
    subprocess.run(["rerun", "analytics", "disable"], capture_output=True, env=env, timeout=60)
    out = subprocess.run(["rerun", "rrd", "verify", str(rrd)], capture_output=True, text=True,
                         env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "verified without error" in (out.stdout + out.stderr)


def test_a_run_killed_with_sigkill_replays(tmp_path):
    """``netsim run`` killed halfway: its log holds every message up to the last
    flush (one per simulated second), and ``replay`` reads it."""
    import sys

    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "netsim.cli", "run",
                             str(ROOT / "experiments/thesis/6_4_robust_dpc_replica.yaml"),
                             "--out", str(out), "--quiet", "--set", "duration_s=3600"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    log = out / "run.mcap"
    kill_once_written(proc, log, 400_000)
    msgs = list(read_log(log))
    last_s = msgs[-1][1] / 1e9
    assert last_s > 5.0
    # whole simulated seconds: every state record up to the last flush is there
    states = [t for topic, t, _ in msgs if topic == "/robot1/state"]
    assert len(states) == round(max(states) / 1e8) + 1
    rrd = tmp_path / "killed.rrd"
    assert main(["replay", str(log), "--rrd", str(rrd)]) == 0
    _verify(rrd)


def test_no_display_is_a_clear_error_not_a_hung_viewer(tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    # the file is checked first: a missing one is named, whatever the display
    assert main(["replay", str(tmp_path / "run.mcap")]) == 1
    assert "run.mcap: No such file" in capsys.readouterr().err
    assert main(["run", str(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml"), "--out",
                 str(tmp_path / "short"), "--quiet", "--set", "duration_s=1",
                 "--set", "outputs.figures=false"]) == 0
    assert main(["replay", str(tmp_path / "short" / "run.mcap")]) == 2
    assert "--rrd" in capsys.readouterr().err
    assert main(["run", str(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml"), "--out",
                 str(tmp_path / "out"), "--live"]) == 2
    assert "--connect" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_without_rerun_sdk_replay_and_live_say_how_to_install_it(tmp_path, monkeypatch,
                                                                  capsys, run_dir):
    """No rerun-sdk: one line naming the [viewer] extra, no traceback."""
    import sys

    monkeypatch.setitem(sys.modules, "rerun", None)      # import rerun -> ImportError
    assert main(["replay", str(run_dir / "run.mcap"), "--rrd", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install -e '.[viewer]'" in err
    assert main(["run", str(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml"), "--out",
                 str(tmp_path / "out"), "--live-rrd", str(tmp_path / "live.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[viewer]" in err and not (tmp_path / "out").exists()
