# Thesis 6.3 (nominal DPC, UWB measurements with noise v, process noise w, from
# [0 0 0 0 240 0 -240 0], nonlinear carts) with the measurements carried by a
# real MAC instead of the measured delay distribution (issue 14): an IEEE
# 802.15.4 network (2.4 GHz PHY, 250 kbit/s, unslotted CSMA/CA, ACKs,
# TrueTime's ZigBee). Each cart carries its UWB tag, a node of its own
# (tag1, tag2) whose position is the cart's, read from the plant's state in
# mm (cart 2's state is a deviation from its equilibrium l0 (cos 45, sin 45)
# = (353.6, 353.6) mm); the agents run on the host PC beside the 2 x 2 m
# arena, 0.5 m from its left edge. A measurement is a Decawave location
# report (x, y, z as int32 mm and a quality byte: 13 bytes) in an 802.15.4
# MAC frame (11 bytes of header and FCS): 192 bits. Both tags sample every
# tau at the same instants, so they contend for the channel each time.
# The delays this gives, against the thesis's 206.2 / 41.4 ms: docs/networks.md.
name: "6.3 DPC over 802.15.4"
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
