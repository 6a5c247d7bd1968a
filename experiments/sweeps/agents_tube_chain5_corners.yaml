# Issue 15, M agents: output-feedback tube DPC on five carts in a chain
# (experiments/agents/tube_chain_5.yaml: 6.4's UWB delay, v and w) with the
# noise at the corners of its boxes instead of the truncated Gaussians
# (robust_stress.yaml's two corner variants, on five carts):
# - corners: v and w at a random corner of their boxes at every draw
#   (v in -95..90 mm x -75..80 mm, |w| <= 2 mm);
# - constant_corner: v and w each at one corner for the whole run (the worst
#   case for an error that integrates the noise).
# The design covers the whole boxes (docs/dpc.md, "Robust and tube DPC for M > 2").
#   netsim sweep experiments/sweeps/agents_tube_chain5_corners.yaml --out runs/agents_tube_corners --workers 1
#   python -m dpc.plugin.agents_sweep runs/agents_tube_corners
name: "agents: tube DPC on a chain of 5, noise at its boxes' corners"
base: ../agents/tube_chain_5.yaml
seed: 1522
replicates: 100
retries: 1
timeout_s: 1200
variants:
  corners: {set: {setup.case.noise.corners: true}}
  constant_corner: {set: {setup.case.noise.corners: true, setup.case.noise.corner_hold: 1000000}}
metrics:
  - qp.infeasible
  - qp.fallbacks
  - sum(agents.*.tube.exits)
  - max(agents.*.tube.used)
  - max_violation.position_mm
  - max_violation.velocity_mm_s
  - max_violation.force_mN
  - max(agents.*.steady.max_mm)
