# Issue 15, M agents: twenty carts in a ring (experiments/agents/ring_20.yaml,
# ideal links) from random corners of a 60 mm box: every cart at (+-60, +-60)
# mm, its own corner per replicate (setup.random_start), at rest. The box is
# the measured one's with a margin (python -m dpc.plugin.admitted_box, docs/dpc.md,
# "M agents: sweeps"): every cart at alternating corners (+a, +a), (-a, -a),
# ... is admitted up to a = 86.3 mm; one cart alone along its spring up to
# 96.5 mm, and a box of half-width 60 reaches at most 60 sqrt 2 = 84.9 mm in
# any direction. The patterns measured are not every pattern: a refused start
# is a failed run with its reason.
#   netsim sweep experiments/sweeps/agents_ring20_corners.yaml --out runs/agents_ring_corners --workers 1
#   python -m dpc.plugin.agents_sweep runs/agents_ring_corners
name: "agents: ring of 20, random corners of the 60 mm box"
base: ../agents/ring_20.yaml
seed: 1523
replicates: 30
retries: 1
timeout_s: 900
set: {setup.start: null, setup.random_start: {half_mm: [60, 60], corners: true},
      duration_s: 30}
variants:
  corners: {}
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
