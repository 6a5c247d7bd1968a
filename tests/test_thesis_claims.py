"""The thesis's chapter-6 claims from its experiment files, over 20 seeds
where noise is present (paired where two controllers share seeds)."""
from pathlib import Path

import numpy as np
import pytest

from netsim.experiments.runner import run_experiment

THESIS = Path(__file__).resolve().parents[1] / "experiments" / "thesis"
QUIET = {("outputs", "mcap"): False, ("outputs", "figures"): False}
SEEDS = range(20)


def metrics(tmp_path, name, seed=0):
    return run_experiment(THESIS / name, tmp_path / f"{name}-{seed}", seed, dict(QUIET),
                          progress=False)


def worst_overshoot(m):
    return max(ax["overshoot_mm"] for a in m["agents"].values() for ax in a["axes"].values())


def test_6_1_settles_without_overshoot(tmp_path):
    m = metrics(tmp_path, "6_1_nominal_dpc.yaml")
    assert worst_overshoot(m) == 0.0
    assert m["settling_time_s"] < 10.0
    assert all(a["qp_infeasible"] == 0 for a in m["agents"].values())


@pytest.mark.slow
def test_6_2_overshoots_and_settles_later_than_6_1(tmp_path):
    m61 = metrics(tmp_path, "6_1_nominal_dpc.yaml")
    runs = [metrics(tmp_path, "6_2_dpc_with_delay.yaml", s) for s in SEEDS]
    over = np.array([worst_overshoot(m) for m in runs])
    settle = np.array([m["settling_time_s"] for m in runs])
    t61 = m61["settling_time_s"]
    print(f"\n6.1: overshoot 0, settling {t61:.1f} s; 6.2 over 20 seeds: overshoot "
          f"{over.min():.2f}-{over.max():.1f} mm (mean {over.mean():.1f}, > 0.05 mm on "
          f"{int(np.sum(over > 0.05))}), settling {settle.min():.1f}-{settle.max():.1f} s "
          f"(mean {settle.mean():.1f}, later than 6.1 on {int(np.sum(settle > t61))})")
    # a random delay does not hurt every realisation: the claim holds in the mean
    # and on nearly every seed
    assert np.sum(over > 0.05) >= 18 and over.mean() > 2.0
    assert np.sum(settle > t61) >= 18 and settle.mean() > t61 + 2.0


@pytest.mark.slow
def test_6_3_overshoots_and_6_4_beats_it_on_the_same_seeds(tmp_path):
    """6.3 (nominal DPC) against 6.4 (tube DPC), both from the thesis's start
    (240 mm) on the nonlinear carts, on 20 paired seeds; 6.1 from the same
    start is the noiseless reference."""
    pairs = [(metrics(tmp_path, "6_3_dpc_delay_noise.yaml", s),
              metrics(tmp_path, "6_4_tube_dpc.yaml", s)) for s in SEEDS]
    d_over = np.array([worst_overshoot(a) - worst_overshoot(b) for a, b in pairs])
    t3 = np.array([a["settling_time_s"] for a, _ in pairs])
    t4 = np.array([b["settling_time_s"] for _, b in pairs])
    inf3 = sum(x["qp_infeasible"] for a, _ in pairs for x in a["agents"].values())
    inf4 = sum(x["qp_infeasible"] for _, b in pairs for x in b["agents"].values())
    exits3 = [sum(x["tube"]["exits"] for x in a["agents"].values()) for a, _ in pairs]
    exits4 = [sum(x["tube"]["exits"] for x in b["agents"].values()) for _, b in pairs]
    checked4 = [sum(x["tube"]["checked"] for x in b["agents"].values()) for _, b in pairs]
    m61 = run_experiment(THESIS / "6_1_nominal_dpc.yaml", tmp_path / "6_1_same_band", 0,
                         {**QUIET, ("setup", "settling_band_mm"): 25}, progress=False)
    over3 = np.array([worst_overshoot(a) for a, _ in pairs])
    print(f"\n6.1 (25 mm band): overshoot {worst_overshoot(m61)}, settling "
          f"{m61['settling_time_s']:.1f} s; 6.3: overshoot {over3.min():.1f}-{over3.max():.1f} mm,"
          f" settling later on {int(np.sum(np.nan_to_num(t3, nan=1e9) > m61['settling_time_s']))}"
          f" of 20")
    assert worst_overshoot(m61) == 0.0 and np.all(over3 > 5.0)
    assert np.all(np.nan_to_num(t3, nan=1e9) > m61["settling_time_s"])
    print(f"\n6.3 vs 6.4, 20 paired seeds: overshoot difference {d_over.min():.1f}-"
          f"{d_over.max():.1f} mm (mean {d_over.mean():.1f}); settling 6.3 median "
          f"{np.nanmedian(t3):.1f} s, 6.4 median {np.median(t4):.1f} s; infeasible QPs "
          f"6.3 {inf3}, 6.4 {inf4}; true state outside the tube: 6.3 {min(exits3)}-"
          f"{max(exits3)} of ~600 steps per seed, 6.4 {max(exits4)} of "
          f"{min(checked4)}-{max(checked4)}")
    assert np.all(d_over > 0)
    # nominal DPC's velocity is not tightened: on a lucky seed it settles
    # before tube DPC, whose approach the tightened velocity set (about
    # 32 mm/s: 240 mm in 7.5 s) paces on every seed
    late = np.nan_to_num(t3, nan=1e9) > t4
    print(f"6.3 settles later than 6.4 on {int(late.sum())} of 20; 6.4 settling "
          f"{t4.min():.1f}-{t4.max():.1f} s")
    assert late.sum() >= 16 and np.nanmedian(t3) > 2 * np.median(t4)
    assert t4.max() < 10.5
    assert inf4 == 0
    # every control step but the 1-3 per agent before the first measurement
    assert min(checked4) >= 2 * (300 - 3)
    assert min(exits3) > 50 and max(exits4) == 0


@pytest.mark.slow
def test_6_5_reaches_every_waypoint(tmp_path):
    """6.5's path through configurations that stretch and compress the spring,
    on the nonlinear carts (the file's default), over 20 seeds."""
    runs = [metrics(tmp_path, "6_5_robust_path_tracking.yaml", s) for s in SEEDS]
    dist = np.array([[w["max_distance_mm"] for w in m["waypoints"]] for m in runs])
    inf = sum(a["qp_infeasible"] for m in runs for a in m["agents"].values())
    exits = sum(a["tube"]["exits"] for m in runs for a in m["agents"].values())
    checked = [a["tube"]["checked"] for m in runs for a in m["agents"].values()]
    print(f"\n6.5, 20 seeds: distance to each waypoint at the end of its interval, worst "
          f"{dist.max():.1f} mm (per waypoint {np.round(dist.max(axis=0), 1).tolist()}); "
          f"infeasible QPs {inf}; steps outside the tube {exits} of {sum(checked)}")
    assert dist.shape[1] == 5 and dist.max() < 25.0
    assert inf == 0
    assert min(checked) >= 625 - 3 and exits == 0


def test_6_2_moves_both_carts_only_on_the_nonlinear_plant(tmp_path):
    """The reason 6.2 runs the nonlinear carts (docs/case-study.md): the
    thesis sees "oscillations for both carts"; from (240, -240) mm cart 2 is
    displaced across the spring, so on the linearised plant cart 1 never
    moves, on (3.7) it does."""
    excursion = {}
    for plant in ("continuous", "nonlinear"):
        m = run_experiment(THESIS / "6_2_dpc_with_delay.yaml", tmp_path / plant, 0,
                           {**QUIET, ("setup", "plant"): plant}, progress=False)
        excursion[plant] = max(ax["max_excursion_mm"]
                               for ax in m["agents"]["agent1"]["axes"].values())
    print(f"\ncart 1's largest excursion in 6.2: {excursion}")
    assert excursion["continuous"] < 1e-6
    assert excursion["nonlinear"] > 3.0
