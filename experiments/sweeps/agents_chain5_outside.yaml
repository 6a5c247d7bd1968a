# Issue 15, M agents: starts outside the box the design admits are refused at
# set-up, with the reason, not run. chain_5.yaml (ideal links, no noise):
# - cart1_110_150: cart 1 at (130, 0) mm displaced uniformly by +-20 mm on
#   both axes (x in 110-150 mm, around the 130.7 mm measured for cart 1
#   alone along x), every other cart uniformly within +-20 mm of rest;
# - corners_110: every cart at a random corner of the 110 mm box (the
#   alternating diagonal corners are admitted up to 97.3 mm, the
#   anti-diagonal up to 105.5 mm; docs/dpc.md, "M agents: sweeps").
# A refused run is a failed run of the journal whose error is Algorithm
# 4.1's: which agent's i-DPC problem was infeasible, at which N (set-up
# failures are deterministic and not retried).
#   netsim sweep experiments/sweeps/agents_chain5_outside.yaml --out runs/agents_outside --workers 1
#   python -m dpc.plugin.agents_sweep runs/agents_outside
name: "agents: chain of 5, starts outside the admitted box"
base: ../agents/chain_5.yaml
seed: 1520
replicates: 50
retries: 0
timeout_s: 600
set: {setup.start: [[130, 0], [0, 0], [0, 0], [0, 0], [0, 0]]}
variants:
  cart1_110_150: {set: {setup.random_start: {half_mm: [20, 20]}}}
  corners_110: {set: {setup.start: null,
                      setup.random_start: {half_mm: [110, 110], corners: true}}}
metrics:
  - qp.infeasible
  - qp.fallbacks
  - sum(agents.*.tube.exits)
  - sum(agents.*.tube.unchecked)
  - max(agents.*.tube.used)
  - max_violation.position_mm
  - max_violation.velocity_mm_s
  - max_violation.force_mN
  - max(agents.*.steady.max_mm)
  - settling_time_s
