# Chapter 7 on the E-PUCK replica from the arena's limits: tube DPC
# (docs/robust-design.md, section 1) with the carts' design, whose guarantee
# is proven for the linearised carts, not for the unicycles' firmware loop,
# its heading estimate and the virtual spring far from its rest length: this
# sweep measures it there, 200 seeds per row.
# - opposite: 7.1 (robots in opposite corners, the spring stretched to 2.2 m);
# - adjacent: 7.2 (side by side, 46 mm from the wall);
# - opposite_corners: 7.1 with v and w at random corners of their boxes.
#   netsim sweep experiments/sweeps/replica_tube.yaml --out runs/replica_tube
#   python -m dpc.plugin.comparison runs/replica_tube
name: tube DPC on the E-PUCK replica from the arena's limits
base: ../thesis/7_1_replica_opposite.yaml
seed: 2029
replicates: 200
# the robots settle within about 30 s (tests/test_replica_experiments.py)
# Clarabel, the QP backend these tables were measured with (docs/robust-design.md):
# DAQP's plans differ from its by up to 1e-4 relative (docs/dpc.md, The QP)
set: {duration_s: 45.0, setup.design.qp_backend: clarabel}
retries: 1
timeout_s: 600
variants:
  opposite: {}
  adjacent: {experiment: ../thesis/7_2_replica_adjacent.yaml}
  opposite_corners: {set: {setup.case.noise.corners: true}}
metrics:
  - settling_time_s
  - max(agents.*.axes.*.overshoot_mm)
  - qp.infeasible
  - qp.fallbacks
  - qp.no_state
  - sum(agents.*.tube.exits)
  - sum(agents.*.tube.checked)
  - sum(agents.*.estimate_error.exits)
  - sum(agents.*.estimate_error.checked)
  - max(agents.*.tube.used)
  - max(agents.*.violations.velocity.worst_mm_s)
  - max(agents.*.violations.force.worst_mN)
  - max(agents.*.violations.position.worst_mm)
  - sum(agents.*.violations.velocity.count)
  - sum(agents.*.violations.force.count)
