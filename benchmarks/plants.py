"""Speed of the two-robot E-PUCK replica with UWB and network, no controller.

netsim run: the replica (firmware loop every 10 ms, virtual spring), the
process disturbance w every 0.2 s, two UWB tags at 10 Hz with noise v sending
over the Gaussian network (206.2 / 41.4 ms) to a host node. Beside it, in the
same run and interleaved, a bare loop doing the same integration with the
plant's own code (coupling, firmware, exact arcs; the same w from the same
stream, the v draws) with no kernel at all; the two final states are compared.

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


P0_DEVIATION = [[0.0, 0.0], [240.0, -240.0]]
THETA0 = (math.pi / 2, 0.0)


def replica_run(duration_s: float, seed: int = 0) -> tuple[float, np.ndarray]:
    """netsim: the lab in the kernel; its wall time and the robots' final state."""
    sim = ns.Simulation(seed=seed)
    lab = build_lab(sim, p0_deviation=P0_DEVIATION, theta0=THETA0)
    t0 = time.process_time()
    sim.run(duration_s)
    lab.robots.advance()
    wall = time.process_time() - t0
    assert lab.robots.ticks >= duration_s / lab.case.epuck.inner_loop_s
    assert len(sim.trace.of_kind("sample")) >= 2 * 10 * duration_s - 2
    return wall, lab.robots.state.copy()


def bare_loop_run(duration_s: float, seed: int = 0) -> tuple[float, np.ndarray]:
    """The same work without the kernel: the replica's own firmware tick and
    exact arcs (plain floats, as the plant does them) every 10 ms, the same
    process disturbance G w every tau from the same random stream, and the
    UWB tags' two noise draws every 0.1 s; its wall time and final state."""
    sim = ns.Simulation(seed=seed)   # only for the same objects and streams; never run
    lab = build_lab(sim, p0_deviation=P0_DEVIATION, theta0=THETA0)
    robots, dist = lab.robots, lab.disturbance
    assert dist is not None
    dt = lab.case.epuck.inner_loop_s
    per_tau = int(round(lab.case.tau_s / dt))
    per_uwb = int(round(0.1 / dt))
    v_noise, v_rng = lab.case.noise.measurement_noise(), sim.rng("benchmark/uwb")
    G = dist.G
    t0 = time.process_time()
    s = robots.state.tolist()
    u = robots.u.tolist()
    n_ticks = int(round(duration_s / dt))
    for k in range(1, n_ticks + 1):
        robots._move_list(s, dt)
        robots._tick_list(s, u)
        if k % per_tau == 0 and k < n_ticks:   # the impulse at k tau, after its tick
            s = (np.array(s) + G @ dist.noise.sample(dist._rng)).tolist()
        if k % per_uwb == 0:
            for _ in range(len(lab.tags)):
                v_noise.sample(v_rng)
    return time.process_time() - t0, np.array(s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=200.0, help="simulated seconds")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    ours_t, bare_t = [], []
    for _ in range(args.repeat):   # interleaved, CPU time
        w, x_ours = replica_run(args.duration)
        ours_t.append(w)
        w, x_bare = bare_loop_run(args.duration)
        bare_t.append(w)
    ours, bare = float(np.median(ours_t)), float(np.median(bare_t))
    gap = float(np.max(np.abs(x_ours - x_bare)))
    print(f"compares the same {args.duration:g} s of the two-robot replica (firmware ticks, "
          f"exact arcs, w every tau, UWB noise): netsim with the kernel, tags, network and "
          f"host, against a bare loop over the plant's own tick; {args.repeat} interleaved "
          "repetitions, CPU time, medians")
    print(f"same trajectory: largest final-state difference {gap:.1e} (mm, rad, steps/s)")
    for label, wall in (("netsim replica + UWB + network", ours), ("bare loop, same work", bare)):
        print(f"{label:32s}: {1e3 * wall / args.duration:7.3f} ms CPU per simulated s, "
              f"{args.duration / wall:8.0f} simulated s per CPU s")
    print(f"replica speed {args.duration / ours:.0f} sim-s/s (target >= 200); "
          f"netsim / bare loop: {ours / bare:.2f}x")


if __name__ == "__main__":
    main()
