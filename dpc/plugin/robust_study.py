"""The open question of the robust design (issue: "DPC and robust networked
DPC"): does chapter 5's robust design exist for the case study, and if the
thesis's bounds make it empty, with which design bounds does robust DPC run
on the E-PUCK replica under the thesis's delays and noise, and what happens
when the true noise leaves those bounds?

``python -m dpc.plugin.robust_study`` prints every number of
``docs/robust-design.md``.
"""
from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass

import numpy as np

import netsim as ns

from ..casestudy.designs import ROBUST_SETTINGS
from ..casestudy.model import carts_model
from ..casestudy.params import ROBUST_START as START
from ..casestudy.params import THESIS_THETA0_RAD, NoiseParams
from ..mpc import design as dsg
from ..mpc.report import report
from .replica_loop import replica_dpc


def largest_feasible_v_bound(settings: dsg.DesignSettings, hi_mm: float = 95.0,
                             tol_mm: float = 0.05) -> float:
    """Bisection on a symmetric design bound |v_x|, |v_y| <= b: the largest b
    whose robust design has every set non-empty (0 if even b = 0 fails)."""
    def ok(b: float) -> bool:
        return dsg.design(carts_model(), dataclasses.replace(settings, v_bound=(b, b))).feasible

    if not ok(0.0):
        return 0.0
    lo, hi = 0.0, hi_mm
    if ok(hi):
        return hi
    while hi - lo > tol_mm:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


@dataclass
class RunResult:
    """One robust-DPC run on the replica."""

    seed: int
    qp_infeasible: int
    fallbacks: int
    steps: int
    max_speed_mm_s: float
    max_position_mm: float
    max_force_mN: float
    final_radius_mm: float
    error_outside_design: float
    error_outside_design_steps: int


def run_replica(d: dsg.Design, seed: int, duration_s: float = 60.0,
                controller: str = "robust_dpc", settle_window_s: float = 20.0) -> RunResult:
    """Robust (or, with ``controller="dpc"``, nominal) DPC on the replica with
    the thesis's delays and noise; measures QP failures, the true state's
    constraints, the final neighbourhood and how often the prediction error
    leaves the design's D."""
    sim = ns.Simulation(seed=seed)
    loop = replica_dpc(sim, d, START, theta0=THESIS_THETA0_RAD, controller=controller)
    robots = loop.lab.robots
    eq = loop.lab.equilibrium
    rec: list[np.ndarray] = []
    pred_err: list[np.ndarray] = []

    def monitor(k: int) -> None:
        p = robots.p_positions() - eq
        v = robots.commanded_velocity()
        rec.append(np.concatenate([p.ravel(), v.ravel(), robots.u]))

    def check_prediction(k: int) -> None:
        # the agents' x_bar at k tau against the true state at k tau
        for i, agent in enumerate(loop.agents):
            if agent.last_x is not None and agent.k > 0 and len(rec) > 0:
                true = rec[-1]
                x_true = np.array([true[2 * i], true[4 + 2 * i], true[2 * i + 1], true[5 + 2 * i]])
                pred_err.append(x_true - agent.last_x)

    sim.every(d.model.tau_s, ns.Phase.MONITOR, monitor)
    sim.every(d.model.tau_s, ns.Phase.MONITOR, check_prediction,
              offset_s=d.model.tau_s + 0.05)
    sim.run(duration_s)
    r = np.array(rec)
    tail = r[-int(settle_window_s / d.model.tau_s):]
    D = d.agents[0].noise_tube
    outside = 0
    if D is not None and pred_err:
        hi = D.axis_extents()[1]
        e = np.abs(np.array(pred_err))
        outside = int(np.sum(np.any(e[:, [0, 2]] > hi[[0, 2]] + 1e-9, axis=1)))
    return RunResult(seed, sum(a.stats.qp_failures for a in loop.agents),
                     sum(a.stats.fallbacks for a in loop.agents),
                     sum(a.stats.steps for a in loop.agents),
                     float(np.abs(r[:, 4:8]).max()), float(np.abs(r[:, :4]).max()),
                     float(np.abs(r[:, 8:]).max()),
                     float(np.max(np.hypot(tail[:, [0, 2]], tail[:, [1, 3]]))),
                     outside / max(1, len(pred_err)), outside)


def noise_outside_fraction(bound: tuple[float, ...], n: int = 200_000, seed: int = 0) -> float:
    """Fraction of the simulated v draws (thesis R, truncated to (3.3)) outside
    the design box |v| <= bound."""
    v = NoiseParams().measurement_noise().sample_many(np.random.default_rng(seed), n)
    return float(np.mean(np.any(np.abs(v) > np.asarray(bound), axis=1)))


#: The grid of :func:`scan_designs`: K_aux choices and calE shapes.
SCAN_KAUX: tuple[dict, ...] = (
    {"kaux": "lmi", "kaux_decay": 0.9}, {"kaux": "lmi", "kaux_decay": 0.95},
    {"kaux": "lmi", "kaux_decay": 0.98}, {"kaux": "lmi", "kaux_decay": 0.99},
    {"kaux": "lqr", "lqr_q": (1.0, 1.0, 1.0, 1.0), "lqr_r": 1.0},
    {"kaux": "lqr", "lqr_q": (0.1, 1.0, 0.1, 1.0), "lqr_r": 1.0},
    {"kaux": "lqr", "lqr_q": (1.0, 0.1, 1.0, 0.1), "lqr_r": 0.1})
SCAN_SHAPES: tuple[tuple[float, float], ...] = (
    (50, 20), (100, 40), (200, 40), (300, 60), (500, 80))


def scan_designs(v_bound: tuple[float, float]) -> list[tuple[dict, tuple, bool, str]]:
    """Robust designs over the grid for one design bound on v: (K_aux choice,
    calE shape, feasible, first problem)."""
    out = []
    for kaux in SCAN_KAUX:
        for pos, vel in SCAN_SHAPES:
            st = dataclasses.replace(ROBUST_SETTINGS, v_bound=v_bound,
                                     cal_e_shape=(pos, vel, pos, vel), **kaux)
            try:
                d = dsg.design(carts_model(), st)
                out.append((kaux, (pos, vel), d.feasible, d.problems[0] if d.problems else ""))
            except ns.NetsimError as exc:  # Assumption 1 can fail for an LQR choice
                out.append((kaux, (pos, vel), False, str(exc)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--scan", action="store_true",
                        help="only scan K_aux choices and calE shapes at |v| <= 2 mm "
                             "and at the thesis's bounds")
    args = parser.parse_args(argv)
    if args.scan:
        for vb in ((2.0, 2.0), (95.0, 80.0)):
            rows = scan_designs(vb)
            print(f"|v| <= {list(vb)} mm: {sum(r[2] for r in rows)} feasible of {len(rows)}")
            for kaux, shape, ok, problem in rows:
                print(f"   {kaux} calE {shape}: {'feasible' if ok else problem[:90]}")
        return 0
    thesis = dsg.design(carts_model(),
                        dataclasses.replace(ROBUST_SETTINGS, v_bound=(95.0, 80.0)))
    print("1. robust design with the thesis's bounds (|v| <= 95 / 80 mm, |w| <= 2 mm):")
    print(report(thesis))
    b = largest_feasible_v_bound(ROBUST_SETTINGS)
    print(f"\n2. largest symmetric design bound on v with a feasible robust design "
          f"(K_aux LMI, decay {ROBUST_SETTINGS.kaux_decay}, calE shape "
          f"{list(ROBUST_SETTINGS.cal_e_shape)}): {b:.2f} mm")
    d = dsg.design(carts_model(), ROBUST_SETTINGS)
    print("\n3. the design used below:")
    print(report(d))
    frac = noise_outside_fraction(ROBUST_SETTINGS.v_bound)
    print(f"\n4. fraction of simulated v draws outside |v| <= {ROBUST_SETTINGS.v_bound[0]} mm: "
          f"{100 * frac:.2f} %")
    print(f"\n5. robust DPC on the replica, {args.seeds} seeds, {args.duration:g} s, start "
          f"{START[1].tolist()} mm:")
    results = [run_replica(d, s, args.duration) for s in range(args.seeds)]
    for r in results:
        print(f"   seed {r.seed:2d}: QP infeasible {r.qp_infeasible}, fallbacks {r.fallbacks}, "
              f"max |v| {r.max_speed_mm_s:5.1f} mm/s, max |F| {r.max_force_mN:5.1f} mN, "
              f"final radius {r.final_radius_mm:5.1f} mm, prediction error outside D "
              f"{100 * r.error_outside_design:5.1f} %")
    print(f"   total QP infeasible: {sum(r.qp_infeasible for r in results)}; worst max |v| "
          f"{max(r.max_speed_mm_s for r in results):.1f} mm/s; worst max |F| "
          f"{max(r.max_force_mN for r in results):.1f} mN; worst final radius "
          f"{max(r.final_radius_mm for r in results):.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
