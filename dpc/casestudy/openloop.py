"""The open-loop identification of the disturbance w (thesis 3.2).

The robot drives at 80 mm/s along the X and Y axes and the two diagonals,
forward and backward, oriented along its motion; a noise-free tracker (the
OptiTrack of the thesis) samples P every tau = 0.2 s, and (3.5) estimates
w(k) = x(k+1) - (A x(k) + B u(k)) with A = I, B = tau I (3.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from netsim import Node, PeriodicDisturbance, Sensor, Simulation

from .carts import SpringGraph
from .epuck import EpuckReplica
from .params import CaseStudy

#: (heading rad, direction sign) of the six runs of 3.2: Y, X, diagonals, each
#: forward and backward.
THESIS_RUNS: tuple[tuple[float, float], ...] = tuple(
    (heading, sign)
    for heading in (math.pi / 2, 0.0, math.pi / 4, -math.pi / 4)
    for sign in (1.0, -1.0)
)


@dataclass
class OpenLoopResult:
    """Estimated disturbances (n, 2) and their covariance by (3.5)."""

    w_estimated: np.ndarray
    w_applied: np.ndarray

    @property
    def Q_estimated(self) -> np.ndarray:
        """Covariance with the thesis's convention w_bar = 0 (3.2)."""
        w = self.w_estimated
        return w.T @ w / len(w)


def run_open_loop(
    case: CaseStudy | None = None,
    steps_per_run: int = 1000,
    speed_mm_s: float = 80.0,
    seed: int = 0,
    runs: tuple[tuple[float, float], ...] = THESIS_RUNS,
) -> OpenLoopResult:
    """Run the tests of 3.2 on one replica robot and estimate w by (3.5)."""
    case = case or CaseStudy()
    tau = case.tau_s
    estimated, applied = [], []
    for r, (heading, sign) in enumerate(runs):
        sim = Simulation(seed=seed * 1000 + r)
        graph = SpringGraph((case.masses_kg[0],), ())
        u = sign * speed_mm_s * np.array([math.cos(heading), math.sin(heading)])
        robot = EpuckReplica(
            sim, graph, p0=[[0.0, 0.0]], theta0=[heading], epuck=case.epuck, mode="velocity", u0=u
        )
        dist = PeriodicDisturbance(
            robot, case.noise.process_noise(1), tau, G=robot.disturbance_matrix()
        )
        tracker = Node(sim, "optitrack")
        sink = Node(sim, "host")
        Sensor(tracker, robot, sink, period_s=tau, output=robot.p_output(0))
        sim.run(steps_per_run * tau + 1e-9)
        p = np.array([rec.data["y"] for rec in sim.trace.of_kind("sample")])
        estimated.append(p[1:] - p[:-1] - tau * u)  # (3.5)
        applied.append(np.array([rec.data["w"] for rec in sim.trace.of_kind("disturbance")]))
        assert dist.source
    return OpenLoopResult(np.vstack(estimated), np.vstack(applied))
