# Thesis 7.2: robust networked DPC on the E-PUCK replica, the robots starting
# from adjacent positions, facing the same direction (theta1 = theta2 = 0).
# Both robots are displaced by the same (+140, -140) mm (198 mm, the feasible
# limit of Algorithm 4.1 with the robust design; see 7_1_replica_opposite.yaml),
# so they start side by side and the spring starts at its rest length.
name: "7.2 replica, adjacent positions"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_replica
  controller: robust_dpc
  p0_deviation: [[140, -140], [140, -140]]
  theta0: [0.0, 0.0]
  uwb_network: uwb
  settling_band_mm: 25
