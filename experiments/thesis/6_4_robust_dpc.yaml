# Chapter 5's robust networked DPC as the thesis writes it (5.11)-(5.12), with
# the largest bound on v whose design is feasible (|v| <= 0.5 mm, 0.0035 % of
# the real noise box; the thesis's bounds make the design empty:
# docs/robust-design.md, section 3). Its feasible region does not reach the
# thesis's start (240 mm), so it starts at (120, -120) mm, on the linearised
# carts. A comparison file: the thesis's 6.4 at its own conditions, with a
# guarantee that covers the real noise, is 6_4_tube_dpc.yaml.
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
