"""The case study's setup kinds for ``netsim`` experiment files (the module
the ``netsim.setups`` entry point names): ``dpc_carts`` (chapter 6) and
``dpc_replica`` (chapter 7). The ``setup`` section of a file names one of
them and is validated by its model (:mod:`dpc.plugin.params`)."""
from __future__ import annotations

from typing import Any, Mapping

from pydantic import BaseModel

from netsim import Network, Simulation, controller_registry
from netsim.core.exectime import exec_time_from_spec
from netsim.experiments import DesignReport, Setup, setup_registry

from ..casestudy.carts import CART_LAYOUT
from ..casestudy.lab import BLUETOOTH_NETWORK
from ..casestudy.model import carts_model
from ..casestudy.params import CaseStudy
from ..casestudy.uwb import UWB_NETWORK
from ..mpc.design import Design
from ..mpc.paths import Waypoints
from ..mpc.report import kept_report
from .carts_loop import PEER_NETWORK, SAMPLE_PERIOD_S, carts_loop
from .params import CartsParams, ReplicaParams
from .replica_loop import replica_dpc
from .runs import CartsRun, ReplicaRun
from .unread import Unread, carts_unread, replica_unread

#: The random stream a run's ``setup.random_start`` draws from.
RANDOM_START_STREAM = "setup.random_start"


@setup_registry.register("dpc_carts")
class CartsSetup(Setup):
    """DPC on the carts, linear or nonlinear (thesis chapter 6), or the centralised baseline."""

    Params: type[BaseModel] = CartsParams

    def design(self, params: CartsParams | ReplicaParams) -> Design:
        """The (cached) design the file's controller runs, of its case study and
        design settings (``setup.tube`` for tube DPC)."""
        case = _case(params)
        settings = params.design.settings()
        cls = controller_registry.resolve(params.controller)
        return cls.make_design(carts_model(case), settings,
                               params.tube.settings(case, settings, SAMPLE_PERIOD_S))

    def design_report(self, params: CartsParams | ReplicaParams  # type: ignore[override]
                      ) -> DesignReport:
        """The report of :meth:`design`, feasible when no set is empty."""
        d = self.design(params)
        return DesignReport(kept_report(d), d.feasible)

    def unread(self, params: CartsParams, given: Mapping[str, Any],  # type: ignore[override]
               networks: Mapping[str, Network]) -> Unread:
        """What the run would not read or use (:func:`.unread.carts_unread`)."""
        return carts_unread(params, given, networks)

    def own_networks(self, params: CartsParams) -> set[str]:  # type: ignore[override]
        """The ideal network between the agents, unless the file names one."""
        return {PEER_NETWORK} if params.peer_network is None else set()

    def build(self, sim: Simulation, params: CartsParams,  # type: ignore[override]
              networks: dict[str, Network]) -> CartsRun:
        p = params
        case = p.case_study()
        net = networks.get(p.sensor_network) if p.sensor_network else None
        peers = networks.get(p.peer_network) if p.peer_network else None
        d = self.design(p)
        goals = None if p.goals is None else Waypoints.of(
            p.goals.times_s, p.goals.positions, p.goals.max_rate_mm_s, layout=CART_LAYOUT)
        x0 = p.x0(sim.rng(RANDOM_START_STREAM) if p.random_start else None)
        loop = carts_loop(sim, d, x0, controller=p.controller, goals=goals,
                          control_offset_s=p.control_offset_s, horizon=p.horizon,
                          plant=p.plant, sensor_network=net, tag_nodes=p.tag_nodes,
                          measurement_bits=p.measurement_bits,
                          measurement_noise=p.measurement_noise, process_noise=p.process_noise,
                          noise=case.noise, case=case, known_start=p.known_start,
                          exec_time=exec_time_from_spec(p.controller_exec_time),
                          peer_network=peers)
        return CartsRun(sim, loop, d, case, p.settling_band_mm, goals)


def _case(params: CartsParams | ReplicaParams) -> CaseStudy:
    """The case study of a carts file (on its graph) or a replica file (two robots)."""
    return params.case_study() if isinstance(params, CartsParams) else params.case.case_study()


@setup_registry.register("dpc_replica")
class ReplicaSetup(CartsSetup):
    """Robust networked DPC (or chapter 4's DPC) on the E-PUCK replica (thesis 7.1, 7.2)."""

    Params: type[BaseModel] = ReplicaParams

    def unread(self, params: ReplicaParams, given: Mapping[str, Any],  # type: ignore[override]
               networks: Mapping[str, Network]) -> Unread:
        """What the run would not read or use (:func:`.unread.replica_unread`)."""
        return replica_unread(params, given, networks)

    def own_networks(self, params: ReplicaParams) -> set[str]:  # type: ignore[override]
        return {PEER_NETWORK} | ({BLUETOOTH_NETWORK} if params.bluetooth else set()) \
            | (set() if params.uwb_network else {UWB_NETWORK})

    def build(self, sim: Simulation, params: ReplicaParams,  # type: ignore[override]
              networks: dict[str, Network]) -> ReplicaRun:
        p = params
        case = p.case.case_study()
        d = self.design(p)
        d.require_feasible()
        loop = replica_dpc(sim, d, p.p0_deviation, p.theta0, controller=p.controller,
                           bluetooth=p.bluetooth, process_noise=p.process_noise,
                           control_offset_s=p.control_offset_s, rule=p.predictor,
                           known_start=p.known_start,
                           exec_time=exec_time_from_spec(p.controller_exec_time),
                           uwb=networks.get(p.uwb_network) if p.uwb_network else None,
                           case=case)
        return ReplicaRun(sim, loop, d, case, p.settling_band_mm,
                          record_period_s=p.record_period_s)
