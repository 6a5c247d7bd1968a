# Issue 15, M agents: does nominal DPC on five carts in a chain
# (experiments/agents/chain_5.yaml, ideal links between the agents) hold from
# any start in the box the design admits, not only from the file's one? Nothing
# else is random in this run (no noise, no network), so each replicate draws its
# own start from its seed (setup.random_start): every cart displaced in
# [-A, A] x [-A, A] mm at rest, uniformly inside the box or at one of its four
# corners (each cart its own corner). A = 90 mm, inside what the design
# admits: Algorithm 4.1 finds references from the worst corner pattern
# measured (neighbours at opposite corners of the diagonal, (+A, +A),
# (-A, -A), ...) up to A = 97 mm, and from one displaced cart up to 127-131 mm
# (docs/dpc.md, "M agents: sweeps").
#   netsim sweep experiments/sweeps/agents_chain5_starts.yaml --out runs/agents_starts --workers 1
#   netsim report runs/agents_starts
name: "agents: chain of 5, random starts in the admitted box"
base: ../agents/chain_5.yaml
seed: 1515
replicates: 200
retries: 1
timeout_s: 600
set: {setup.start: null}
variants:
  uniform: {set: {setup.random_start: {half_mm: [90, 90]}}}
  corners: {set: {setup.random_start: {half_mm: [90, 90], corners: true}}}
metrics: &metrics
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
  - sum(agents.*.references.extrapolated)
