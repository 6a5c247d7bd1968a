# Thesis 6.4: robust networked DPC, same conditions as 6.3, with the design of
# docs/robust-design.md (the thesis's bounds on v make the robust design empty).
name: "6.4 robust DPC"
seed: 0
duration_s: 60.0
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
  design:
    robust: true
    kaux_decay: 0.95
    cal_e_shape: [100, 40, 100, 40]
    v_bound: [0.5, 0.5]
