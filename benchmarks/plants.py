"""Speed of the two-robot E-PUCK replica with UWB and network, no controller.

netsim run: the replica (firmware loop every 10 ms, virtual spring), the
process disturbance w every 0.2 s, two UWB tags at 10 Hz with noise v sending
over the Gaussian network (206.2 / 41.4 ms) to a host node. Beside it, in the
same run, a bare numpy loop doing the same integration (coupling, firmware,
exact arcs, w and v draws) with no kernel at all.

Prints wall time per simulated second and simulated seconds per wall second.
Target: at least 200 simulated seconds per wall second for the replica.
"""
from __future__ import annotations

import argparse
import math
import time

import _path  # noqa: F401  (benchmarks/dpc.py must not shadow the dpc package)

import numpy as np

import netsim as ns
from dpc.casestudy.lab import build_lab
from dpc.casestudy.params import CaseStudy


def replica_run(duration_s: float, seed: int = 0) -> float:
    sim = ns.Simulation(seed=seed)
    lab = build_lab(sim, p0_deviation=[[0.0, 0.0], [240.0, -240.0]], theta0=(math.pi / 2, 0.0))
    t0 = time.perf_counter()
    sim.run(duration_s)
    lab.robots.advance()
    wall = time.perf_counter() - t0
    assert lab.robots.ticks >= duration_s / lab.case.epuck.inner_loop_s
    assert len(sim.trace.of_kind("sample")) >= 2 * 10 * duration_s - 2
    return wall


def bare_numpy_run(duration_s: float, seed: int = 0) -> float:
    """The same integration as a plain loop: vectorised over the robots."""
    case = CaseStudy()
    ep, sp = case.epuck, case.spring
    rng = np.random.default_rng(seed)
    w_noise, v_noise = case.noise.process_noise(2), case.noise.measurement_noise()
    eps, dt = ep.eps_mm, ep.inner_loop_s
    m = np.array(case.masses_kg)
    theta = np.array([math.pi / 2, 0.0])
    eq = np.array([[0.0, 0.0], [500 / math.sqrt(2), 500 / math.sqrt(2)]])
    p = eq + np.array([[0.0, 0.0], [240.0, -240.0]])
    xy = p - eps * np.column_stack([np.cos(theta), np.sin(theta)])
    th_est = theta.copy()
    vp = np.zeros((2, 2))
    k_steps = ep.steps_per_rad / ep.wheel_radius_mm
    to_mm = ep.wheel_radius_mm / ep.steps_per_rad
    t0 = time.perf_counter()
    n_ticks = int(round(duration_s / dt))
    for k in range(n_ticks):
        # coupling (3.13)
        pp = xy + eps * np.column_stack([np.cos(theta), np.sin(theta)])
        d = pp[1] - pp[0]
        length = np.hypot(*d)
        n = d / length
        f = (sp.k_el * (length - sp.l0_mm) + sp.h * n @ (vp[1] - vp[0])) * n
        vp += dt * np.array([f, -f]) / m[:, None]
        # firmware (2.3) and wheels
        c, s = np.cos(th_est), np.sin(th_est)
        v = vp[:, 0] * c + vp[:, 1] * s
        w = (vp[:, 1] * c - vp[:, 0] * s) / eps
        th_est += dt * w
        s_r = np.clip(np.floor(k_steps * (v + ep.axle_mm / 2 * w)), -1000, 1000)
        s_l = np.clip(np.floor(k_steps * (v - ep.axle_mm / 2 * w)), -1000, 1000)
        v_act = to_mm * (s_r + s_l) / 2
        w_act = to_mm * (s_r - s_l) / ep.axle_mm
        th1 = theta + w_act * dt
        straight = np.abs(w_act * dt) < 1e-9
        ws = np.where(straight, 1.0, w_act)
        xy[:, 0] += np.where(straight, v_act * dt * np.cos(theta),
                             v_act / ws * (np.sin(th1) - np.sin(theta)))
        xy[:, 1] += np.where(straight, v_act * dt * np.sin(theta),
                             -v_act / ws * (np.cos(th1) - np.cos(theta)))
        theta = th1
        if k % 20 == 19:
            xy += w_noise.sample(rng).reshape(2, 2)
        if k % 10 == 0:
            for _ in range(2):
                v_noise.sample(rng)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=200.0, help="simulated seconds")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    ours = min(replica_run(args.duration) for _ in range(args.repeat))
    bare = min(bare_numpy_run(args.duration) for _ in range(args.repeat))
    for label, wall in (("netsim replica + UWB + network", ours), ("bare numpy loop", bare)):
        print(f"{label:32s}: {1e3 * wall / args.duration:7.3f} ms wall per simulated s, "
              f"{args.duration / wall:8.0f} simulated s per wall s")
    print(f"replica speed {args.duration / ours:.0f} sim-s/s (target >= 200); "
          f"bare numpy / netsim wall-time ratio {bare / ours:.2f}")


if __name__ == "__main__":
    main()
