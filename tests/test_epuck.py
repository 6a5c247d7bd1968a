"""The E-PUCK replica (2.3, 3.3.2, Appendix A), its noise (3.1.2, 3.2), the
open-loop identification of w (3.5) and the UWB sensor (3.1)."""
import math

import numpy as np
import pytest

import netsim as ns
from dpc.casestudy import carts, openloop, uwb
from dpc.casestudy.epuck import SL, SR, STATE_PER_ROBOT, EpuckReplica
from dpc.casestudy.params import EpuckParams, NoiseParams

IDEAL = EpuckParams(quantize=False)


def replica(sim, mode="velocity", epuck=IDEAL, theta0=(0.3, -1.2), heading="firmware",
            u0=None):
    g = carts.SpringGraph.chain()
    return EpuckReplica(sim, g, p0=[[0, 0], [353.6, 353.6]], theta0=theta0, epuck=epuck,
                        mode=mode, heading=heading, u0=u0)


def test_without_saturation_p_moves_with_the_commanded_velocity():
    """(2.2)-(2.3): at every firmware tick the velocity of P equals the command
    (to 1e-6); along straight lines P's displacement is exact too."""
    sim = ns.Simulation()
    r = replica(sim)
    rng = np.random.default_rng(0)
    found = []

    def check(c):
        found.append(np.max(np.abs(r.p_velocity() - c.reshape(2, 2))))

    for k in range(200):
        cmd = rng.uniform(-15, 15, 4)   # small enough never to saturate the wheels
        sim.call_at(0.2 * k, ns.Phase.COMPLETE, r.set_input, cmd)
        # at the next firmware tick (20 k + 1) * 10 ms, P's velocity is the command
        sim.call_at((20 * k + 1) * 0.01, ns.Phase.MONITOR, check, cmd)
    sim.run(40.0)
    worst = max(found)
    assert len(found) == 200
    assert worst < 1e-6, worst
    assert r.saturated_ticks == 0

    # straight line, heading aligned: displacement exact over 20 s
    sim = ns.Simulation()
    v = 50 / math.sqrt(2)
    r = replica(sim, theta0=(math.pi / 4, math.pi / 4), u0=[v, v, -v, -v])
    p0 = r.p_positions()
    sim.run(20.0)
    moved = r.p_positions() - p0
    assert np.max(np.abs(moved - 20.0 * np.array([[v, v], [-v, -v]]))) < 1e-6


def test_with_saturation_wheel_speeds_never_exceed_the_limit():
    sim = ns.Simulation()
    r = replica(sim, epuck=EpuckParams())   # quantised, saturated firmware
    seen = []
    sim.every(0.01, ns.Phase.MONITOR, lambda k: seen.append(
        np.abs(r.state.reshape(2, STATE_PER_ROBOT)[:, [SL, SR]]).max()), offset_s=0.005)
    r.set_input([300.0, -250.0, -400.0, 100.0])   # far beyond 1000 steps/s
    sim.run(5.0)
    assert r.saturated_ticks > 100
    assert max(seen) <= 1000.0 and r.max_abs_steps_s == 1000.0
    # saturation keeps P well below the command
    assert np.all(np.linalg.norm(r.p_velocity(), axis=1) < 140.0)


def test_virtual_spring_makes_the_replica_behave_like_the_carts():
    """Force mode with the true heading and fine firmware loop: the replica's
    P points follow the nonlinear carts (3.7) closely."""
    fine = EpuckParams(quantize=False, inner_loop_s=0.001)
    sim = ns.Simulation()
    g = carts.SpringGraph.chain()
    eq = g.chain_equilibrium()
    p0 = eq + np.array([[0, 0], [60.0, 60.0]])   # stretched along the spring
    r = EpuckReplica(sim, g, p0=p0, theta0=(0.0, -math.pi / 4), epuck=fine,
                     mode="force", heading="true")
    plant = carts.SpringCarts(ns.Simulation(), g, carts.pack_state(p0 - eq, np.zeros((2, 2))))
    sim.run(5.0)
    plant.sim.run(5.0)
    p_cart, _ = carts.positions_velocities(g, plant.state)
    err = np.max(np.abs(r.p_positions() - p_cart))
    assert err < 1.0, err   # mm, after 5 s; the carts moved tens of mm
    assert np.max(np.abs(p_cart - p0)) > 10.0


def test_noise_covariances_and_boxes():
    noise = NoiseParams()
    rng = np.random.default_rng(1)
    w = noise.process_noise(1).sample_many(rng, 100_000)
    v = noise.measurement_noise().sample_many(rng, 100_000)
    Q, R = np.asarray(noise.Q), np.asarray(noise.R)
    for draws, C, low, high in ((w, Q, noise.w_low, noise.w_high),
                                (v, R, noise.v_low, noise.v_high)):
        S = np.cov(draws.T)
        assert np.all(np.abs(np.diag(S) - np.diag(C)) < 0.05 * np.diag(C))
        # off-diagonal relative to the scale of the diagonal (Q's is tiny)
        assert abs(S[0, 1] - C[0, 1]) < 0.05 * math.sqrt(C[0, 0] * C[1, 1])
        assert np.all(draws >= low) and np.all(draws <= high)
    # sequential draws (what the kernel uses) stay in the box too
    single = noise.measurement_noise()
    assert all(np.all(single.sample(rng) <= noise.v_high) for _ in range(5000))


def test_open_loop_experiment_recovers_Q():
    result = openloop.run_open_loop(steps_per_run=1500)
    Q = np.asarray(NoiseParams().Q)
    Qe = result.Q_estimated
    print(f"\nopen loop (3.5), {len(result.w_estimated)} steps: Q_est = "
          f"[[{Qe[0, 0]:.4f}, {Qe[0, 1]:.4f}], [{Qe[1, 0]:.4f}, {Qe[1, 1]:.4f}]]")
    assert np.all(np.abs(np.diag(Qe) - np.diag(Q)) < 0.05 * np.diag(Q))
    assert abs(Qe[0, 1] - Q[0, 1]) < 0.05 * math.sqrt(Q[0, 0] * Q[1, 1])
    # what (3.5) recovers is the applied w, up to the wheel-speed quantisation
    assert np.max(np.abs(result.w_estimated - result.w_applied)) < 0.05


def test_uwb_tag_delivers_noisy_delayed_positions():
    sim = ns.Simulation(seed=3)
    r = replica(sim, mode="velocity", theta0=(0.0, 0.0))
    robot_node, host = ns.Node(sim, "robot1"), ns.Node(sim, "host")
    host.mailbox("meas", capacity=100_000)
    net = uwb.uwb_network(sim)
    tag = uwb.UwbTag(robot_node, r, r.p_output(0), host, net)
    sim.run(2000.0)
    samples = sim.trace.of_kind("sample")
    assert len(samples) == 20_000
    assert tag.sensor.task.period_s == pytest.approx(0.1)
    v = np.array([s.data["y"] for s in samples]) - r.p_positions()[0]
    assert np.all(np.abs(np.cov(v.T) - np.asarray(NoiseParams().R)) < 0.05 * 845)
    d = np.array(net.delays_s)
    assert abs(d.mean() - 0.2062) < 0.002 and abs(d.std() - 0.0414) < 0.002


def test_uwb_calibration_removes_the_bias():
    noise, bias = NoiseParams(), uwb.BiasField()
    rng = np.random.default_rng(0)
    raw, true = uwb.calibration_survey(noise, bias, rng)
    cal = uwb.PolynomialCalibration.fit(raw, true, degree=3)
    test_raw, test_true = uwb.calibration_survey(noise, bias, np.random.default_rng(1), n_side=5)
    before = (test_raw - test_true).reshape(25, 500, 2).mean(axis=1)
    after = (cal(test_raw) - test_true).reshape(25, 500, 2).mean(axis=1)
    print(f"\nUWB bias per test point: raw up to {np.abs(before).max():.1f} mm, "
          f"calibrated up to {np.abs(after).max():.1f} mm")
    assert np.abs(before).max() > 40.0
    assert np.abs(after).max() < 0.2 * np.abs(before).max()

    # a calibrated tag in a simulation
    sim = ns.Simulation(seed=2)
    r = replica(sim, theta0=(0.0, 0.0))
    node, host = ns.Node(sim, "tag"), ns.Node(sim, "host")
    uwb.UwbTag(node, r, r.p_output(1), host, None, bias=bias, calibration=cal)
    sim.run(100.0)
    y = np.array([s.data["y"] for s in sim.trace.of_kind("sample")])
    err = y.mean(axis=0) - r.p_positions()[1]
    assert np.all(np.abs(err) < 10.0)


def test_lab_wires_robots_tags_and_actuators():
    """The replica laboratory: forces sent to robot<i>/u move the robots;
    tags report both robots at 10 Hz to the host; Bluetooth adds its delay."""
    sim = ns.Simulation(seed=9)
    from dpc.casestudy.lab import build_lab
    lab = build_lab(sim, p0_deviation=[[0, 0], [0, 0]], theta0=(0.0, 0.0), bluetooth=True,
                    process_noise=False)
    host = lab.host
    sim.call_at(1.0, ns.Phase.RELEASE, lab.bluetooth.send, host, "robot1", "u", [20.0, 0.0])
    sim.run(3.0)
    # 10 Hz from each tag (samples at 0.0 ... 2.9 s)
    assert len([s for s in sim.trace.of_kind("sample") if s.source == "robot1/uwb"]) == 30
    act = sim.trace.of_kind("actuate")
    assert len(act) == 1 and 1.0 < act[0].time_s < 1.1
    # robot 1 was pushed along +x and the spring dragged robot 2 along
    v = lab.robots.commanded_velocity()
    assert v[0, 0] > 0 and v[1, 0] > 0
