"""The fields of a ``setup`` section that its controller would not read.

Some fields belong to one controller: the centralised baseline's
``horizon``, tube DPC's ``tube`` section and ``known_start``, a periodic
agent's ``control_offset_s``. Under another controller such a field was
accepted and ran as if it were not there, so a file could read as one
experiment and run another. :func:`carts_unread` and :func:`replica_unread`
(the setups' :meth:`~netsim.experiments.Setup.unread`) name each of them, so
that validation refuses it at its line with the controllers that read it.
What reads what follows how the loops are built (:mod:`.carts_loop`,
:mod:`.replica_loop`):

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
- ``measurement_bits`` (carts): only over a ``sensor_network``;
- ``predictor`` (replica): only the predictor (5.2) and the observer of
  ``robust_dpc`` and ``tube_dpc``.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

from ..mpc.agent import RobustDPCAgent, TubeDPCAgent
from ..mpc.centralized import CentralizedMPC
from .carts_loop import carts_controller
from .params import CartsParams, ReplicaParams, TubeModel
from .replica_loop import replica_controller

Unread = list[tuple[tuple, str]]


def _keys(given: Mapping[str, Any], section: str) -> list[str]:
    """The keys the file wrote in ``section`` (a mapping; none otherwise)."""
    value = given.get(section)
    return list(value) if isinstance(value, Mapping) else []


def _common(params: CartsParams | ReplicaParams, given: Mapping[str, Any],
            resolve: Callable[[str], type]) -> tuple[str, type, Unread]:
    """The file's controller, its class (by the setup's ``resolve``), and what
    the rules both setups share find: the tube's fields and the design's."""
    controller = params.controller
    cls = resolve(controller)
    out: Unread = []
    tube = issubclass(cls, TubeDPCAgent)
    if not tube:
        if "known_start" in given:
            out.append((("known_start",), f"controller {controller!r} does not read it: only "
                        "tube_dpc's observers begin from x(0)"))
        out += [(("tube", key), f"controller {controller!r} does not read it: setup.tube "
                 "is tube_dpc's design") for key in _keys(given, "tube")]
        if not params.design.robust:
            out += [(("design", key), "a nominal design (design.robust: false) does not "
                     "read the noise bounds: they enter only chapter 5's robust tube (5.8)")
                    for key in _keys(given, "design") if key in ("w_bound", "v_bound")]
    else:
        reads = TubeModel.DESIGN_READS
        out += [(("design", key), "tube_dpc's design does not read it: from design it reads "
                 f"only {', '.join(reads)} (its other choices are setup.tube's)")
                for key in _keys(given, "design") if key not in reads]
    return controller, cls, out


def carts_unread(params: CartsParams, given: Mapping[str, Any]) -> Unread:
    """The fields of a ``dpc_carts`` section that its run would not read."""
    controller, cls, out = _common(params, given, carts_controller)
    if "horizon" in given and not issubclass(cls, CentralizedMPC):
        out.append((("horizon",), f"controller {controller!r} does not read it: only "
                    "centralized_mpc takes a horizon (a DPC agent plans over Algorithm "
                    "4.1's)"))
    if "control_offset_s" in given and not issubclass(cls, RobustDPCAgent):
        out.append((("control_offset_s",), f"controller {controller!r} does not read it: "
                    "on the carts it runs at each measurement's arrival; robust_dpc and "
                    "tube_dpc run at k tau + control_offset_s"))
    if "measurement_bits" in given and params.sensor_network is None:
        out.append((("measurement_bits",), "no frames are sent without a sensor_network: "
                    "name one, or remove this"))
    return out


def replica_unread(params: ReplicaParams, given: Mapping[str, Any]) -> Unread:
    """The fields of a ``dpc_replica`` section that its run would not read."""
    controller, cls, out = _common(params, given, replica_controller)
    if "predictor" in given and not issubclass(cls, RobustDPCAgent):
        out.append((("predictor",), f"controller {controller!r} does not read it: it takes "
                    "the newest measurement as the state; the predictor (5.2) is robust_dpc's "
                    "and tube_dpc's"))
    return out
