# Thesis 6.2: nominal DPC with the UWB measurement delay (206.2 / 41.4 ms), on
# the nonlinear carts (3.7): the thesis sees "significant oscillations in the
# tracking of the positions for both carts", which only (3.7) can give from
# this start (cart 2 is displaced perpendicular to the spring, so the
# linearised spring (3.9) puts no force on cart 1, which then never moves;
# docs/case-study.md, "Which plant each file runs").
name: "6.2 DPC with delay"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  controller: dpc
  plant: nonlinear
  sensor_network: uwb
