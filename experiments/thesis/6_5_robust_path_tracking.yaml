# Thesis 6.5: robust networked DPC making the carts follow a path through
# "configurations far from the equilibria", from the thesis's start
# [0 0 0 0 240 0 -240 0], with 6.4's conditions (UWB delay, v and w in their
# boxes, the nonlinear carts (3.7)) and output-feedback tube DPC.
# The waypoints (deviations from the equilibria, mm) stretch the spring along
# its axis (45 degrees) by 283 mm, carry the stretched pair 100 mm along x,
# compress it by 141 mm and come back, 25 s apart; each goal moves at 15 mm/s. The agents
# track the team's goal path (dpc.mpc.paths.GoalPath): a trajectory of the
# nominal model through these waypoints, held against the spring by the
# force that balances it (docs/robust-design.md, "Path tracking").
name: "6.5 robust DPC path tracking"
seed: 0
duration_s: 125.0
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
  goals:
    times_s: [0, 25, 50, 75, 100]
    positions:
      - [[0, 0], [0, 0]]
      - [[-100, -100], [100, 100]]
      - [[0, -100], [200, 100]]
      - [[50, 50], [-50, -50]]
      - [[0, 0], [0, 0]]
    max_rate_mm_s: 15
