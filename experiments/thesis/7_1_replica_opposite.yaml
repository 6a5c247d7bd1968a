# Thesis 7.1: robust networked DPC on the E-PUCK replica, the robots starting
# from opposite positions, facing each other (theta1 = pi/2, theta2 = 0).
# The thesis starts "at the limits of the arena"; with the robust design that
# exists for this case study (docs/robust-design.md) Algorithm 4.1 finds a
# feasible start only within about 200 mm of the equilibria (bisection:
# 200 mm succeeds, 201.6 mm fails, in both directions of 7.1 and 7.2), so the
# robots start 198 mm from their equilibria, on opposite sides of the spring's
# axis: robot 1 at (-140, +140) mm, robot 2 at (+140, -140) mm (deviations).
name: "7.1 replica, opposite positions"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_replica
  controller: robust_dpc
  p0_deviation: [[-140, 140], [140, -140]]
  theta0: [1.5707963267948966, 0.0]
  uwb_network: uwb
  settling_band_mm: 25
