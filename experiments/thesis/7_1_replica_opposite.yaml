# Thesis 7.1: robust networked DPC on the E-PUCK replica, the robots "placed
# at the limits of the arena, oriented facing each other" (theta1 = pi/2,
# theta2 = 0). Tube DPC (docs/robust-design.md, section 1) at the real UWB
# noise. The arena is +-1000 mm about its centre (4.3); the equilibria are
# (0, 0) and (353.6, 353.6) mm, so the robots start in opposite corners,
# robot 1 at (-600, -600) and robot 2 at (953.6, 953.6) mm, 600 mm per axis
# from their equilibria along the spring's axis (the spring stretched from
# 500 mm to 2197 mm, pulling with 170 mN from t = 0). The tightened set Xhat
# reaches +-605 mm per axis, so this is as far out as the design allows.
name: "7.1 replica, opposite positions"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_replica
  controller: tube_dpc
  p0_deviation: [[-600, -600], [600, 600]]
  theta0: [1.5707963267948966, 0.0]
  uwb_network: uwb
  settling_band_mm: 25
