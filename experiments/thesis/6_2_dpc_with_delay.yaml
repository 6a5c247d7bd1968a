# Thesis 6.2: nominal DPC with the UWB measurement delay (206.2 / 41.4 ms).
name: "6.2 DPC with delay"
seed: 0
duration_s: 60.0
networks:
  uwb: {model: gaussian, mean_s: 0.2062, std_s: 0.0414}
setup:
  kind: dpc_carts
  controller: dpc
  plant: continuous
  sensor_network: uwb
