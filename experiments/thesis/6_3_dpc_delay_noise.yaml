# Thesis 6.3: nominal DPC with the UWB delay, measurement noise v and process noise w.
# Starts at (120, -120) mm, like 6.4, so the two can be compared on the same seeds
# (the robust design cannot start from the thesis's (240, -240): docs/robust-design.md).
name: "6.3 DPC with delay and noise"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  controller: dpc
  plant: continuous
  x0_deviation: [0, 0, 0, 0, 120, 0, -120, 0]
  sensor_network: uwb
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
