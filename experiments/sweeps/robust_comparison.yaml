# Which networked DPC is robust at the real UWB noise? Thesis 6.3/6.4's
# conditions (the UWB delay 206.2 / 41.4 ms, v and w from the thesis's
# covariances in their boxes, the linearised carts) from the thesis's start
# [0 0 0 0 240 0 -240 0], 500 paired seeds per row (replicate r of every row
# runs on the same seed: the same delays and noise draws).
#   netsim sweep experiments/sweeps/robust_comparison.yaml --out runs/robust_comparison
#   python -m dpc.plugin.comparison runs/robust_comparison      # the table of docs/robust-design.md
# Rows whose design is empty, or whose start is outside the feasible region,
# fail at set-up with the reason (the table says which).
name: robust networked DPC at the real noise
base: ../thesis/6_4_tube_dpc.yaml
seed: 2027
replicates: 500
# the linearised carts (3.9), where the tube's guarantee is proven (the base
# file runs the nonlinear carts; robust_nonlinear.yaml measures those)
# Clarabel, the QP backend these tables were measured with (docs/robust-design.md):
# DAQP's plans differ from its by up to 1e-4 relative (docs/dpc.md, The QP)
set: {setup.plant: continuous, setup.design.qp_backend: clarabel}
retries: 1
timeout_s: 600
variants:
  nominal_dpc: {set: {setup.controller: dpc}}
  dpc_predictor: {set: {setup.controller: robust_dpc, setup.design.robust: false}}
  ch5_as_written: {set: {setup.controller: robust_dpc, setup.design.robust: true}}
  ch5_largest_bound:
    set: {setup.controller: robust_dpc, setup.design.robust: true,
          setup.design.kaux_decay: 0.95, setup.design.v_bound: [0.5, 0.5]}
  tube_L1: {set: {setup.tube.L: 1.0}}
  tube: {}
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
