"""Chapter 7 as experiment files: robust networked DPC on the E-PUCK replica
(the ``dpc_replica`` setup kind), from opposite and adjacent starts."""
import json
from pathlib import Path

import numpy as np
import pytest

from netsim.cli import main
from netsim.logs import read_log

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "experiments" / "thesis"


def run(tmp_path, name, seed):
    out = tmp_path / f"{name}-{seed}"
    assert main(["run", str(THESIS / name), "--out", str(out), "--quiet", "--seed", str(seed),
                 "--set", "outputs.figures=false"]) == 0
    return out, json.loads((out / "metrics.json").read_text())


@pytest.mark.parametrize("name", ["7_1_replica_opposite.yaml", "7_2_replica_adjacent.yaml"])
def test_chapter_7_regulates_without_infeasibility_or_violation(tmp_path, name):
    """7.3: the robust controllers always found a feasible solution, kept the
    velocity and force limits, and brought the robots to their equilibria."""
    for seed in range(3):
        out, m = run(tmp_path, name, seed)
        for agent in m["agents"].values():
            assert agent["qp_infeasible"] == 0 and agent["fallbacks"] == 0
        assert m["max_violation"] == {"position_mm": 0.0, "velocity_mm_s": 0.0,
                                      "force_mN": 0.0}
        assert m["settling_time_s"] < 20.0
        # the last 20 s within 30 mm of the equilibria, from 198 mm away
        for robot in ("/robot1/state", "/robot2/state"):
            x = np.array([p["x"] for t, p in ((t, p) for tp, t, p in read_log(out / "run.mcap")
                                                if tp == robot) if t >= 40e9])
            assert np.hypot(x[:, 0], x[:, 2]).max() < 30.0


def test_chapter_7_starts_at_the_feasible_limit_of_algorithm_4_1():
    """The files start 198 mm from the equilibria because Algorithm 4.1 with
    the robust design succeeds there and fails a little further out."""
    from dpc.casestudy.model import carts_model
    from dpc.mpc import design as dsg
    from dpc.mpc.references import algorithm_4_1
    from dpc.plugin.params import ReplicaParams

    d = dsg.cached_design(carts_model(), ReplicaParams().design.settings())

    def x0(dev):
        x = np.zeros(8)
        dev = np.asarray(dev, float)
        x[0::4], x[2::4] = dev[:, 0], dev[:, 1]
        return x

    for geometry in ([[-1, 1], [1, -1]], [[1, -1], [1, -1]]):
        g = np.asarray(geometry, float)
        algorithm_4_1(d, x0(140 * g))
        with pytest.raises(dsg.DesignError):
            algorithm_4_1(d, x0(150 * g))


def test_replica_log_topics_and_arena(tmp_path):
    """The replica's log has the same topic names as the carts' and replays with
    the tubes around each controller's nominal state."""
    from collections import Counter

    from netsim.views import mcap_to_rrd

    out, m = run(tmp_path, "7_1_replica_opposite.yaml", 0)
    counts = Counter(topic for topic, _, _ in read_log(out / "run.mcap"))
    assert {"/robot1/state", "/robot1/meas", "/ctrl1/plan", "/ctrl2/qp", "/net/uwb/packets",
            "/net/bluetooth/packets", "/tasks/ctrl1/controller"} <= set(counts)
    rows = mcap_to_rrd(out / "run.mcap", tmp_path / "r.rrd")
    assert rows["/arena/tube1"] == rows["/arena/plan1"] == counts["/ctrl1/plan"] == 298
    assert rows["/arena/robot2"] == counts["/robot2/state"] == 600
    assert rows["/arena/robot2_path"] == 61          # the path, every simulated second
