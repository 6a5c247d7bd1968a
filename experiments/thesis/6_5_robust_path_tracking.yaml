# Thesis 6.5: robust networked DPC following waypoints (shifted costs and
# terminal constraint), same conditions as 6.4. Goals move at 5 mm/s towards
# each waypoint so that the shifted terminal set stays reachable.
name: "6.5 robust DPC path tracking"
seed: 0
duration_s: 80.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  controller: robust_dpc
  plant: continuous
  x0_deviation: [0, 0, 0, 0, 120, 0, -120, 0]
  sensor_network: uwb
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
  goals:
    times_s: [0, 20, 40, 60]
    positions:
      - [[0, 0], [0, 0]]
      - [[60, 0], [60, 0]]
      - [[60, 60], [60, 60]]
      - [[0, 0], [0, 0]]
    max_rate_mm_s: 5
  design:
    robust: true
    kaux_decay: 0.95
    cal_e_shape: [100, 40, 100, 40]
    v_bound: [0.5, 0.5]
