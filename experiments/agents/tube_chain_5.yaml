# 5 carts in a chain (issue 15: M agents) under output-feedback tube DPC
# (6_4_tube_dpc.yaml's controller and design: the real noise boxes, UWB
# measurements up to 0.5 s old) with 6.4's UWB delay (Gaussian 206.2 / 41.4 ms)
# and its measurement and process noise, on the linearised carts (where the
# tube's guarantee is proven). The design is feasible for M = 3 and 5
# (docs/dpc.md, "Robust and tube DPC for M > 2"); setting up (the design and
# the initial references) takes minutes the first time, then is cached.
name: "agents: chain of 5, tube DPC"
seed: 0
duration_s: 30.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  graph: {kind: chain, agents: 5}
  controller: tube_dpc
  plant: continuous
  start: [[60, -60], [0, 0], [-60, 60], [0, 0], [60, 60]]
  sensor_network: uwb
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
