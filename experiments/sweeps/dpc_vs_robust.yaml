# The thesis's central question, with statistics: does robust networked DPC
# (6.4) beat nominal DPC (6.3) under the UWB delay (206.2 / 41.4 ms) with
# measurement and process noise? 100 seeds each, paired: replicate r of both
# controllers runs on the same seed (the same delays and noise draws).
#   netsim sweep experiments/sweeps/dpc_vs_robust.yaml --out runs/dpc_vs_robust
#   netsim report runs/dpc_vs_robust
name: DPC vs robust DPC (thesis 6.3 vs 6.4)
base: ../thesis/6_3_dpc_delay_noise.yaml
seed: 2026
replicates: 100
retries: 1
timeout_s: 600
variants:
  dpc: {}
  robust_dpc: {experiment: ../thesis/6_4_robust_dpc.yaml}
metrics:
  - settling_time_s
  - max(agents.*.axes.*.overshoot_mm)
  - sum(agents.*.axes.*.iae_mm_s)
  - sum(agents.*.qp_infeasible)
  - sum(agents.*.tube.exits)
  - sum(agents.*.estimate_error.exits)
  - max_violation.position_mm
  - max_violation.force_mN
