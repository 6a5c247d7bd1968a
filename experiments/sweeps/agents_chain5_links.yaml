# Issue 15, M agents: five carts in a chain with their reference updates on a
# delayed, lossy network (experiments/agents/chain_5_lossy_links.yaml: Gaussian
# delay 150 / 80 ms, loss 0.1), 200 seeds: the random part is the network's
# delays and losses, the start is the file's. loss_90 loses nine updates in
# ten (the same delays): an agent then runs mostly on its neighbours'
# references extrapolated by F_jj, which chapter 4's guarantee does not cover.
#   netsim sweep experiments/sweeps/agents_chain5_links.yaml --out runs/agents_links --workers 1
#   netsim report runs/agents_links
name: "agents: chain of 5, lossy links between agents"
base: ../agents/chain_5_lossy_links.yaml
seed: 1516
replicates: 200
retries: 1
timeout_s: 600
variants:
  lossy_links: {}
  loss_90: {set: {networks.links.loss.p: 0.9}}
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
  - packets.links.dropped
  - sum(agents.*.references.extrapolated)
  - sum(agents.*.references.never_arrived)
