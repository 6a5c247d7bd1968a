# Issue 15, M agents: five carts in a chain whose reference updates never
# arrive: chain_5_lossy_links.yaml's links (Gaussian 150 / 80 ms) losing
# every update (loss 1.0). From the first step on, every neighbour's
# reference beyond Algorithm 4.1's initial horizon is extrapolated by its
# F_jj from the last one known (x~_j(N-1)): 8 directed links x 149 steps =
# 1192 extrapolated reference steps a run, none received. Chapter 4's
# guarantee does not cover it; the metrics' tube checks say whether the
# tubes held. Starts as agents_chain5_starts.yaml (the same sweep seed:
# replicate r starts where that sweep's run r of the same variant does), in
# the 90 mm box the design admits (docs/dpc.md, "M agents: sweeps").
#   netsim sweep experiments/sweeps/agents_chain5_no_links.yaml --out runs/agents_no_links --workers 1
#   python -m dpc.plugin.agents_sweep runs/agents_no_links
name: "agents: chain of 5, every reference update lost"
base: ../agents/chain_5_lossy_links.yaml
seed: 1515   # agents_chain5_starts.yaml's
replicates: 100
retries: 1
timeout_s: 600
set: {setup.start: null, networks.links.loss.p: 1.0}
variants:
  uniform: {set: {setup.random_start: {half_mm: [90, 90]}}}
  corners: {set: {setup.random_start: {half_mm: [90, 90], corners: true}}}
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
  - packets.links.dropped
  - sum(agents.*.references.received)
  - sum(agents.*.references.extrapolated)
  - sum(agents.*.references.never_arrived)
