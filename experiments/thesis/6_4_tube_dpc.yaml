# Thesis 6.4 at the thesis's conditions: the start of 6.3 ([0 0 0 0 240 0 -240 0]),
# the UWB delay (206.2 / 41.4 ms), v and w drawn from the thesis's covariances in
# their boxes (3.3), (3.6), on the nonlinear carts (3.7) as 6.3 ("in the same
# conditions"), with output-feedback tube DPC: a design whose tube bounds the
# true state at the real noise boxes (dpc/mpc/tube_design.py;
# docs/robust-design.md). The guarantee is proven for the linearised carts
# (3.9): `--set setup.plant=continuous` runs those; on (3.7) it is measured
# (experiments/sweeps/robust_nonlinear.yaml).
name: "6.4 tube DPC"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  controller: tube_dpc
  plant: nonlinear
  x0_deviation: [0, 0, 0, 0, 240, 0, -240, 0]
  sensor_network: uwb
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
