"""The fields of a ``setup`` section that its run would not read, or could not use.

Some fields belong to one controller, or to one choice of another field:
the centralised baseline's ``horizon``, tube DPC's ``tube`` section, the LQR
weights of ``design.kaux: lqr``. Elsewhere such a field was accepted and ran
as if it were not there (the run's metrics equal those without it), so a
file could read as one experiment and run another. :func:`carts_unread` and
:func:`replica_unread` (the setups' :meth:`~netsim.experiments.Setup.unread`)
name each of them, so that validation refuses it at its line with what
reads it. What reads what follows how the loops and designs are built
(:mod:`.carts_loop`, :mod:`.replica_loop`, :mod:`dpc.mpc.design`):

- ``horizon``: only ``centralized_mpc``; a DPC agent plans over Algorithm
  4.1's horizon;
- ``control_offset_s``: the periodic agents (``robust_dpc``, ``tube_dpc``;
  on the replica also ``dpc``, whose newest-measurement source is clocked);
  on the carts ``dpc`` and ``centralized_mpc`` run at each measurement;
- ``known_start``: only ``tube_dpc`` (its observers begin from x(0));
- ``tube.*``: only ``tube_dpc``, whose design in turn reads only
  ``design.x_max``, ``u_max``, ``q0``, ``r0``, ``kappa`` and ``qp_backend``
  (:attr:`~.params.TubeModel.DESIGN_READS`);
- ``design.w_bound`` and ``design.v_bound``: only a robust design
  (``design.robust: true``, chapter 5's tube (5.8));
- ``design.lqr_q`` and ``lqr_r``: only ``kaux: lqr``; ``design.kaux_decay``
  and ``kaux_objective``: only ``kaux: lmi`` (the LMI of 4.3);
- ``case.noise``: ``corner_hold`` only with ``corners``, ``match_moments``
  only without; outside tube DPC (whose design reads the boxes) ``Q``,
  ``w_low`` and ``w_high`` only with ``process_noise``, and on the carts
  ``R``, ``v_low`` and ``v_high`` only with ``measurement_noise``;
- ``case.spring.l0_mm`` (carts): not with ``graph.kind: edges``, whose rest
  lengths are the springs' lengths at ``graph.positions``;
- ``goals.max_rate_mm_s``: only with a second waypoint to ramp to;
- ``measurement_bits`` (carts): only over a ``sensor_network`` that times
  frames by their size (not a delay network);
- ``predictor`` (replica): only the predictor (5.2) and the observer of
  ``robust_dpc`` and ``tube_dpc``.

And what a run could not use: ``goals``, ``tag_nodes`` and ``peer_network``
under the centralised baseline (:func:`.carts_loop.centralized_refusals`), a
radio ``sensor_network`` for measurements a node sends itself (without
``tag_nodes``), and a position network whose least delay is no less than
tube DPC's age bound ``tube.age_s`` (:func:`dpc.mpc.state.too_old_problem`).
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

from netsim import Network

from ..mpc.agent import RobustDPCAgent, TubeDPCAgent
from ..mpc.centralized import CentralizedMPC
from ..mpc.state import too_old_problem
from .carts_loop import carts_controller, centralized_refusals
from .params import CartsParams, ReplicaParams, TubeModel
from .replica_loop import replica_controller

Unread = list[tuple[tuple, str]]
#: The design settings each way of finding K_aux reads (``design.kaux``).
_KAUX_READS = {"lmi": ("kaux_decay", "kaux_objective"), "lqr": ("lqr_q", "lqr_r")}


def _keys(given: Mapping[str, Any], *path: str) -> list[str]:
    """The keys the file wrote at ``path`` (a mapping; none otherwise)."""
    value: Any = given
    for key in path:
        value = value.get(key) if isinstance(value, Mapping) else None
    return list(value) if isinstance(value, Mapping) else []


def _common(params: CartsParams | ReplicaParams, given: Mapping[str, Any],
            resolve: Callable[[str], type], measured: bool
            ) -> tuple[str, type, Unread]:
    """The file's controller, its class (by the setup's ``resolve``), and what
    the rules both setups share find: the tube's fields, the design's and
    the noise's (``measured``: the positions carry v)."""
    controller = params.controller
    cls = resolve(controller)
    out: Unread = []
    tube = issubclass(cls, TubeDPCAgent)
    design = params.design
    if not tube:
        if "known_start" in given:
            out.append((("known_start",), f"controller {controller!r} does not read it: only "
                        "tube_dpc's observers begin from x(0)"))
        out += [(("tube", key), f"controller {controller!r} does not read it: setup.tube "
                 "is tube_dpc's design") for key in _keys(given, "tube")]
        other = next(k for k in _KAUX_READS if k != design.kaux)
        for key in _keys(given, "design"):
            if key in ("w_bound", "v_bound") and not design.robust:
                out.append((("design", key), "a nominal design (design.robust: false) does "
                            "not read the noise bounds: they enter only chapter 5's robust "
                            "tube (5.8)"))
            elif key in _KAUX_READS[other]:
                out.append((("design", key), f"design.kaux: {design.kaux} does not read it: "
                            f"it is kaux: {other}'s"))
    else:
        reads = TubeModel.DESIGN_READS
        out += [(("design", key), "tube_dpc's design does not read it: from design it reads "
                 f"only {', '.join(reads)} (its other choices are setup.tube's)")
                for key in _keys(given, "design") if key not in reads]
    noise = params.case.noise
    # (the noise fields, whether they go unread, and why); tube DPC's design reads
    # the boxes whatever is switched on
    rules = [(("corner_hold",), not noise.corners,
              "the draws are Gaussian (case.noise.corners: false)"),
             (("match_moments",), noise.corners,
              "the draws are at the corners (case.noise.corners: true)"),
             (("Q", "w_low", "w_high"), not tube and not params.process_noise,
              "process_noise is off"),
             (("R", "v_low", "v_high"), not tube and not measured, "measurement_noise is off")]
    given_noise = _keys(given, "case", "noise")
    out += [(("case", "noise", key), f"not read: {reason}")
            for keys, unused, reason in rules if unused
            for key in keys if key in given_noise]
    return controller, cls, out


def _too_old(params: CartsParams | ReplicaParams, given: Mapping[str, Any], cls: type,
             network: Network | None) -> Unread:
    """Tube DPC's age bound against the least delay of its position network."""
    if network is None or not issubclass(cls, TubeDPCAgent):
        return []
    problem = too_old_problem(params.tube.age_s, network.least_delay_s, network.name)
    if problem is None:
        return []
    return [(("tube", "age_s") if "age_s" in _keys(given, "tube") else ("sensor_network",),
             f"tube.age_s: {problem}")]


def carts_unread(params: CartsParams, given: Mapping[str, Any],
                 networks: Mapping[str, Network]) -> Unread:
    """The fields of a ``dpc_carts`` section that its run would not read or use."""
    controller, cls, out = _common(params, given, carts_controller, params.measurement_noise)
    central = issubclass(cls, CentralizedMPC)
    if "horizon" in given and not central:
        out.append((("horizon",), f"controller {controller!r} does not read it: only "
                    "centralized_mpc takes a horizon (a DPC agent plans over Algorithm "
                    "4.1's)"))
    if "control_offset_s" in given and not issubclass(cls, RobustDPCAgent):
        out.append((("control_offset_s",), f"controller {controller!r} does not read it: "
                    "on the carts it runs at each measurement's arrival; robust_dpc and "
                    "tube_dpc run at k tau + control_offset_s"))
    if central:
        out += [((field,), why) for field, why in centralized_refusals(
            params.goals is not None, params.tag_nodes, params.peer_network is not None)]
    net = networks.get(params.sensor_network) if params.sensor_network else None
    if "measurement_bits" in given:
        if params.sensor_network is None:
            out.append((("measurement_bits",), "no frames are sent without a sensor_network: "
                        "name one, or remove this"))
        elif net is not None and not net.times_by_size:
            out.append((("measurement_bits",), f"network {net.name!r} draws its delays "
                        "whatever a frame's size: a medium (can, tdma, zigbee, ...) times "
                        "frames by their bits"))
    if net is not None and not net.carries_to_self and (central or not params.tag_nodes):
        out.append((("sensor_network",), f"network {net.name!r} carries nothing from a node "
                    "to itself, and every measurement would go from "
                    + ("the central node to itself" if central else
                       "agent i's node to itself: give tag_nodes: true (cart i's measurements "
                       "then leave from tag<i>)")))
    if "l0_mm" in _keys(given, "case", "spring") and params.graph.kind == "edges":
        out.append((("case", "spring", "l0_mm"), "not read with graph.kind: edges: each "
                    "spring's rest length is its length at graph.positions"))
    if params.goals is not None and "max_rate_mm_s" in _keys(given, "goals") \
            and len(params.goals.times_s) == 1:
        out.append((("goals", "max_rate_mm_s"), "not read: the one waypoint holds from t = 0, "
                    "with no later one to ramp to"))
    return out + _too_old(params, given, cls, net)


def replica_unread(params: ReplicaParams, given: Mapping[str, Any],
                   networks: Mapping[str, Network]) -> Unread:
    """The fields of a ``dpc_replica`` section that its run would not read or use."""
    # (the UWB positions always carry v: R and the v box are read)
    controller, cls, out = _common(params, given, replica_controller, True)
    if "predictor" in given and not issubclass(cls, RobustDPCAgent):
        out.append((("predictor",), f"controller {controller!r} does not read it: it takes "
                    "the newest measurement as the state; the predictor (5.2) is robust_dpc's "
                    "and tube_dpc's"))
    net = networks.get(params.uwb_network) if params.uwb_network else None
    return out + _too_old(params, given, cls, net)
