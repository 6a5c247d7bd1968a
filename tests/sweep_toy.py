"""A fast setup kind for the sweep tests (a sweep file names this file under
``imports``): a networked second-order loop with a static gain, a few
milliseconds per run, and fault injection: ``exit_code`` makes the run call
``os._exit`` at 0.5 s (a crashing worker), ``exit_once`` does so only in
the one run that creates the file it names (a worker lost once: the retry
succeeds), ``raise_error`` raises there, ``sleep_s`` sleeps there on the
wall clock (a hung run)."""
from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from pydantic import BaseModel, Field

import netsim as ns
from netsim.experiments import Integer, NetworkRef, Real, Run, Setup, Strict, setup_registry


class ToyParams(Strict):
    gain: Real = Field(2.0, gt=0)
    damping_gain: Real = Field(1.0, ge=0)
    sensor_network: NetworkRef | None = None
    noise_std: Real = Field(0.01, ge=0)
    exit_code: Integer | None = None
    exit_once: str | None = None
    raise_error: bool = False
    sleep_s: Real = Field(0.0, ge=0)


@setup_registry.register("toy_loop")
class ToySetup(Setup):
    Params = ToyParams

    def build(self, sim: Any, params: BaseModel, networks: dict[str, Any]) -> Any:
        p: ToyParams = params  # type: ignore[assignment]
        plant = ns.LTIPlant(sim, "plant", A=[[0, 1], [-2, -0.5]], B=[[0], [1]], x0=[1, 0])
        noise = ns.GaussianNoise(cov=p.noise_std ** 2) if p.noise_std > 0 else None
        ns.networked_loop(sim, plant, ns.StaticGain([[p.gain, p.damping_gain]]), period_s=0.05,
                          sensor_network=networks.get(p.sensor_network), noise=noise)
        ns.record_states(plant, 0.05)
        if p.exit_code is not None:
            sim.call_at(0.5, ns.Phase.MONITOR, os._exit, p.exit_code)
        if p.exit_once is not None:
            sim.call_at(0.5, ns.Phase.MONITOR, _exit_once, p.exit_once)
        if p.sleep_s > 0:
            sim.call_at(0.5, ns.Phase.MONITOR, time.sleep, p.sleep_s)
        if p.raise_error:
            sim.call_at(0.5, ns.Phase.MONITOR, _boom)
        return ToyRun(sim, plant)


def _exit_once(marker: str) -> None:
    """End the process if this run is the first to create ``marker`` (atomic)."""
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return
    os._exit(3)


def _boom() -> None:
    raise FloatingPointError("the toy loop diverged (on purpose)")


class ToyRun(Run):
    def __init__(self, sim: Any, plant: Any) -> None:
        self.sim, self.plant = sim, plant

    def metrics(self) -> dict[str, Any]:
        from netsim.experiments import metrics as m

        recs = [r for r in self.sim.trace.of_kind("state")]
        t = np.array([r.time_s for r in recs])
        x = np.array([r.data["x"][0] for r in recs])
        return {"iae": m.iae(t, x), "settling_time_s": m.settling_time(t, x),
                "final_abs": float(abs(x[-1])), "samples": len(t),
                "packets": {"sensor": m.packet_stats(self.sim.trace)}}

    def figures(self, folder: Any) -> list[Any]:
        return []
