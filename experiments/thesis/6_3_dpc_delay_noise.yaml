# Thesis 6.3: nominal DPC with the UWB delay, measurement noise v and process
# noise w, from the thesis's start [0 0 0 0 240 0 -240 0], on the nonlinear
# carts (3.7) like 6.2 (the thesis runs 6.3 "similarly to 6.2", and 6.4 "in
# the same conditions as 6.3"; docs/case-study.md). Compare with
# 6_4_tube_dpc.yaml on the same seeds (docs/robust-design.md).
name: "6.3 DPC with delay and noise"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  controller: dpc
  plant: nonlinear
  x0_deviation: [0, 0, 0, 0, 240, 0, -240, 0]
  sensor_network: uwb
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
