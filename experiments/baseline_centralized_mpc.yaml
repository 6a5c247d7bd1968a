# The centralised MPC baseline (dpc/mpc/centralized.py) in 6.1's conditions: one
# node, the whole state every 0.2 s, no delay or noise, DPC's costs, bounds and
# terminal sets, the horizon of Algorithm 4.1 for the same start.
name: "centralised MPC baseline (6.1 conditions)"
seed: 0
duration_s: 30.0
setup:
  kind: dpc_carts
  controller: centralized_mpc
  plant: discrete
  x0_deviation: [0, 0, 0, 0, 240, 0, -240, 0]
