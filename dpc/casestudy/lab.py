"""The laboratory of chapters 3 and 7 on the kernel: the E-PUCK replica, its
process disturbance, one UWB tag per robot reporting to the host over the
measured delay, and an actuator per robot, reached over Bluetooth if wanted.

Controllers run on the host, read ``host.mailbox("meas<i>")``, or on their
own receiver nodes, whose mailboxes :data:`POSITION_PORT` and
:data:`VELOCITY_PORT` get the tags' positions and the telemetry's
velocities; they send forces to ``robot<i>``'s mailbox ``"u"``. A receiver's
ports must exist with their kind before the run starts (a control task
creates its controller's ports when it is built): a post to a missing
mailbox would create a register.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from netsim import (Actuator, GaussianDelayNetwork, Network, Node, PeriodicDisturbance, Sensor,
                    Simulation)

from .carts import SpringGraph
from .epuck import EpuckReplica
from .params import BLUETOOTH_DELAY_MEAN_S, BLUETOOTH_DELAY_STD_S, UWB_RATE_HZ, CaseStudy
from .uwb import BiasField, PolynomialCalibration, UwbTag, uwb_network

#: A receiver's mailbox for its robot's UWB positions.
#: The network forces travel over to the robots (``bluetooth=True``).
BLUETOOTH_NETWORK = "bluetooth"
POSITION_PORT = "meas"
#: A receiver's mailbox for its robot's velocities (telemetry).
VELOCITY_PORT = "vel"


@dataclass
class Lab:
    """What :func:`build_lab` made."""

    sim: Simulation
    case: CaseStudy
    robots: EpuckReplica
    host: Node
    robot_nodes: list[Node]
    uwb: Network
    bluetooth: Network | None
    tags: list[UwbTag]
    actuators: list[Actuator]
    disturbance: PeriodicDisturbance | None
    equilibrium: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def build_lab(
    sim: Simulation,
    case: CaseStudy | None = None,
    p0_deviation: Sequence[Sequence[float]] | None = None,
    theta0: Sequence[float] | None = None,
    *,
    bluetooth: bool = False,
    process_noise: bool = True,
    bias: BiasField | None = None,
    calibration: PolynomialCalibration | None = None,
    heading: str = "firmware",
    receivers: Sequence[str] | None = None,
    telemetry: bool = False,
    uwb: Network | None = None,
) -> Lab:
    """Build the replica laboratory.

    Parameters
    ----------
    p0_deviation : (N, 2), optional
        Initial P positions as deviations from the chain equilibrium (3.3).
    theta0 : (N,), optional
        Initial headings (chapter 7.1: pi/2 and 0); zeros by default.
    bluetooth : bool
        Send the forces over a Gaussian Bluetooth link (10.33 / 6.11 ms, 3.1.1)
        instead of straight into the robots' mailboxes.
    process_noise : bool
        Apply w every tau (3.2).
    bias, calibration :
        Raw UWB bias and its correction (3.1.2); both off by default (the
        tags then report calibrated-quality data with noise v).
    receivers : sequence of node names, optional
        Robot i's tag reports to ``receivers[i]``'s mailbox ``"meas"`` (one
        controller node per agent); by default to the host's ``"meas<i>"``.
    telemetry : bool
        Each robot also reports its commanded (virtual) velocity of P at the
        UWB rate to the receiver's mailbox ``"vel"``, over Bluetooth when
        ``bluetooth`` is on: the velocities the controllers know (5.1).
    uwb : Network, optional
        The tags' network (an experiment file's); by default the Gaussian
        delay of 3.1.1 (206.2 / 41.4 ms).
    """
    case = case or CaseStudy()
    n = case.n_agents
    graph = SpringGraph.chain(case)
    eq = graph.chain_equilibrium()
    dev = np.zeros((n, 2)) if p0_deviation is None else np.asarray(p0_deviation, float)
    theta0 = [0.0] * n if theta0 is None else list(theta0)
    robots = EpuckReplica(
        sim, graph, p0=eq + dev, theta0=theta0, epuck=case.epuck, mode="force", heading=heading
    )
    disturbance = (
        PeriodicDisturbance(
            robots, case.noise.process_noise(n), case.tau_s, G=robots.disturbance_matrix()
        )
        if process_noise
        else None
    )
    host = Node(sim, "host")
    net = uwb if uwb is not None else uwb_network(sim)
    bt = (
        GaussianDelayNetwork(sim, BLUETOOTH_NETWORK, BLUETOOTH_DELAY_MEAN_S,
                             BLUETOOTH_DELAY_STD_S)
        if bluetooth
        else None
    )
    nodes, tags, acts = [], [], []
    for i in range(n):
        node = Node(sim, f"robot{i + 1}")
        nodes.append(node)
        dst, port = (receivers[i], POSITION_PORT) if receivers else (host, f"meas{i + 1}")
        tags.append(UwbTag(node, robots, robots.p_output(i), dst, net, port=port,
                           noise=case.noise, bias=bias, calibration=calibration))
        if telemetry:
            Sensor(node, robots, dst, network=bt, port=VELOCITY_PORT, name="telemetry",
                   period_s=1.0 / UWB_RATE_HZ, output=robots.velocity_output(i))
        acts.append(Actuator(node, robots, port="u", channels=slice(2 * i, 2 * i + 2)))
    return Lab(sim, case, robots, host, nodes, net, bt, tags, acts, disturbance, eq)
