"""Mailbox kinds, controller ports and inputs, the exception root and registries."""
import numpy as np
import pytest

import netsim as ns
from netsim import errors


def test_a_register_holds_the_newest_and_reading_does_not_consume_it():
    sim = ns.Simulation()
    box = ns.Node(sim, "n").mailbox("x")
    assert isinstance(box, ns.Register) and box.take() == ()
    for v in (1, 2, 3):
        box.post(v)
    assert box.take() == (3,) and box.take() == (3,) and len(box) == 1
    assert box.accepted == 3 and not sim.trace.of_kind("overflow")


def test_a_fifo_queues_in_order_drops_the_oldest_when_full_and_is_emptied_by_take():
    sim = ns.Simulation()
    box = ns.Node(sim, "n").mailbox("x", ns.Fifo, capacity=3)
    for v in range(5):
        box.post(v)
    assert len(box) == 3
    assert box.take() == (2, 3, 4) and box.take() == () and len(box) == 0
    assert len(sim.trace.of_kind("overflow")) == 2


def test_a_mailbox_keeps_its_kind():
    sim = ns.Simulation()
    node = ns.Node(sim, "n")
    node.mailbox("x")
    with pytest.raises(ns.ConfigurationError, match="is a register, not a fifo"):
        node.mailbox("x", ns.Fifo)
    with pytest.raises(ns.ConfigurationError, match="no capacity"):
        node.mailbox("x", capacity=5)
    with pytest.raises(ns.ConfigurationError, match="needs a Fifo"):
        node.mailbox("y", ns.Register, capacity=5)
    assert node.mailbox("z", capacity=5).capacity == 5   # a capacity means a FIFO


class Recorder(ns.Controller):
    """Keeps what every job was handed; sends nothing."""

    def __init__(self):
        self.seen = []

    def ports(self):
        return {"meas": ns.Port(ns.Register, drop_stale=True), "vel": ns.Port(ns.Fifo, 8),
                "refs": ns.Port(ns.Fifo, 8)}

    def compute(self, t_s, inputs):
        self.seen.append((round(t_s, 9), inputs["meas"], inputs["vel"], inputs["refs"],
                          inputs.measurement()))
        return None


def test_the_task_hands_the_controller_every_port_and_the_fifo_items_once():
    sim = ns.Simulation()
    node = ns.Node(sim, "c")
    rec = Recorder()
    ns.ControlTask(node, rec, node, period_s=0.1, offset_s=0.05)
    post = lambda port, v: node.mailbox(port).post(v)   # noqa: E731
    sim.call_at(0.01, ns.Phase.DELIVER, post, "vel", "v1")    # before any measurement
    sim.call_at(0.12, ns.Phase.DELIVER, post, "meas", "m1")
    sim.call_at(0.13, ns.Phase.DELIVER, post, "vel", "v2")
    sim.call_at(0.14, ns.Phase.DELIVER, post, "refs", "r1")
    sim.call_at(0.26, ns.Phase.DELIVER, post, "vel", "v3")
    sim.run(0.36)
    # jobs at 0.05 (nothing measured yet: no compute, v1 stays queued), 0.15, 0.25, 0.35
    assert rec.seen == [
        (0.15, ("m1",), ("v1", "v2"), ("r1",), "m1"),
        (0.25, ("m1",), (), (), "m1"),            # the register holds; FIFOs were emptied
        (0.35, ("m1",), ("v3",), (), "m1"),
    ]


def test_an_event_triggered_job_sees_the_measurement_that_released_it():
    sim = ns.Simulation()
    node = ns.Node(sim, "c")
    rec = Recorder()
    ns.ControlTask(node, rec, node)
    for k, t in enumerate((0.1, 0.1, 0.3)):        # two posts at one instant: two jobs
        sim.call_at(t, ns.Phase.DELIVER, node.mailbox("meas").post, f"m{k}")
    sim.run(1.0)
    assert [s[4] for s in rec.seen] == ["m0", "m1", "m2"]
    # each post releases a job that starts at once on the idle CPU, before the next post
    assert [s[1] for s in rec.seen] == [("m0",), ("m1",), ("m2",)]


def test_the_measurement_port_must_be_one_of_the_ports():
    class NoMeas(ns.Controller):
        def ports(self):
            return {"y": ns.Port()}

        def compute(self, t_s, inputs):
            return None

    sim = ns.Simulation()
    with pytest.raises(ns.ConfigurationError, match="measurement port 'meas'"):
        ns.ControlTask(ns.Node(sim, "c"), NoMeas(), "c")


def test_classic_controllers_read_the_port_they_are_given():
    sim = ns.Simulation()
    plant = ns.LTIPlant(sim, "p", A=[[0.0]], B=[[1.0]], x0=[1.0])
    loop_node = ns.Node(sim, "c")
    ns.Actuator(loop_node, plant)
    ns.ControlTask(loop_node, ns.StaticGain([[2.0]], port="y"), loop_node)
    ns.Sensor(loop_node, plant, loop_node, port="y", period_s=0.01)
    sim.run(1.0)
    # x(k+1) = (1 - 2 * 0.01) x(k) with a sample-and-hold at 10 ms: exact
    assert plant.state[0] == pytest.approx(0.98 ** 100, rel=1e-9)


ROOTED = [errors.ConfigurationError, errors.RegistryError, errors.SchedulingError,
          errors.SimulationError, errors.ValidationError, errors.SetupError, errors.LogError,
          errors.SweepError, errors.ReportError, errors.OutputError, errors.UsageError]


@pytest.mark.parametrize("cls", ROOTED)
def test_every_error_has_the_root_and_a_builtin(cls):
    assert issubclass(cls, errors.NetsimError)
    assert any(issubclass(cls, b) for b in (ValueError, KeyError, RuntimeError, OSError))
    assert cls.exit_status in (errors.EXIT_INVALID, errors.EXIT_USAGE, errors.EXIT_CANNOT_RUN)


def test_errors_of_every_layer_are_netsim_errors():
    sim = ns.Simulation()
    with pytest.raises(ns.SchedulingError):
        sim.call_in(-1.0, ns.Phase.RELEASE, print)
    with pytest.raises(ns.ConfigurationError):
        ns.ConstantDelay(-0.1)
    with pytest.raises(ns.ConfigurationError):
        ns.LTIPlant(sim, "p", A=[[0.0, 1.0]], B=[[1.0]], x0=[0.0])
    with pytest.raises(ns.RegistryError, match="known: .*gaussian"):
        ns.make_network(sim, "x", "gausian")
    from netsim.experiments import ExperimentError
    assert issubclass(ExperimentError, ns.ValidationError)


def test_a_registry_takes_a_class_wherever_it_takes_a_name():
    sim = ns.Simulation()
    net = ns.network_registry.create(ns.ConstantDelayNetwork, sim=sim, name="n", delay_s=0.1)
    assert isinstance(net, ns.ConstantDelayNetwork)
    assert ns.scheduler_registry.resolve("edf") is ns.EarliestDeadlineFirst
    with pytest.raises(ns.RegistryError, match="not a subclass"):
        from netsim.experiments import setup_registry
        setup_registry.resolve(np.ndarray)
