# Thesis 6.1: nominal DPC on the linear carts, no delay, no noise.
name: "6.1 nominal DPC"
seed: 0
duration_s: 60.0
setup:
  kind: dpc_carts
  controller: dpc
  plant: discrete
  x0_deviation: [0, 0, 0, 0, 240, 0, -240, 0]
