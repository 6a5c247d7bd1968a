# Where does each controller break? The mean UWB delay from 0 to 400 ms in
# steps of 50 ms, DPC (6.3) and robust DPC (6.4) with their measurement and
# process noise, 20 paired seeds per delay (replicate r: the same seed at every
# delay and for both controllers). The standard deviation scales with the mean
# (the thesis's ratio 41.4 / 206.2 = 0.2), so 0 ms is no delay at all rather
# than a half-normal delay of 41.4 ms spread.
#   netsim sweep experiments/sweeps/delay_sweep.yaml --out runs/delay_sweep
#   netsim report runs/delay_sweep
name: mean UWB delay 0-400 ms, DPC vs robust DPC
base: ../thesis/6_3_dpc_delay_noise.yaml
seed: 2026
replicates: 20
retries: 1
timeout_s: 600
variants:
  dpc: {}
  robust_dpc: {experiment: ../thesis/6_4_robust_dpc.yaml}
parameters:
  networks.uwb.mean_s:
    values: [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4]
    group: delay
  networks.uwb.std_s:
    values: [0.0, 0.01, 0.0201, 0.0301, 0.0402, 0.0502, 0.0602, 0.0703, 0.0803]
    group: delay
metrics:
  - settling_time_s
  - max(agents.*.axes.*.overshoot_mm)
  - sum(agents.*.qp_infeasible)
  - max_violation.position_mm
