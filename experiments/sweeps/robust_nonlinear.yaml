# Nominal DPC and output-feedback tube DPC on the nonlinear carts (3.7), the
# plant the thesis's chapter 6 describes (docs/case-study.md), at 6.3/6.4's
# conditions from 240 mm, 500 paired seeds per row. The tube's guarantee is
# proven for the linearised carts (3.9) (robust_comparison.yaml); here the
# linearisation error is an unmodelled disturbance, and these rows measure
# what it does.
#   netsim sweep experiments/sweeps/robust_nonlinear.yaml --out runs/robust_nonlinear
#   python -m dpc.plugin.comparison runs/robust_nonlinear
name: networked DPC on the nonlinear carts
base: ../thesis/6_4_tube_dpc.yaml
seed: 2027
replicates: 500
retries: 1
timeout_s: 600
# Clarabel, the QP backend these tables were measured with (docs/robust-design.md):
# DAQP's plans differ from its by up to 1e-4 relative (docs/dpc.md, The QP)
set: {setup.plant: nonlinear, setup.design.qp_backend: clarabel}
variants:
  nominal_dpc_nonlinear: {set: {setup.controller: dpc}}
  tube_nonlinear: {}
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
