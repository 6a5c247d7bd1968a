# Thesis 6.3 over 802.15.4 (6_3_dpc_over_802154.yaml, which explains the set-up)
# with the UWB system's own latency put back as a pre-processing delay of
# each tag: 202.3 ms, the thesis's 206.2 ms mean less the 3.9 ms mean the MAC
# gives on its own. A pre-processing delay is a constant (TrueTime's
# predelay), so the mean matches and the spread stays the MAC's (2.6 ms
# against the thesis's 41.4 ms): docs/networks.md.
name: "6.3 DPC over 802.15.4, the UWB latency as a pre-processing delay"
seed: 0
duration_s: 60.0
networks:
  uwb:
    model: zigbee
    positions:
      agent1: [-1.5, 0.0]
      agent2: [-1.5, 0.0]
      tag1: {plant: carts, state: [0, 2], scale_m: 0.001}
      tag2: {plant: carts, state: [4, 6], scale_m: 0.001, offset_m: [0.35355, 0.35355]}
    path_loss: {model: log_distance, exponent: 3.0}
    pre_delay_s: {tag1: 0.2023, tag2: 0.2023}
setup:
  kind: dpc_carts
  controller: dpc
  plant: nonlinear
  x0_deviation: [0, 0, 0, 0, 240, 0, -240, 0]
  sensor_network: uwb
  tag_nodes: true
  measurement_bits: 192
  measurement_noise: true
  process_noise: true
  settling_band_mm: 25
