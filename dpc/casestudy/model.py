"""The case study's carts as the system of the generic DPC design: the
linearisation (3.8)-(3.9) of the spring graph (``case.graph``) at its rest positions,
discretised by ME-ZOH (3.11) with the control period."""
from __future__ import annotations

import functools

from ..mpc.discretization import me_zoh_model
from ..mpc.model import DistributedModel
from .carts import CART_LAYOUT, SpringGraph, linearize
from .params import CaseStudy


@functools.lru_cache(maxsize=16)
def carts_model(case: CaseStudy | None = None) -> DistributedModel:
    """The :class:`~dpc.mpc.model.DistributedModel` of the case study's carts
    (one agent per cart, :data:`~dpc.casestudy.carts.CART_LAYOUT`), computed
    once per case study (it is never modified)."""
    case = case or CaseStudy()
    graph = SpringGraph.of(case)
    A_cont, B_cont = linearize(graph, graph.equilibrium())
    return me_zoh_model(A_cont, B_cont, CART_LAYOUT, graph.n_carts, case.tau_s)
