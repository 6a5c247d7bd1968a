# Issue 15, M agents: nominal DPC (chapter 4) on five carts in a chain with the
# case study's measured noise. Chapter 4's agents take the measurement as the
# state, so the UWB noise v (covariance R, in its box (3.3): -95..90 mm,
# -75..80 mm) enters every QP's x(0); its guarantee covers none of it. The
# thesis's two noisy carts are 6.3's (experiments/thesis/6_3_dpc_delay_noise.yaml,
# whose measurement_noise, process_noise and UWB delay
# experiments/agents/chain_5_noise.yaml takes):
# - noise_delay: 6.3's conditions, v, w and the UWB delay (Gaussian
#   206.2 / 41.4 ms): chain_5_noise.yaml as it is;
# - noise: v and w (Q, |w| <= 2 mm), measurements without delay;
# - delay: the UWB delay alone, no v, no w (which of the two does what).
# chain_5.yaml's start and design (calE (20 mm, 40 mm/s), K_aux at decay
# 0.8), ideal links between the agents; the seeds draw v, w and the delays.
# Tube DPC at the same noise: agents_tube_chain5_corners.yaml.
#   netsim sweep experiments/sweeps/agents_chain5_noise.yaml --out runs/agents_noise --workers 1
#   python -m dpc.plugin.agents_sweep runs/agents_noise
name: "agents: chain of 5, nominal DPC with measurement noise"
base: ../agents/chain_5_noise.yaml
seed: 1521
replicates: 70
retries: 1
timeout_s: 600
variants:
  noise_delay: {}
  noise: {set: {setup.sensor_network: null}}
  delay: {set: {setup.measurement_noise: false, setup.process_noise: false}}
metrics:
  - qp.infeasible
  - qp.fallbacks
  - sum(agents.*.tube.exits)
  - sum(agents.*.tube.unchecked)
  - max(agents.*.tube.used)
  - max_violation.position_mm
  - max_violation.velocity_mm_s
  - max_violation.force_mN
  - max(agents.*.steady.max_mm)
  - settling_time_s
