# Issue 15, M agents: twenty carts in a ring (experiments/agents/ring_20.yaml,
# ideal links), each replicate from its own start (setup.random_start): every
# cart displaced uniformly in [-40, 40] x [-40, 40] mm at rest. Fewer
# replicates than the chain's: a run costs about 8 times a chain_5 run
# (Algorithm 4.1 for 20 agents from each new start, 20 agents' QPs per step;
# docs/dpc.md, "M agents: sweeps").
#   netsim sweep experiments/sweeps/agents_ring20_starts.yaml --out runs/agents_ring --workers 1
#   netsim report runs/agents_ring
name: "agents: ring of 20, random starts"
base: ../agents/ring_20.yaml
seed: 1518
replicates: 30
retries: 1
timeout_s: 900
set: {setup.start: null, setup.random_start: {half_mm: [40, 40]}, duration_s: 30}
variants:
  uniform: {}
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
