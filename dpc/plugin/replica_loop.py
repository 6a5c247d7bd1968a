"""Closed loops on the E-PUCK replica laboratory (chapter 7): UWB positions
with noise and the Gaussian delay, velocities by telemetry, forces over
Bluetooth, one controller node per agent."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import netsim as ns

from ..casestudy.lab import POSITION_PORT, VELOCITY_PORT, Lab, build_lab
from ..casestudy.params import UWB_RATE_HZ, CaseStudy
from ..mpc.agent import DPCAgent
from ..mpc.design import Design
from ..mpc.references import InitialReferences
from ..mpc.state import ObserverState, Signal, StateSource
from .carts_loop import PEER_NETWORK

#: What the lab posts to each controller node.
_LAB_SIGNALS = {POSITION_PORT: Signal.POSITION, VELOCITY_PORT: Signal.VELOCITY}


@dataclass
class ReplicaLoop:
    """What :func:`replica_dpc` built."""

    sim: ns.Simulation
    design: Design
    init: InitialReferences
    lab: Lab
    agents: list[DPCAgent]
    nodes: list[ns.Node]


def replica_controller(controller: str | type[ns.Controller]) -> type[DPCAgent]:
    """The DPC agent class a replica loop runs, by registry name or class."""
    cls = ns.controller_registry.resolve(controller)
    if not issubclass(cls, DPCAgent):
        raise ns.ConfigurationError(f"the replica runs DPC agents, not {cls.__qualname__}")
    return cls


def _check_fits_lab(source: StateSource) -> None:
    """The lab gives positions and velocities on fixed ports: a state source
    must read those (a mismatch would leave its ports empty forever)."""
    wanted = {port: spec.signal for port, spec in source.inputs().items()}
    if wanted != _LAB_SIGNALS:
        raise ns.ConfigurationError(f"{type(source).__name__} reads {wanted}; the replica "
                                    f"lab posts {_LAB_SIGNALS}")


def replica_dpc(sim: ns.Simulation, design: Design, p0_deviation: Any, theta0: Any = None, *,
                controller: str | type[ns.Controller] = "robust_dpc", bluetooth: bool = True,
                process_noise: bool = True, control_offset_s: float = 0.03,
                rule: str = "trapezoid", init: InitialReferences | None = None,
                case: CaseStudy | None = None, uwb: ns.Network | None = None,
                exec_time: ns.ExecutionTime | float = 0.0,
                known_start: bool = False) -> ReplicaLoop:
    """DPC on the E-PUCK replica laboratory of ``case`` (default the case
    study's; ``design`` must be of its carts).

    Every agent runs every tau at ``k tau + control_offset_s``. Robust
    networked DPC (``"robust_dpc"``) predicts its state at k tau from the
    newest position and the known velocities (5.2, by ``rule``) and solves
    (5.11)-(5.12); chapter 4's DPC (``"dpc"``) uses the newest measurement as
    if it were the current state (velocities from telemetry), as 6.2-6.3 do.
    With ``known_start``, tube DPC's observers begin from x(0) and the agents
    act from their first control instant (``ObserverState``'s ``start``).
    """
    cls = replica_controller(controller)
    case = case or CaseStudy()
    model = design.model
    tau = model.tau_s
    M = model.n_agents
    names = [f"ctrl{i + 1}" for i in range(M)]
    nodes = [ns.Node(sim, n) for n in names]
    # the controller nodes' ports are made by their control tasks below, before the run
    lab = build_lab(sim, case, p0_deviation, theta0, bluetooth=bluetooth,
                    process_noise=process_noise, receivers=names, telemetry=True, uwb=uwb)
    layout = model.layout
    dev = np.asarray(p0_deviation, float).reshape(M, len(layout.positions))
    x0 = np.concatenate([layout.assemble(d, np.zeros_like(d)) for d in dev])
    init = init or cls.references(design, x0)
    peers_net = ns.IdealNetwork(sim, PEER_NETWORK)
    agents = []
    for i, node in enumerate(nodes):
        source = cls.state_source_for(layout, lab.equilibrium[i], full_state=False,
                                      velocity_period_s=1.0 / UWB_RATE_HZ, rule=rule,
                                      design=design,
                                      start=init.x_ref[i][0] if known_start else None)
        _check_fits_lab(source)
        if isinstance(source, ObserverState):
            source.check_delay(lab.uwb.least_delay_s, lab.uwb.name)
        peers = {j: names[j] for j in design.agents[i].A_ij}
        agent = cls(design, init, i, peers=peers, state_source=source,
                    periodic_offset_s=control_offset_s)
        ns.ControlTask(node, agent, f"robot{i + 1}", network=lab.bluetooth, dst_port="u",
                       period_s=tau if agent.periodic else None,
                       offset_s=agent.periodic_offset_s or 0.0, peer_network=peers_net,
                       exec_time=exec_time)
        agents.append(agent)
    return ReplicaLoop(sim, design, init, lab, agents, nodes)
