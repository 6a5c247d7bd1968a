"""Closed loops on the linear carts (chapter 6's TrueTime set-up): one node
per agent with its sensors, its DPC controller task and its actuator, the
agents exchanging reference updates over a network; or the centralised
baseline on one node.

Names are resolved by registries only: the controller through ``netsim``'s
``controller_registry`` (a DPC agent class makes a team, the centralised MPC
one controller of the whole system), the plant through
:data:`~dpc.casestudy.plants.carts_plant_registry`. Which sensors an
agent gets follows from its state source's inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import netsim as ns

from ..casestudy.plants import carts_plant_registry
from ..casestudy.params import UWB_RATE_HZ, CaseStudy, NoiseParams
from ..mpc.agent import DPCAgent
from ..mpc.centralized import CentralizedMPC
from ..mpc.design import Design
from ..mpc.model import AgentLayout, DistributedModel
from ..mpc.paths import Waypoints
from ..mpc.references import InitialReferences, initial_references
from ..mpc.state import ObserverState, Signal, StateInput

#: Period of the position and telemetry samples of chapter 5's agents: the
#: UWB rate (3.1.1).
SAMPLE_PERIOD_S = 1.0 / UWB_RATE_HZ
#: The network between agents (ideal), built by every loop here.
PEER_NETWORK = "peers"


@dataclass
class CartsLoop:
    """What :func:`carts_dpc` or :func:`carts_centralized` built."""

    sim: ns.Simulation
    design: Design
    init: InitialReferences
    plant: ns.Plant
    agents: list[DPCAgent] | list[CentralizedMPC]
    nodes: list[ns.Node]
    sensor_network: ns.Network | None
    peer_network: ns.Network


def carts_controller(controller: str | type[ns.Controller]) -> type[ns.Controller]:
    """The controller class a carts loop runs, by registry name or class: a
    :class:`DPCAgent` (a team) or a :class:`CentralizedMPC`."""
    cls = ns.controller_registry.resolve(controller)
    if not issubclass(cls, (DPCAgent, CentralizedMPC)):
        raise ns.ConfigurationError(f"controller {cls.__qualname__} is neither a DPC agent "
                                    "nor a centralised MPC")
    return cls


def carts_loop(sim: ns.Simulation, design: Design, x0: Any, *,
               controller: str | type[ns.Controller] = "dpc", goals: Waypoints | None = None,
               control_offset_s: float = 0.03, horizon: int | None = None,
               known_start: bool = False, tag_nodes: bool = False,
               peer_network: ns.Network | None = None, **common: Any) -> CartsLoop:
    """The loop ``controller`` needs: :func:`carts_dpc` for a DPC agent class
    (with ``goals``, ``control_offset_s``, ``known_start``, ``tag_nodes`` and
    ``peer_network``), :func:`carts_centralized` for the centralised MPC (with
    ``horizon``); ``common`` goes to either.

    Raises :class:`~netsim.errors.SetupError` for goals, tag nodes or a peer
    network with the centralised baseline, which regulates to the equilibrium
    from one node.
    """
    cls = carts_controller(controller)
    if issubclass(cls, DPCAgent):   # a team: one node per agent, references exchanged
        return carts_dpc(sim, design, x0, controller=cls, goals=goals,
                         control_offset_s=control_offset_s, known_start=known_start,
                         tag_nodes=tag_nodes, peer_network=peer_network, **common)
    for field, why in centralized_refusals(goals is not None, tag_nodes,
                                           peer_network is not None):
        raise ns.SetupError(f"setup.{field}: {why}")
    return carts_centralized(sim, design, x0, controller=cls, horizon=horizon, **common)


def centralized_refusals(goals: bool, tag_nodes: bool, peer_network: bool
                         ) -> list[tuple[str, str]]:
    """What the centralised baseline cannot run, as (setup field, why): it
    regulates to the equilibrium from one node that measures the whole
    state, so it takes no goals, no tag nodes and no network between agents."""
    return [(field, why) for field, given, why in (
        ("goals", goals, "the centralised baseline regulates to the equilibrium; path "
                         "tracking needs dpc, robust_dpc or tube_dpc"),
        ("tag_nodes", tag_nodes, "the centralised baseline measures the whole state on its "
                                 "one node; tag nodes need dpc, robust_dpc or tube_dpc"),
        ("peer_network", peer_network, "the centralised baseline is one node and exchanges "
                                       "no references")) if given]


def carts_plant(sim: ns.Simulation, design: Design, x0: Any, plant: str = "discrete",
                process_noise: bool = False, noise: NoiseParams | None = None,
                case: CaseStudy | None = None) -> ns.Plant:
    """The carts ``"carts"``: ``plant`` names an entry of
    :data:`~dpc.casestudy.plants.carts_plant_registry` (``"discrete"``,
    the ME-ZOH model (3.12); ``"continuous"``, the linearised ODE (3.9);
    ``"nonlinear"``, the springs of (3.7) of ``case``, default the case
    study's), with w (Q, in its box (3.6), from ``noise``) shifting the
    positions every tau if ``process_noise``."""
    model = design.model
    p = carts_plant_registry.create(plant, sim=sim, model=model, case=case or CaseStudy(),
                                    x0=np.asarray(x0, float))
    if process_noise:
        noise = noise or NoiseParams()
        P = model.layout.position_select()
        G = np.zeros((sum(model.state_sizes), P.shape[1] * model.n_agents))
        for i in range(model.n_agents):
            G[model.state_slice(i), P.shape[1] * i:P.shape[1] * (i + 1)] = P
        ns.PeriodicDisturbance(p, noise.process_noise(model.n_agents), model.tau_s, G=G)
    return p


def carts_dpc(
    sim: ns.Simulation,
    design: Design,
    x0: Any,
    *,
    controller: str | type[ns.Controller] = "dpc",
    plant: str = "discrete",
    sensor_network: ns.Network | None = None,
    peer_network: ns.Network | None = None,
    measurement_noise: bool = False,
    process_noise: bool = False,
    noise: NoiseParams | None = None,
    control_offset_s: float = 0.03,
    init: InitialReferences | None = None,
    goals: Waypoints | None = None,
    exec_time: ns.ExecutionTime | float = 0.0,
    case: CaseStudy | None = None,
    known_start: bool = False,
    tag_nodes: bool = False,
    measurement_bits: int = 64,
) -> CartsLoop:
    """DPC on the linear carts, as in 6.1-6.5.

    ``controller`` is a DPC agent class or its registry name. ``plant``
    names the carts' model (:func:`carts_plant`, of ``case``). Each agent's sensors
    sample over ``sensor_network`` (None: no delay); with
    ``measurement_noise`` the positions carry v (R, in its box (3.3)); with
    ``process_noise`` w (Q, in its box (3.6)) shifts the positions every tau;
    ``noise`` gives both (default the case study's).

    Chapter 4's DPC (``"dpc"``) measures the whole state every tau and runs
    when a measurement arrives, as in the thesis's TrueTime model, taking it
    as the current state. Robust networked DPC (``"robust_dpc"``) runs every
    tau at ``k tau + control_offset_s`` with the predictor (5.2): the newest
    (delayed, noisy) position, sampled at the UWB rate, plus the integral of
    the known velocities, which a telemetry task reports without delay (5.1).
    With ``known_start``, tube DPC's observers begin from x(0) and the agents
    act from their first control instant. With ``tag_nodes``, cart i's
    measurements are sent by a node of their own, ``tag<i>`` (the UWB tag
    on the cart), to agent i's node, instead of by that node to itself: a
    radio network needs a sender apart from its receiver. Measurements
    travel in frames of ``measurement_bits``.
    """
    cls = ns.controller_registry.resolve(controller)
    if not issubclass(cls, DPCAgent):
        raise ns.ConfigurationError(f"carts_dpc runs DPC agents, not {cls.__qualname__}")
    model = design.model
    layout = model.layout
    noise = noise or NoiseParams()
    x0 = np.asarray(x0, float)
    tau = model.tau_s
    init = init or cls.references(design, x0, goals)
    p = carts_plant(sim, design, x0, plant, process_noise, noise, case)
    peer_network = peer_network or ns.IdealNetwork(sim, PEER_NETWORK)
    agents, nodes = [], []
    for i in range(model.n_agents):
        node = ns.Node(sim, f"agent{i + 1}")
        nodes.append(node)
        ns.Actuator(node, p, port="u", channels=model.input_slice(i))
        peers = {j: f"agent{j + 1}" for j in design.agents[i].A_ij}
        # the carts' states are deviations already: the equilibrium is the origin
        source = cls.state_source_for(layout, np.zeros(len(layout.positions)), full_state=True,
                                      velocity_period_s=SAMPLE_PERIOD_S, design=design,
                                      start=init.x_ref[i][0] if known_start else None)
        if isinstance(source, ObserverState) and sensor_network is not None:
            source.check_delay(sensor_network.least_delay_s, sensor_network.name)
        agent = cls(design, init, i, peers=peers, state_source=source,
                    periodic_offset_s=control_offset_s, goals=goals)
        ns.ControlTask(node, agent, node, dst_port="u", period_s=tau if agent.periodic else None,
                       offset_s=agent.periodic_offset_s or 0.0, peer_network=peer_network,
                       exec_time=exec_time)
        v = noise.measurement_noise() if measurement_noise else None
        tag = ns.Node(sim, f"tag{i + 1}") if tag_nodes else node
        for port, spec in source.inputs().items():
            sensor = _sensor(spec, model, i, tau, sensor_network, v)
            # what travels over the sensor network leaves from the tag; telemetry,
            # posted without a network, stays on the agent's node
            ns.Sensor(tag if "network" in sensor else node, p, node, port=port,
                      size_bits=measurement_bits, **sensor)
        agents.append(agent)
    return CartsLoop(sim, design, init, p, agents, nodes, sensor_network, peer_network)


def _sensor(spec: StateInput, model: DistributedModel, i: int, tau_s: float,
            network: ns.Network | None, v: ns.NoiseModel | None) -> dict[str, Any]:
    """The :class:`netsim.Sensor` arguments that measure ``spec``'s signal of
    cart ``i``: the whole state every tau (v on its positions), the positions
    at the UWB rate with v, or the velocities at that rate without delay."""
    s = model.state_slice(i)
    layout = model.layout
    if spec.signal is Signal.STATE:
        return dict(name="sensor", network=network, period_s=tau_s,
                    output=list(range(s.start, s.stop)), noise=_position_noise(v, layout))
    if spec.signal is Signal.POSITION:
        return dict(name="sensor", network=network, period_s=SAMPLE_PERIOD_S,
                    output=[s.start + k for k in layout.positions], noise=v)
    return dict(name="telemetry", period_s=SAMPLE_PERIOD_S,
                output=[s.start + k for k in layout.velocities])


def carts_centralized(sim: ns.Simulation, design: Design, x0: Any, *,
                      controller: str | type[ns.Controller] = "centralized_mpc",
                      plant: str = "discrete", sensor_network: ns.Network | None = None,
                      measurement_noise: bool = False, process_noise: bool = False,
                      noise: NoiseParams | None = None, horizon: int | None = None,
                      exec_time: ns.ExecutionTime | float = 0.0,
                      case: CaseStudy | None = None, measurement_bits: int = 64) -> CartsLoop:
    """The centralised MPC baseline on the carts: one node measures the whole
    state every tau (over ``sensor_network``, with v on the positions if
    ``measurement_noise``, in frames of ``measurement_bits``) and drives every
    cart. The horizon defaults to
    Algorithm 4.1's for the same start, so the two controllers plan as far."""
    cls = ns.controller_registry.resolve(controller)
    if not issubclass(cls, CentralizedMPC):
        raise ns.ConfigurationError(f"carts_centralized runs a centralised MPC, "
                                    f"not {cls.__qualname__}")
    model = design.model
    noise = noise or NoiseParams()
    x0 = np.asarray(x0, float)
    init = initial_references(design, x0)
    p = carts_plant(sim, design, x0, plant, process_noise, noise, case)
    node = ns.Node(sim, "central")
    ns.Actuator(node, p, port="u")
    mpc = cls(design, horizon or init.horizon)
    ns.ControlTask(node, mpc, node, dst_port="u", exec_time=exec_time)
    v = noise.measurement_noise() if measurement_noise else None
    ns.Sensor(node, p, node, network=sensor_network, port=mpc.measurement_port,
              period_s=model.tau_s, noise=_position_noise(v, model.layout, model.n_agents),
              name="sensor", size_bits=measurement_bits)
    return CartsLoop(sim, design, init, p, [mpc], [node], sensor_network,
                     ns.IdealNetwork(sim, PEER_NETWORK))


class _PositionNoise(ns.NoiseModel):
    """v on the positions of full-state measurements of ``copies`` agents,
    drawn independently per agent."""

    def __init__(self, v: ns.NoiseModel, layout: AgentLayout, copies: int) -> None:
        self.v, self.layout, self.copies = v, layout, copies
        self.dim = layout.n_states * copies

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        n = self.layout.n_states
        out = np.zeros(self.dim)
        for i in range(self.copies):
            out[[n * i + k for k in self.layout.positions]] = self.v.sample(rng)
        return out


def _position_noise(v: ns.NoiseModel | None, layout: AgentLayout,
                    copies: int = 1) -> ns.NoiseModel | None:
    return None if v is None else _PositionNoise(v, layout, copies)
