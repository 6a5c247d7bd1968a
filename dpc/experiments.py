"""The case study's experiment setups for ``netsim`` experiment files
(entry point group ``netsim.setups``): the ``setup`` section of a file names
one of these kinds and is validated by its pydantic model."""
from __future__ import annotations

import dataclasses
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from netsim.experiment import Setup, setup_registry

from . import design as dsg


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


_DEFAULTS = dsg.DesignSettings()


class DesignModel(Strict):
    """The design settings of :class:`dpc.design.DesignSettings`, each optional."""

    robust: bool = _DEFAULTS.robust
    alpha: float = Field(_DEFAULTS.alpha, gt=0, lt=1)
    kaux: Literal["lmi", "lqr"] = _DEFAULTS.kaux
    kaux_decay: float = Field(_DEFAULTS.kaux_decay, gt=0, le=1)
    kaux_objective: Literal["min_trace", "feasibility"] = _DEFAULTS.kaux_objective
    lqr_q: tuple[float, float, float, float] = _DEFAULTS.lqr_q
    lqr_r: float = Field(_DEFAULTS.lqr_r, gt=0)
    x_max: tuple[float, float, float, float] = _DEFAULTS.x_max
    u_max: tuple[float, float] = _DEFAULTS.u_max
    q0: float = Field(_DEFAULTS.q0, gt=0)
    r0: float = Field(_DEFAULTS.r0, gt=0)
    kappa: float = Field(_DEFAULTS.kappa, ge=0)
    cal_e_shape: tuple[float, float, float, float] = _DEFAULTS.cal_e_shape
    l_margin: float = Field(_DEFAULTS.l_margin, ge=0, lt=1)
    w_bound: tuple[float, float] = _DEFAULTS.w_bound
    v_bound: tuple[float, float] = _DEFAULTS.v_bound
    template_depth_max: int = Field(_DEFAULTS.template_depth_max, ge=1)
    template_tolerance: float = Field(_DEFAULTS.template_tolerance, ge=0)
    horizon_max: int = Field(_DEFAULTS.horizon_max, ge=1)

    def settings(self) -> dsg.DesignSettings:
        return dataclasses.replace(_DEFAULTS, **self.model_dump())


class CartsParams(Strict):
    """Chapter 6's simulations: DPC agents on the linear carts."""

    controller: Literal["dpc", "centralized_mpc"] = "dpc"
    plant: Literal["discrete", "continuous"] = "discrete"
    x0_deviation: list[float] = Field(default_factory=lambda: [0, 0, 0, 0, 240, 0, -240, 0])
    sensor_network: str | None = None
    design: DesignModel = Field(default_factory=DesignModel)


@setup_registry.register("dpc_carts")
class CartsSetup(Setup):
    """DPC on the linear carts (thesis 6.1-6.3)."""

    Params = CartsParams

    def design(self, params: CartsParams) -> dsg.Design:
        return dsg.design(settings=params.design.settings())

    def build(self, sim: Any, params: BaseModel, networks: dict[str, Any]) -> Any:
        from .setups import carts_dpc

        p: CartsParams = params  # type: ignore[assignment]
        net = networks.get(p.sensor_network) if p.sensor_network else None
        return carts_dpc(sim, self.design(p), p.x0_deviation, plant=p.plant, sensor_network=net)
