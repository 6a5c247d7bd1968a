"""Nominal DPC (chapter 4) on the linear carts: closed loop, QPs checked
against DAQP, the stacked formulation of 4.8, the centralised baseline."""

import dataclasses

import daqp
import numpy as np
import pytest

import netsim as ns
from dpc.casestudy.designs import THESIS_SETTINGS
from dpc.casestudy.model import carts_model
from dpc.casestudy.params import THESIS_X0_DEVIATION
from dpc.mpc import centralized, design, qp, references, stacked
from dpc.mpc.report import kept_report, report
from dpc.plugin import carts_loop

STEPS = 300


@pytest.fixture(scope="module")
def nominal():
    d = design.design(carts_model(), THESIS_SETTINGS)
    assert d.feasible, report(d)
    return d


@pytest.fixture(scope="module")
def closed_loop(nominal):
    """300 steps of nominal DPC from the thesis's initial state; every QP's data kept."""
    calls = []
    original = qp.AgentQP.solve

    def recording(self, x, x_ref, u_ref, coupling, goal=None, u_goal=None):
        sol = original(self, x, x_ref, u_ref, coupling, goal, u_goal)
        calls.append((self, np.array(x), np.array(x_ref), np.array(u_ref), np.array(coupling), sol))
        return sol

    qp.AgentQP.solve = recording
    try:
        sim = ns.Simulation(seed=0)
        loop = carts_loop.carts_dpc(sim, nominal, THESIS_X0_DEVIATION)
        states, inputs = [], []
        sim.every(
            0.2,
            ns.Phase.MONITOR,
            lambda k: (states.append(loop.plant.state), inputs.append(loop.plant.u.copy())),
        )
        sim.run(STEPS * 0.2 + 1e-6)
    finally:
        qp.AgentQP.solve = original
    online = {id(a.qp) for a in loop.agents}  # leave out Algorithm 4.1's solves
    calls = [c for c in calls if id(c[0]) in online]
    return loop, np.array(states), np.array(inputs), calls


def test_nominal_dpc_recursive_feasibility_constraints_convergence(closed_loop):
    loop, states, inputs, calls = closed_loop
    for agent in loop.agents:
        assert agent.stats.steps == STEPS + 1
        assert agent.stats.qp_failures == 0 and agent.stats.fallbacks == 0
        assert agent.neighbours.missing == 0
    pos, vel = states[:, [0, 2, 4, 6]], states[:, [1, 3, 5, 7]]
    assert np.abs(pos).max() <= 1000 and np.abs(vel).max() <= 80 + 1e-9
    assert np.abs(inputs).max() <= 160 + 1e-9
    print(
        f"\nnominal DPC, {STEPS} steps, N = {loop.init.horizon}: "
        f"max |v| = {np.abs(vel).max():.2f} mm/s, max |F| = {np.abs(inputs).max():.2f} mN, "
        f"|x(60 s)| = {np.linalg.norm(states[-1]):.2e}"
    )
    assert np.linalg.norm(states[-1]) < 1e-3
    assert np.linalg.norm(states[0]) > 300


def test_every_qp_matches_an_independent_daqp_solve(closed_loop):
    _, _, _, calls = closed_loop
    assert len(calls) == 2 * (STEPS + 1)
    worst = 0.0
    for Q, x, xr, ur, c, sol in calls:
        H, f, A, upper, lower = Q.dense_problem(x, xr, ur, c)
        sense = np.zeros(len(upper), dtype=np.int32)
        sense[: Q.n_eq] = 5  # equality constraints
        z, fval, exitflag, info = daqp.solve(H, f, A, upper, lower, sense, primal_tol=1e-10)
        assert exitflag == 1
        cost_daqp = Q.cost_of(np.asarray(z))
        worst = max(worst, abs(cost_daqp - sol.cost) / max(1.0, abs(cost_daqp)))
    print(f"\nClarabel vs DAQP over {len(calls)} QPs: worst relative cost difference {worst:.2e}")
    assert worst < 1e-5


def test_stacked_formulation_of_4_8_equals_the_agents_problems(closed_loop, nominal):
    _, _, _, calls = closed_loop
    N = calls[0][0].N
    for step in (0, 5, 40, 150):
        a1, a2 = calls[2 * step], calls[2 * step + 1]
        x = np.concatenate([a1[1], a2[1]])
        xr = np.hstack([a1[2], a2[2]])
        ur = np.hstack([a1[3], a2[3]])
        x0, u, cost = stacked.stacked_dpc_solve(nominal, N, x, xr, ur)
        assert np.allclose(x0, np.concatenate([a1[5].x_hat0, a2[5].x_hat0]), atol=1e-5)
        assert np.allclose(u, np.hstack([a1[5].u_plan, a2[5].u_plan]), atol=1e-5)
        assert cost == pytest.approx(a1[5].cost + a2[5].cost, rel=1e-6, abs=1e-6)


def test_centralized_mpc_baseline_regulates_within_the_same_bounds(nominal, closed_loop):
    loop = closed_loop[0]
    sim = ns.Simulation(seed=0)
    plant = ns.DiscreteLTIPlant(sim, "carts", nominal.A, nominal.B, THESIS_X0_DEVIATION, 0.2)
    node = ns.Node(sim, "central")
    ns.Actuator(node, plant, port="u")
    mpc = centralized.CentralizedMPC(nominal, loop.init.horizon)
    ns.ControlTask(node, mpc, node, dst_port="u")
    ns.Sensor(node, plant, node, port="meas", period_s=0.2)
    states = []
    sim.every(0.2, ns.Phase.MONITOR, lambda k: states.append(plant.state))
    sim.run(STEPS * 0.2 + 1e-6)
    states = np.array(states)
    assert mpc.failures == 0
    assert np.abs(states[:, [1, 3, 5, 7]]).max() <= 80 + 1e-6
    assert np.linalg.norm(states[-1]) < 1e-3

    # the centralised controller is at least as fast as DPC (it has no tubes)
    def settle(s):
        norms = np.linalg.norm(s, axis=1)
        return int(np.argmax(norms < 0.02 * norms[0]))

    dpc_states = closed_loop[1]
    print(f"\nsteps to 2 % of |x0|: centralised MPC {settle(states)}, DPC {settle(dpc_states)}")
    assert settle(states) <= settle(dpc_states)


def test_infeasible_design_is_reported_and_refused():
    d = design.design(carts_model(), dataclasses.replace(THESIS_SETTINGS, robust=True))
    assert not d.feasible                                     # (the thesis's bounds)
    text = report(d)
    assert "INFEASIBLE" in text and "Xhat is empty" in text
    # kept on the design for every later run: the same text, made once
    assert kept_report(d) == text and kept_report(d) is kept_report(d)
    with pytest.raises(design.DesignError, match="Xhat is empty"):
        references.algorithm_4_1(d, THESIS_X0_DEVIATION)

