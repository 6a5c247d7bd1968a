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
from .references import InitialReferences, algorithm_4_1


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
    measurement_noise: Any = None,
    init: InitialReferences | None = None,
) -> CartsLoop:
    """Nominal DPC (chapter 4) on the linear carts, as in 6.1-6.3.

    ``plant`` is ``"discrete"`` (the ME-ZOH model (3.12) itself, DPC's own
    assumption) or ``"continuous"`` (the linearised ODE (3.9), integrated
    exactly). Each agent's sensor samples its 4 states every tau and sends
    them over ``sensor_network`` (None: no delay); the controller runs when a
    measurement arrives, as in the thesis's TrueTime model, with the actuator
    on the same node.
    """
    x0 = np.asarray(x0, float)
    tau = design.case.tau_s
    init = init or algorithm_4_1(design, x0)
    if plant == "discrete":
        p = ns.DiscreteLTIPlant(sim, "carts", design.A, design.B, x0, tau)
    elif plant == "continuous":
        p = ns.LTIPlant(sim, "carts", design.A_cont, design.B_cont, x0)
    else:
        raise ValueError(f"plant must be 'discrete' or 'continuous', got {plant!r}")
    peer_network = peer_network or ns.IdealNetwork(sim, "peers")
    agents, nodes = [], []
    M = len(design.agents)
    for i in range(M):
        node = ns.Node(sim, f"agent{i + 1}")
        nodes.append(node)
        ns.Actuator(node, p, port="u", channels=slice(2 * i, 2 * i + 2))
        peers = {j: f"agent{j + 1}" for j in design.agents[i].A_ij}
        agent = DPCAgent(design, init, i, peers=peers)
        ns.ControlTask(node, agent, node, port="meas", dst_port="u", peer_network=peer_network)
        ns.Sensor(
            node,
            p,
            node,
            network=sensor_network,
            port="meas",
            period_s=tau,
            output=list(range(4 * i, 4 * i + 4)),
            noise=measurement_noise,
            name="sensor",
        )
        agents.append(agent)
    return CartsLoop(sim, design, init, p, agents, nodes, sensor_network, peer_network)
