# Issue 15, M agents: the worst cases together. Five carts in a chain start at
# random corners of the box the design admits (agents_chain5_starts.yaml:
# every cart at (+-90, +-90) mm, drawn per replicate: replicate r starts where
# that sweep's corners run r does) and their reference
# updates travel over
# - corners_loss_90: the lossy links of chain_5_lossy_links.yaml (Gaussian
#   150 / 80 ms) losing nine updates in ten;
# - corners_delay_3tau: a constant 0.6 s, three times tau: every update three
#   steps late, so each step runs on references extrapolated by F_jj for its
#   last three stages. (Up to tau, 0.2 s, every update arrives before the step
#   that needs it, an update of x~(k+N) sent at step k being first needed at
#   step k+1: a constant 0.2 s extrapolates nothing, docs/dpc.md.)
#   netsim sweep experiments/sweeps/agents_chain5_adversarial.yaml --out runs/agents_adversarial --workers 1
#   netsim report runs/agents_adversarial
name: "agents: chain of 5, corner starts and links at their limits"
base: ../agents/chain_5_lossy_links.yaml
seed: 1515   # agents_chain5_starts.yaml's: replicate r starts where its corners run r does
replicates: 200
retries: 1
timeout_s: 600
set: {setup.start: null, setup.random_start: {half_mm: [90, 90], corners: true}}
variants:
  corners_loss_90: {set: {networks.links.loss.p: 0.9}}
  corners_delay_3tau: {set: {networks.links: {model: constant, delay_s: 0.6}}}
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
  - sum(agents.*.references.extrapolated)
  - sum(agents.*.references.never_arrived)
