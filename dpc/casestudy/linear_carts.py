"""The carts' linear models as plants, by the names experiment files give
them (``setup.plant``): ``discrete``, the ME-ZOH model (3.12) itself (DPC's
own assumption), and ``continuous``, the linearised ODE (3.9) integrated
exactly.

They have a registry of their own: netsim's plants are built by code from
matrices or functions, these are the case study's carts built from its
:class:`~dpc.mpc.model.DistributedModel`, and their names are the files'.
"""
from __future__ import annotations

from typing import Any

from netsim import ConfigurationError, DiscreteLTIPlant, LTIPlant, Plant, Registry, Simulation

from ..mpc.model import DistributedModel

#: The carts' plants by file name; ``create(name, sim=, model=, x0=)``.
carts_plant_registry: Registry[Plant] = Registry("carts plant", Plant)


@carts_plant_registry.register("discrete")
class DiscreteCarts(DiscreteLTIPlant):
    """x(k+1) = A x(k) + B u(k) of the model, stepping every tau."""

    def __init__(self, sim: Simulation, model: DistributedModel, x0: Any,
                 name: str = "carts") -> None:
        super().__init__(sim, name, model.A, model.B, x0, model.tau_s)


@carts_plant_registry.register("continuous")
class ContinuousCarts(LTIPlant):
    """dx/dt = A^c x + B^c u of the model (its continuous-time origin)."""

    def __init__(self, sim: Simulation, model: DistributedModel, x0: Any,
                 name: str = "carts") -> None:
        if model.A_cont is None or model.B_cont is None:
            raise ConfigurationError(f"{name}: the model has no continuous-time matrices")
        super().__init__(sim, name, model.A_cont, model.B_cont, x0)
