"""Plant integration: exact sampled-data behaviour, ODE vs LTI, disturbances."""
import numpy as np
import pytest
from scipy.signal import cont2discrete

import netsim as ns

A = np.array([[0.0, 1.0], [-2.0, -0.5]])
B = np.array([[0.0], [1.0]])


def zoh(dt):
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    return Ad, Bd


def test_sampled_loop_matches_delayed_input_recursion():
    """LTI plant + periodic sensor + constant-delay networks + linear controller
    = x[k+1] = Phi x[k] + Gamma1 u[k-1] + Gamma0 u[k] (state augmented with the
    delayed input), to 1e-9 over 200 periods."""
    T, d1, c, d2 = 0.1, 0.03, 0.01, 0.02
    K = np.array([[2.0, 1.0]])
    sim = ns.Simulation(seed=1)
    plant = ns.LTIPlant(sim, "plant", A, B, x0=[1.0, 0.0])
    ns.networked_loop(sim, plant, ns.StaticGain(K), T,
                      sensor_network=ns.ConstantDelayNetwork(sim, "s2c", d1),
                      actuator_network=ns.ConstantDelayNetwork(sim, "c2a", d2),
                      controller_exec_time=c)
    sim.run(200 * T + 1e-6)
    measured = np.array([r.data["y"] for r in sim.trace.of_kind("sample")])
    assert len(measured) == 201

    d = d1 + c + d2
    Phi, _ = zoh(T)
    Ad, Gd = zoh(d)
    Ar, Gr = zoh(T - d)
    # Augmented recursion z = [x; u_{k-1}].
    n = 2
    F = np.zeros((3, 3))
    F[:n, :n] = Phi - Gr @ K
    F[:n, n:] = Ar @ Gd
    F[n:, :n] = -K
    z = np.array([1.0, 0.0, 0.0])
    expected = []
    for _ in range(201):
        expected.append(z[:n].copy())
        z = F @ z
    expected = np.array(expected)
    assert np.max(np.abs(measured - expected)) < 1e-9
    # Not trivially zero: the state really moved.
    assert np.max(np.abs(expected)) > 0.5


def test_ode_plant_matches_lti_plant():
    """solve_ivp integration of the same system agrees with the expm one."""
    results = []
    for cls in ("lti", "ode"):
        sim = ns.Simulation(seed=0)
        if cls == "lti":
            plant = ns.LTIPlant(sim, "p", A, B, x0=[1.0, -1.0])
        else:
            plant = ns.ODEPlant(sim, "p", [1.0, -1.0], 1, f=lambda t, x, u: A @ x + B @ u)
        for k in range(10):
            sim.call_at(0.137 * k, ns.Phase.COMPLETE, plant.set_input, [np.sin(k)])
        sim.run(1.5)
        results.append(plant.state)
    assert np.allclose(results[0], results[1], atol=1e-8)


def test_lti_plant_handles_singular_A():
    """A double integrator (singular A) from rest under u=1: x = t^2/2, v = t."""
    sim = ns.Simulation()
    plant = ns.LTIPlant(sim, "dint", [[0, 1], [0, 0]], [[0], [1]], x0=[0, 0], u0=[1.0])
    sim.run(2.0)
    assert np.allclose(plant.state, [2.0, 2.0], atol=1e-12)


def test_disturbance_lands_before_sample_at_same_instant():
    """Phase order: a process-noise impulse at k*T is seen by the sample at k*T."""
    sim = ns.Simulation(seed=3)
    plant = ns.LTIPlant(sim, "p", np.zeros((2, 2)), np.zeros((2, 1)), x0=[0, 0])
    noise = ns.GaussianNoise(np.eye(2))
    dist = ns.PeriodicDisturbance(plant, noise, period_s=0.2)
    node = ns.Node(sim, "n")
    sink = ns.Node(sim, "sink")
    ns.Sensor(node, plant, sink, period_s=0.2)
    sim.run(1.01)
    samples = [r.data["y"] for r in sim.trace.of_kind("sample")]
    ws = [r.data["w"] for r in sim.trace.of_kind("disturbance")]
    assert len(ws) == 5 and len(samples) == 6
    assert np.allclose(samples[0], 0.0)
    # sample k is the sum of the first k impulses
    assert np.allclose(samples[1:], np.cumsum(ws, axis=0), atol=1e-12)
    assert dist.source == "p/disturbance"


def test_truncated_gaussian_noise_stays_in_box():
    rng = np.random.default_rng(0)
    noise = ns.GaussianNoise([[845.0, 360.0], [360.0, 566.0]], low=[-95, -75], high=[90, 80])
    draws = noise.sample_many(rng, 20000)
    assert draws.shape == (20000, 2)
    assert np.all(draws >= [-95, -75]) and np.all(draws <= [90, 80])
    single = np.array([noise.sample(rng) for _ in range(2000)])
    assert np.all(single >= [-95, -75]) and np.all(single <= [90, 80])


def test_bad_plant_inputs_are_clear_errors():
    sim = ns.Simulation()
    with pytest.raises(ValueError, match="A must be square"):
        ns.LTIPlant(sim, "p", [[0, 1, 2], [0, 0, 1]], [[0], [1]], x0=[0, 0])
    plant = ns.LTIPlant(sim, "q", A, B, x0=[0, 0])
    with pytest.raises(ValueError, match="expected 1 values"):
        plant.set_input([1.0, 2.0])


def test_triggered_sensor_samples_when_released():
    """A sensor without a period samples each time its trigger mailbox gets a post."""
    sim = ns.Simulation()
    plant = ns.LTIPlant(sim, "p", [[0.0]], [[1.0]], x0=[0.0], u0=[2.0])   # x = 2 t
    node, sink = ns.Node(sim, "n"), ns.Node(sim, "sink")
    ns.Sensor(node, plant, sink, triggers=["go"], name="probe")
    for t in (0.5, 1.25, 3.0):
        sim.call_at(t, ns.Phase.RELEASE, node.mailbox("go").post, t)
    sim.run(4.0)
    ys = [(r.time_s, r.data["y"][0]) for r in sim.trace.of_kind("sample")]
    assert ys == [(0.5, 1.0), (1.25, 2.5), (3.0, 6.0)]
