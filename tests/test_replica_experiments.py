"""Chapter 7 as experiment files: tube DPC on the E-PUCK replica (the
``dpc_replica`` setup kind), from opposite and adjacent starts at the arena's
limits."""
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
def test_chapter_7_regulates_from_the_arena_limits_inside_its_tube(tmp_path, name):
    """7.3: the robust controllers always found a feasible solution, kept the
    velocity and force limits, and brought the robots to their equilibria,
    here from the arena's limits; and tube DPC's true state stayed in its
    tube at every one of the 60 s / 0.2 s = 300 control steps of each agent."""
    for seed in range(3):
        out, m = run(tmp_path, name, seed)
        for agent in m["agents"].values():
            assert agent["qp_infeasible"] == 0 and agent["fallbacks"] == 0
            assert agent["no_state"] == 0 and agent["steps"] == 300
            assert agent["tube"]["checked"] == 300 and agent["tube"]["exits"] == 0
            assert agent["tube"]["used"] < 1.0
        assert m["max_violation"] == {"position_mm": 0.0, "velocity_mm_s": 0.0,
                                      "force_mN": 0.0}
        # about 850 mm at the tightened 32 mm/s, then into the 25 mm band
        assert m["settling_time_s"] < 40.0
        # the last 20 s within 30 mm of the equilibria, from 849 mm away
        for robot in ("/robot1/state", "/robot2/state"):
            x = np.array([p["x"] for t, p in ((t, p) for tp, t, p in read_log(out / "run.mcap")
                                                if tp == robot) if t >= 40e9])
            assert np.hypot(x[:, 0], x[:, 2]).max() < 30.0


def test_chapter_7_starts_at_the_arena_limits_and_the_design_reaches_no_further():
    """7.1 and 7.2 start "at the limits of the arena" (+-1000 mm about its
    centre): a robot within 50 mm of a wall, the other inside; and the tube
    design's references reach the files' starts (600 mm per axis) but not
    650 mm, outside Xhat (+-605 mm)."""
    from dpc.casestudy.carts import SpringGraph
    from dpc.casestudy.params import CaseStudy
    from dpc.mpc.design import DesignError
    from dpc.plugin.params import ReplicaParams
    from dpc.plugin.replica_loop import replica_controller
    from dpc.plugin.setups import ReplicaSetup
    from netsim.experiments.validation import validate

    eq = SpringGraph.chain(CaseStudy()).chain_equilibrium()
    assert np.allclose(eq, [[0, 0], [500 / np.sqrt(2)] * 2])
    for name, geometry in (("7_1_replica_opposite.yaml", [[-1, -1], [1, 1]]),
                           ("7_2_replica_adjacent.yaml", [[1, -1], [1, -1]])):
        _, setup, params = validate(THESIS / name)
        dev = np.asarray(params.p0_deviation, float)
        assert np.array_equal(dev, 600 * np.asarray(geometry, float))
        p = eq + dev
        assert np.abs(p).max() <= 1000.0 and 1000.0 - np.abs(p).max() < 50.0
        assert isinstance(setup, ReplicaSetup)
        design = setup.design(params)
        cls = replica_controller(params.controller)

        def x0(d):
            x = np.zeros(8)
            x[0::4], x[2::4] = d[:, 0], d[:, 1]
            return x

        cls.references(design, x0(dev))
        with pytest.raises(DesignError):
            cls.references(design, x0(dev * 650 / 600))
    assert ReplicaParams().known_start


def test_without_the_known_start_the_tube_metric_sees_the_spring_pull(tmp_path):
    """A tube DPC agent that waits for its first measurement (0.2-0.4 s) meets
    robots the stretched spring (170 mN) has already sped up: the metrics must
    see it, tube exits and velocities above 80 mm/s (seed 0)."""
    out = tmp_path / "late"
    assert main(["run", str(THESIS / "7_1_replica_opposite.yaml"), "--out", str(out),
                 "--quiet", "--set", "outputs.figures=false",
                 "--set", "setup.known_start=false"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    agents = list(m["agents"].values())
    assert sum(a["no_state"] for a in agents) >= 2        # steps before a measurement
    assert sum(a["tube"]["exits"] for a in agents) >= 10
    assert m["max_violation"]["velocity_mm_s"] > 10.0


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
    assert rows["/arena/tube1"] == rows["/arena/plan1"] == counts["/ctrl1/plan"] == 300
    assert rows["/arena/robot2"] == counts["/robot2/state"] == 600
    assert rows["/arena/robot2_path"] == 61          # the path, every simulated second
