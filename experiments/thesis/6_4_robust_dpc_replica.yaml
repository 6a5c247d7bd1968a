# Thesis 6.4 on the E-PUCK replica: robust networked DPC with the UWB delay
# (206.2 / 41.4 ms) and noise, process noise, forces over Bluetooth, the robots'
# firmware loop and wheel saturation (chapter 7's set-up, 6.4's start).
# This is the file benchmarks/experiment.py times.
name: "6.4 robust DPC on the replica"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_replica
  controller: robust_dpc
  p0_deviation: [[0, 0], [120, -120]]
  theta0: [1.5707963267948966, 0.0]
  uwb_network: uwb
  settling_band_mm: 25
