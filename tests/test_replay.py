"""netsim replay: MCAP to Rerun, series with as many rows as messages."""
import os
import subprocess
from collections import Counter
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.mcap_log import read_log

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
    env = dict(os.environ)
    subprocess.run(["rerun", "analytics", "disable"], capture_output=True, env=env, timeout=60)
    out = subprocess.run(["rerun", "rrd", "verify", str(rrd)], capture_output=True, text=True,
                         env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "verified without error" in (out.stdout + out.stderr)


def test_series_rows_equal_mcap_messages(run_dir):
    from netsim.rerun_replay import series_of

    series, events = series_of(run_dir / "run.mcap")
    counts = Counter(topic for topic, _, _ in read_log(run_dir / "run.mcap"))
    assert len(series["/carts/state/x"][0]) == counts["/carts/state"]
    assert len(series["/net/uwb/packets/sent/seq"][0]) + \
        len(series["/net/uwb/packets/delivered/seq"][0]) == counts["/net/uwb/packets"]
    qp_rows = len(series["/agent2/controller/qp/iterations"][0])
    assert qp_rows == counts["/agent2/controller/qp"]
    assert any("fallback" in e[2] or "candidate" in e[2] for e in events)


def test_the_arena_is_drawn_from_the_state(run_dir):
    from netsim.rerun_replay import mcap_to_rrd

    rows = mcap_to_rrd(run_dir / "run.mcap", run_dir / "arena.rrd")
    counts = Counter(topic for topic, _, _ in read_log(run_dir / "run.mcap"))
    assert rows["/arena/cart1"] == rows["/arena/cart2"] == counts["/carts/state"]
    assert rows["/arena/link_cart1_cart2"] == counts["/carts/state"]
