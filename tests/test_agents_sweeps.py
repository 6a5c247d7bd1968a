"""The M-agent cases docs/dpc.md's sweeps ("M agents: sweeps") run at their
limits: every reference update lost, starts outside the box the design
admits (refused at set-up with the reason, in a run and in a sweep's
journal), and the admitted box measured by bisection
(dpc/plugin/admitted_box.py)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dpc.mpc.design import DesignError
from netsim.experiments.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]
CHAIN_5 = ROOT / "experiments/agents/chain_5.yaml"
REST = [[0, 0]] * 5


def _start(cart: int, p: tuple[float, float]) -> list[list[float]]:
    start = [list(q) for q in REST]
    start[cart - 1] = list(p)
    return start


# -- 100 % loss on the links between agents ---------------------------------------------------
def test_every_update_lost_leaves_only_extrapolated_references(tmp_path):
    """chain_5_lossy_links.yaml with loss 1.0 for 4 s (20 steps of tau = 0.2 s):
    the 8 directed links of the chain's 4 springs deliver none of their 160
    updates, no agent receives one, and from step 1 on each step needs one
    new step of each neighbour's reference beyond the initial horizon, so an
    agent extrapolates 19 steps per neighbour, all never arrived (none late);
    the tubes hold."""
    m = run_experiment(ROOT / "experiments/agents/chain_5_lossy_links.yaml", tmp_path / "out",
                       overrides={("duration_s",): 4.0, ("outputs", "figures"): False,
                                  ("networks", "links", "loss", "p"): 1.0},
                       progress=False)
    net = m["packets"]["links"]
    assert (net["sent"], net["delivered"], net["dropped"]) == (160, 0, 160)
    neighbours = {"agent1": 1, "agent2": 2, "agent3": 2, "agent4": 2, "agent5": 1}
    for name, a in m["agents"].items():
        r = a["references"]
        assert r["received"] == 0 and r["late"] == 0, name
        assert r["extrapolated"] == r["never_arrived"] == 19 * neighbours[name], name
        assert r["stale_steps"] == 19, name
        assert all(n["received"] == 0 for n in r["by_neighbour"].values()), name
        assert a["tube"]["checked"] == 20 and a["tube"]["exits"] == 0, name
    assert m["qp"]["infeasible"] == 0


# -- starts outside the admitted box ------------------------------------------------------------
@pytest.mark.parametrize("cart,p,agent,binds", [
    (1, (140, 0), 1, "(4.9) xhat in Xhat at h = 2: vx [mm/s] >= -66.67 by "),
    (1, (0, 140), 1, "(4.9) xhat in Xhat at h = 2: vy [mm/s] >= -66.67 by "),
    (1, (140, -140), 1, "(4.9) xhat in Xhat at h = 2: vy [mm/s] <= 66.67 by "),
    (3, (140, 0), 3, "(4.9) xhat in Xhat at h = 2: vx [mm/s] >= ")])
def test_a_start_outside_the_admitted_box_is_refused_with_its_reason(tmp_path, cart, p, agent,
                                                                     binds):
    """chain_5.yaml's design admits cart 1 displaced alone up to 130.7 mm
    along x or y (docs/dpc.md): at 140 mm set-up refuses, naming Algorithm
    4.1, the agent whose i-DPC problem is infeasible, the horizon and the
    constraint the least relaxation moves, and no run is written. For cart 1
    that is Xhat's velocity bound (80 mm/s less Z's 13.3) at h = 2: its
    reference velocity already sits on it at h = 1 and U around K_aux x~(1)
    pushes the plan past it, as found by dropping rows one group at a time
    for the sweep's notes (docs/dpc.md, "Starts outside")."""
    out = tmp_path / "out"
    with pytest.raises(DesignError) as err:
        run_experiment(CHAIN_5, out, overrides={("duration_s",): 0.4,
                                                 ("setup", "start"): _start(cart, p)},
                       progress=False)
    message = str(err.value)
    assert message.startswith(f"Algorithm 4.1: agent {agent}'s i-DPC problem is "
                              "PrimalInfeasible at N = 2: x(0) is outside the feasible region "
                              "(the least relaxation that makes it feasible moves "), message
    assert binds in message, message
    assert not (out / "metrics.json").exists()


def test_the_command_line_refuses_an_outside_start_with_status_3(tmp_path, capsys):
    """The same refusal from ``netsim run``: exit status 3 (valid input that
    cannot be carried out), the reason on stderr, no traceback; 130 mm (inside
    the measured 130.7 mm) runs."""
    from netsim.cli import main

    bad = main(["run", str(CHAIN_5), "--out", str(tmp_path / "bad"), "--quiet",
                "--set", "duration_s=0.4", "--set", f"setup.start={_start(1, (140, 0))}"])
    err = capsys.readouterr().err
    assert bad == 3
    assert "cannot run: Algorithm 4.1: agent 1's i-DPC problem is PrimalInfeasible" in err
    assert "Traceback" not in err
    ok = main(["run", str(CHAIN_5), "--out", str(tmp_path / "ok"), "--quiet",
               "--set", "duration_s=0.4", "--set", f"setup.start={_start(1, (130, 0))}"])
    assert ok == 0 and (tmp_path / "ok" / "metrics.json").exists()


def test_a_sweep_journals_refused_starts_with_their_reason(tmp_path):
    """agents_chain5_outside.yaml, its first 5 replicates of each variant in
    this process (0.4 s runs): a refused run is a failed run of the journal
    whose error is Algorithm 4.1's (the infeasible agent, the horizon), with
    the command that repeats it; the table counts the failed runs by reason;
    the starts it draws again from the seeds are the runs' own (checked on the
    runs that ran, against the initial positions their metrics recorded)."""
    from dpc.plugin.agents_sweep import column, failed_starts
    from netsim.cli import main

    out = tmp_path / "sweep"
    assert main(["sweep", str(ROOT / "experiments/sweeps/agents_chain5_outside.yaml"),
                 "--out", str(out), "--workers", "0", "--quiet", "--replicates", "5",
                 "--set", "duration_s=0.4"]) == 0
    rows = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    by = {v: [r for r in rows if r["variant"] == v] for v in ("cart1_110_150", "corners_110")}
    assert [len(v) for v in by.values()] == [5, 5]
    failed = [r for r in rows if r["status"] != "ok"]
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["status"] != "ok" for r in by["corners_110"])     # every cart 110 mm out
    assert ok, "every start refused: nothing to check the redrawn starts against"
    for r in failed:
        assert r["error"].startswith("DesignError: Algorithm 4.1: agent "), r["error"]
        assert "'s i-DPC problem is PrimalInfeasible at N = " in r["error"], r["error"]
        assert r["reproduce"].startswith("netsim run ") and f"--seed {r['seed']}" in r["reproduce"]
    as_failed = [dict(r, status="failed") for r in ok]
    failed_starts(out, as_failed)
    for r, f in zip(ok, as_failed):
        recorded = max(abs(a["axes"][ax]["initial_mm"])
                       for a in r["metrics"]["agents"].values() for ax in ("x", "y"))
        assert f["start_abs_mm"] == pytest.approx(recorded, abs=1e-9)
    failed_starts(out, rows)
    c = column(by["corners_110"])
    assert c["runs ok / failed"] == "0 / 5"
    assert sum(int(part.split(" x ")[0]) for part in c["failed runs"].split("; ")) == 5
    assert c["failed runs' largest start abs p0, mm"] == "110-110"


# -- the admitted box, by bisection (dpc/plugin/admitted_box.py) ------------------------------
def test_pattern_directions_on_a_ring():
    """ring of 20 (a regular 20-gon of side l0): ``along`` points to the next
    cart at unit length, ``across`` is perpendicular to it, ``outward`` is
    radial (the centroid to the cart) and 9 degrees off ``across`` (half the
    20-gon's 18-degree turn); ``alternating`` flips every other cart; an
    unknown pattern is refused with the known ones."""
    from dpc.plugin.admitted_box import directions
    from dpc.casestudy.params import CaseStudy, GraphSpec
    from dpc.casestudy.carts import SpringGraph

    g = SpringGraph.of(CaseStudy(masses_kg=(0.2,) * 20, graph=GraphSpec(kind="ring")))
    rest = g.equilibrium()
    along = directions("cart1:along", g)
    assert np.count_nonzero(np.abs(along).sum(axis=1)) == 1
    np.testing.assert_allclose(along[0], (rest[1] - rest[0]) / 500.0, atol=1e-9)
    across, out = directions("cart1:across", g)[0], directions("cart1:outward", g)[0]
    assert along[0] @ across == pytest.approx(0.0, abs=1e-12)
    assert np.degrees(np.arccos(abs(across @ out))) == pytest.approx(9.0, abs=1e-6)
    alt = directions("alternating:xy", g)
    np.testing.assert_array_equal(alt[:3], [[1, 1], [-1, -1], [1, 1]])
    with pytest.raises(ValueError, match="unknown direction 'up'; known: x, y, xy, x-y"):
        directions("cart1:up", g)
    with pytest.raises(ValueError, match="expected cart<1..20>"):
        directions("cart21:x", g)


def test_the_admitted_size_of_one_cart_is_the_measured_one():
    """chain_5.yaml, cart 1 displaced alone along x: docs/dpc.md measured
    130.7 mm with another script (bisection to 0.6 mm); this one, to 2 mm
    between 0 and 140 mm, brackets it, and the refusal names agent 1."""
    from dpc.plugin.admitted_box import measure

    (m,) = measure(CHAIN_5, ["cart1:x"], hi=140.0, tol=2.0)
    assert m.refused_mm is not None and m.refused_mm - m.admitted_mm <= 2.0
    assert m.admitted_mm <= 131.2 and m.refused_mm >= 130.7
    assert m.reason.startswith("Algorithm 4.1: agent 1's i-DPC problem is PrimalInfeasible")
    assert m.horizon >= 15


# -- a sweep's variant may set a network and the field that names it ---------------------------
def test_a_variant_may_add_a_network_and_name_it(tmp_path):
    """A variant of chain_5.yaml (which has no networks) that defines
    ``networks.uwb`` and sets ``setup.sensor_network: uwb`` on two lines is
    valid, as ``netsim run --set`` takes the pair; each line alone is not, and
    the sweep checker validated them one at a time (it refused the pair with
    "no network 'uwb' in networks"). A variant naming a network nobody defines
    is still refused at its line, with the networks defined before it (the
    variant's own)."""
    from netsim.experiments import ExperimentError
    from netsim.sweeps.loading import load_sweep

    head = (f"name: t\nbase: {CHAIN_5}\nseed: 1\nreplicates: 1\nvariants:\n"
            "  delayed:\n    set:\n")
    good = tmp_path / "good.yaml"
    good.write_text(head + "      networks.uwb: {model: constant, delay_s: 0.2}\n"
                    "      setup.sensor_network: uwb\n")
    sweep = load_sweep(good)
    assert dict(sweep.runs[0].overrides)["setup.sensor_network"] == "uwb"
    bad = tmp_path / "bad.yaml"
    bad.write_text(head + "      networks.uwb: {model: constant, delay_s: 0.2}\n"
                   "      setup.sensor_network: radio\n")
    with pytest.raises(ExperimentError) as err:
        load_sweep(bad)
    found = [i for i in err.value.issues
             if "no network 'radio' in networks; defined: uwb" in i.message]
    assert found and found[0].line == 9, err.value.issues
