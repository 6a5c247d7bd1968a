# chain_5.yaml (five carts in a chain, nominal DPC, calE (20 mm, 40 mm/s),
# K_aux at decay 0.8) in 6.3's conditions (experiments/thesis/6_3_dpc_delay_noise.yaml):
# the UWB measurements delayed by a Gaussian of 206.2 / 41.4 ms and noisy (v:
# covariance R, in its box -95..90 mm, -75..80 mm), the carts pushed by the
# process noise w (Q, |w| <= 2 mm). Chapter 4's agents take the measurement
# as the state: nothing in their design covers v, and the metrics' tube
# checks (the true state against the design's tube) say what it does.
name: "agents: chain of 5, nominal DPC, 6.3's delay and noise"
seed: 0
duration_s: 30.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  graph: {kind: chain, agents: 5}
  controller: dpc
  plant: continuous
  start: [[100, -100], [0, 0], [-80, 60], [0, 0], [120, 80]]
  sensor_network: uwb
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
  design:
    cal_e_shape: [20, 40, 20, 40]
    kaux_decay: 0.8
