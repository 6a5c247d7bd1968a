"""Ready-made closed loops of the case study on the kernel (chapter 6's
TrueTime set-up): one node per agent with its sensor, its DPC controller task
and its actuator; the agents exchange reference updates over a network."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import netsim as ns

from .controllers import DPCAgent
from .design import Design
from .references import InitialReferences, initial_references


@dataclass
class CartsLoop:
    """What :func:`carts_dpc` built."""

    sim: ns.Simulation
    design: Design
    init: InitialReferences
    plant: ns.Plant
    agents: list[DPCAgent]
    nodes: list[ns.Node]
    sensor_network: ns.Network | None
    peer_network: ns.Network


def carts_dpc(
    sim: ns.Simulation,
    design: Design,
    x0: Any,
    *,
    plant: str = "discrete",
    sensor_network: ns.Network | None = None,
    peer_network: ns.Network | None = None,
    measurement_noise: bool = False,
    process_noise: bool = False,
    robust: bool = False,
    control_offset_s: float = 0.03,
    init: InitialReferences | None = None,
    goals: Any = None,
    exec_time: Any = 0.0,
) -> CartsLoop:
    """DPC on the linear carts, as in 6.1-6.5.

    ``plant`` is ``"discrete"`` (the ME-ZOH model (3.12) itself, DPC's own
    assumption) or ``"continuous"`` (the linearised ODE (3.9), integrated
    exactly). Each agent's sensor samples its state every tau and sends it over
    ``sensor_network`` (None: no delay); with ``measurement_noise`` the
    positions carry v (R, in its box (3.3)); with ``process_noise`` w (Q, in
    its box (3.6)) shifts the positions every tau.

    Chapter 4's DPC (``robust=False``) runs when a measurement arrives, as in
    the thesis's TrueTime model, and takes it as the current state. Robust
    networked DPC runs every tau at ``k tau + control_offset_s`` with the
    predictor (5.2): the newest (delayed, noisy) position plus the integral of
    the known velocities, which a telemetry task reports without delay (5.1).
    """
    from .controllers import DelayCompensation

    x0 = np.asarray(x0, float)
    tau = design.case.tau_s
    init = init or initial_references(design, x0)
    p = carts_plant(sim, design, x0, plant, process_noise)
    M = len(design.agents)
    noise = design.case.noise
    peer_network = peer_network or ns.IdealNetwork(sim, "peers")
    agents, nodes = [], []
    for i in range(M):
        node = ns.Node(sim, f"agent{i + 1}")
        nodes.append(node)
        ns.Actuator(node, p, port="u", channels=slice(2 * i, 2 * i + 2))
        peers = {j: f"agent{j + 1}" for j in design.agents[i].A_ij}
        v = noise.measurement_noise() if measurement_noise else None
        if robust:
            node.mailbox("vel", capacity=64)
            node.mailbox("meas", capacity=64)
            agent = DPCAgent(design, init, i, peers=peers, goals=goals,
                             state_source=DelayCompensation(np.zeros(2), tau),
                             periodic_offset_s=control_offset_s)
            ns.ControlTask(node, agent, node, port="meas", dst_port="u", period_s=tau,
                           offset_s=control_offset_s, peer_network=peer_network,
                           exec_time=exec_time)
            ns.Sensor(node, p, node, network=sensor_network, port="meas", period_s=0.1,
                      output=[4 * i, 4 * i + 2], noise=v, name="sensor")
            ns.Sensor(node, p, node, port="vel", period_s=0.1,
                      output=[4 * i + 1, 4 * i + 3], name="telemetry")
        else:
            agent = DPCAgent(design, init, i, peers=peers, goals=goals)
            ns.ControlTask(node, agent, node, port="meas", dst_port="u",
                           peer_network=peer_network, exec_time=exec_time)
            full = _padded_noise(v)
            ns.Sensor(node, p, node, network=sensor_network, port="meas", period_s=tau,
                      output=list(range(4 * i, 4 * i + 4)), noise=full, name="sensor")
        agents.append(agent)
    return CartsLoop(sim, design, init, p, agents, nodes, sensor_network, peer_network)


def carts_plant(sim: ns.Simulation, design: Design, x0: Any, plant: str = "discrete",
                process_noise: bool = False) -> ns.Plant:
    """The carts ``"carts"``: the ME-ZOH model (3.12) (``"discrete"``) or the
    linearised ODE (3.9) (``"continuous"``), with w (Q, in its box (3.6))
    shifting the positions every tau if ``process_noise``."""
    from .design import P_SELECT

    tau = design.case.tau_s
    x0 = np.asarray(x0, float)
    if plant == "discrete":
        p = ns.DiscreteLTIPlant(sim, "carts", design.A, design.B, x0, tau)
    elif plant == "continuous":
        p = ns.LTIPlant(sim, "carts", design.A_cont, design.B_cont, x0)
    else:
        raise ValueError(f"plant must be 'discrete' or 'continuous', got {plant!r}")
    if process_noise:
        M = len(design.agents)
        G = np.zeros((4 * M, 2 * M))
        for i in range(M):
            G[4 * i:4 * i + 4, 2 * i:2 * i + 2] = P_SELECT
        ns.PeriodicDisturbance(p, design.case.noise.process_noise(M), tau, G=G)
    return p


def carts_centralized(sim: ns.Simulation, design: Design, x0: Any, *, plant: str = "discrete",
                      sensor_network: ns.Network | None = None,
                      measurement_noise: bool = False, process_noise: bool = False,
                      horizon: int | None = None, exec_time: Any = 0.0) -> CartsLoop:
    """The centralised MPC baseline on the carts: one node measures the whole
    state every tau (over ``sensor_network``, with v on the positions if
    ``measurement_noise``) and drives every cart. The horizon defaults to
    Algorithm 4.1's for the same start, so the two controllers plan as far."""
    from .centralized import CentralizedMPC

    x0 = np.asarray(x0, float)
    init = initial_references(design, x0)
    p = carts_plant(sim, design, x0, plant, process_noise)
    node = ns.Node(sim, "central")
    ns.Actuator(node, p, port="u")
    mpc = CentralizedMPC(design, horizon or init.horizon)
    ns.ControlTask(node, mpc, node, port="meas", dst_port="u", exec_time=exec_time)
    M = len(design.agents)
    v = design.case.noise.measurement_noise() if measurement_noise else None
    ns.Sensor(node, p, node, network=sensor_network, port="meas", period_s=design.case.tau_s,
              noise=_padded_noise(v, M), name="sensor")
    return CartsLoop(sim, design, init, p, [mpc], [node], sensor_network,
                     ns.IdealNetwork(sim, "peers"))


def _padded_noise(v: Any, copies: int = 1) -> Any:
    """v on the positions of a full-state measurement [x, vx, y, vy]."""
    if v is None:
        return None

    class PositionNoise(ns.NoiseModel):
        dim = 4 * copies

        def sample(self, rng: Any) -> np.ndarray:
            out = np.zeros(4 * copies)
            for i in range(copies):   # independent draws per cart
                d = v.sample(rng)
                out[4 * i], out[4 * i + 2] = d[0], d[1]
            return out

    return PositionNoise()


@dataclass
class ReplicaLoop:
    """What :func:`replica_dpc` built."""

    sim: ns.Simulation
    design: Design
    init: InitialReferences
    lab: Any
    agents: list[DPCAgent]
    nodes: list[ns.Node]


def replica_dpc(sim: ns.Simulation, design: Design, p0_deviation: Any, theta0: Any = None, *,
                robust: bool = True, bluetooth: bool = True, process_noise: bool = True,
                control_offset_s: float = 0.03, rule: str = "trapezoid",
                init: InitialReferences | None = None, case: Any = None,
                uwb: ns.Network | None = None, exec_time: Any = 0.0) -> ReplicaLoop:
    """DPC on the E-PUCK replica laboratory (chapter 7): UWB positions with
    noise and the Gaussian delay, velocities by telemetry, forces over
    Bluetooth, one controller node per agent.

    With ``robust`` each agent runs robust networked DPC: every tau, at
    ``k tau + control_offset_s``, it predicts its state at k tau from the
    newest position and the known velocities (5.2) and solves (5.11)-(5.12).
    Otherwise chapter 4's DPC uses the newest measurement as if it were the
    current state (velocities from telemetry), as 6.2-6.3 do.
    """
    from .controllers import DelayCompensation
    from .lab import build_lab

    case = case or design.case
    tau = case.tau_s
    M = len(design.agents)
    names = [f"ctrl{i + 1}" for i in range(M)]
    nodes = [ns.Node(sim, n) for n in names]
    for node in nodes:
        # the predictor needs every velocity sample and the newest positions
        node.mailbox("vel", capacity=64)
        node.mailbox("meas", capacity=64)
    lab = build_lab(sim, case, p0_deviation, theta0, bluetooth=bluetooth,
                    process_noise=process_noise, receivers=names, telemetry=True, uwb=uwb)
    x0 = np.zeros(4 * M)
    dev = np.asarray(p0_deviation, float).reshape(M, 2)
    x0[0::4], x0[2::4] = dev[:, 0], dev[:, 1]
    init = init or initial_references(design, x0)
    peers_net = ns.IdealNetwork(sim, "peers")
    agents = []
    for i, node in enumerate(nodes):
        origin = lab.equilibrium[i]
        source = (DelayCompensation(origin, tau, rule=rule) if robust
                  else _NewestState(origin))
        peers = {j: names[j] for j in design.agents[i].A_ij}
        agent = DPCAgent(design, init, i, peers=peers, state_source=source,
                         periodic_offset_s=control_offset_s)
        ns.ControlTask(node, agent, f"robot{i + 1}", network=lab.bluetooth, port="meas",
                       dst_port="u", period_s=tau, offset_s=control_offset_s,
                       peer_network=peers_net, exec_time=exec_time)
        agents.append(agent)
    return ReplicaLoop(sim, design, init, lab, agents, nodes)


class _NewestState:
    """Chapter 4's DPC on the replica: the newest position and velocity as if
    they were the state now (no delay compensation)."""

    def __init__(self, origin: Any) -> None:
        self.origin = np.asarray(origin, float)
        self._pos = None
        self._vel = None

    def state(self, agent: DPCAgent, t_s: float, measurement: Any) -> np.ndarray | None:
        from netsim.core.messages import unwrap

        node = agent.task.node
        for port in ("meas", "vel"):
            box = node.mailbox(port)
            while len(box):
                m = unwrap(box.fetch())
                if port == "meas":
                    self._pos = m
                else:
                    self._vel = m
        if self._pos is None or self._vel is None:
            return None
        d = np.asarray(self._pos.value, float)[:2] - self.origin
        v = np.asarray(self._vel.value, float)
        return np.array([d[0], v[0], d[1], v[1]])
