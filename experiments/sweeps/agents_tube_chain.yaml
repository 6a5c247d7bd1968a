# Issue 15, M agents: output-feedback tube DPC on chains of 3 and 5 carts
# (experiments/agents/tube_chain_3.yaml, tube_chain_5.yaml), 20 seeds each: the
# random part is 6.4's UWB delays and measurement and process noise. Setting
# up is slow the first time (the design and the initial references: about
# 80 s for 3 carts, 210 s for 5, then cached on disk), a run a few seconds.
#   netsim sweep experiments/sweeps/agents_tube_chain.yaml --out runs/agents_tube --workers 1
name: "agents: tube DPC on chains of 3 and 5"
base: ../agents/tube_chain_3.yaml
seed: 1519
replicates: 20
retries: 1
timeout_s: 1200
variants:
  chain_3: {}
  chain_5: {experiment: ../agents/tube_chain_5.yaml}
metrics:
  - qp.infeasible
  - qp.fallbacks
  - sum(agents.*.tube.exits)
  - max(agents.*.tube.used)
  - max_violation.velocity_mm_s
  - max_violation.force_mN
  - max(agents.*.steady.max_mm)
