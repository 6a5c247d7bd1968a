# Thesis 7.2: robust networked DPC on the E-PUCK replica, the robots starting
# "from the limits of the arena" side by side, "facing the same direction"
# (theta1 = theta2 = 0). Tube DPC (docs/robust-design.md, section 1) at the
# real UWB noise. Both robots are displaced by the same (+600, -600) mm from
# their equilibria (0, 0) and (353.6, 353.6) mm: robot 1 at (600, -600),
# robot 2 at (953.6, -246.4) mm, 46 mm from the arena's wall, with the spring
# at its rest length. The tightened set Xhat reaches +-605 mm per axis.
name: "7.2 replica, adjacent positions"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_replica
  controller: tube_dpc
  p0_deviation: [[600, -600], [600, -600]]
  theta0: [0.0, 0.0]
  uwb_network: uwb
  settling_band_mm: 25
