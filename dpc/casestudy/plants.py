"""The carts as plants, by the names experiment files give them
(``setup.plant``):

- ``discrete``: the ME-ZOH model (3.12) itself (DPC's own assumption);
- ``continuous``: the linearised ODE (3.9), integrated exactly;
- ``nonlinear``: the spring and damper of (3.7) themselves, integrated by
  ``solve_ivp``.

All three have the same state: deviations from the chain equilibrium the
linear model is taken at (3.8), ordered as in (3.9), so that sensors,
controllers and metrics read any of them alike.

They have a registry of their own: netsim's plants are built by code from
matrices or functions, these are the case study's carts built from its
:class:`~dpc.mpc.model.DistributedModel` and :class:`~.params.CaseStudy`,
and their names are the files'. Every entry is built as
``create(name, sim=, model=, case=, x0=)``.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from netsim import (ConfigurationError, DiscreteLTIPlant, LTIPlant, ODEPlant, Plant, Registry,
                    Simulation)

from ..mpc.model import DistributedModel
from .carts import SpringGraph, derivative, pack_state
from .params import CaseStudy

#: The carts' plants by file name; ``create(name, sim=, model=, case=, x0=)``.
carts_plant_registry: Registry[Plant] = Registry("carts plant", Plant)


@carts_plant_registry.register("discrete")
class DiscreteCarts(DiscreteLTIPlant):
    """x(k+1) = A x(k) + B u(k) of the model, stepping every tau."""

    def __init__(self, sim: Simulation, model: DistributedModel, case: CaseStudy, x0: Any,
                 name: str = "carts") -> None:
        super().__init__(sim, name, model.A, model.B, x0, model.tau_s)


@carts_plant_registry.register("continuous")
class ContinuousCarts(LTIPlant):
    """dx/dt = A^c x + B^c u of the model (its continuous-time origin)."""

    def __init__(self, sim: Simulation, model: DistributedModel, case: CaseStudy, x0: Any,
                 name: str = "carts") -> None:
        if model.A_cont is None or model.B_cont is None:
            raise ConfigurationError(f"{name}: the model has no continuous-time matrices")
        super().__init__(sim, name, model.A_cont, model.B_cont, x0)


@carts_plant_registry.register("nonlinear")
class NonlinearCarts(ODEPlant):
    """The carts of (3.7): masses, springs and dampers along ``case``'s chain,
    the spring force k (l - l0) along the spring's current direction.

    The state is the deviation from the chain equilibrium (3.3: 45 degrees,
    at rest), as the linear plants' is; the linear model is the Jacobian of
    this one there (:func:`~.carts.linearize`). Away from it they differ: a
    displacement perpendicular to the spring stretches it here and not in
    (3.9), which is what gives 6.2 "oscillations for both carts".
    """

    def __init__(self, sim: Simulation, model: DistributedModel, case: CaseStudy, x0: Any,
                 name: str = "carts", rtol: float = 1e-8, atol: float = 1e-8) -> None:
        self.graph = SpringGraph.of(case)
        eq = self.graph.equilibrium()
        self.equilibrium = pack_state(eq, np.zeros_like(eq))
        if self.graph.n_states != len(model.A):
            raise ConfigurationError(f"{name}: the case study has {self.graph.n_carts} carts, "
                                     f"the model {model.n_agents} agents")
        super().__init__(sim, name, x0, self.graph.n_inputs, rtol=rtol, atol=atol)

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return derivative(self.graph, self.equilibrium + x, u)
