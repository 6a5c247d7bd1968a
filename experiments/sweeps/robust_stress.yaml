# Stress runs of output-feedback tube DPC (robust_comparison.yaml's "tube"
# row) at the worst cases its guarantee covers, 200 seeds each:
# - corners: v and w at random corners of their boxes at every draw;
# - constant_corner: v and w each at one corner for the whole run (the
#   worst case for an error that integrates the noise);
# - delay_limit: every UWB measurement 0.49 s late, so that the newest one at
#   every control instant is 0.5 s old, the age bound itself: the oldest a
#   measurement the design uses can be (measurements come every 0.1 s; any
#   delay in (0.4, 0.5) s gives that age, and 0.5 s is refused: no
#   measurement would be young enough);
# - corners_at_delay_limit, constant_corner_at_delay_limit: both at once.
#   netsim sweep experiments/sweeps/robust_stress.yaml --out runs/robust_stress
#   python -m dpc.plugin.comparison runs/robust_stress
name: tube DPC stress runs
base: ../thesis/6_4_tube_dpc.yaml
seed: 2028
replicates: 200
# the linearised carts (3.9), where the tube's guarantee is proven (the base
# file runs the nonlinear carts; robust_nonlinear.yaml measures those)
# Clarabel, the QP backend these tables were measured with (docs/robust-design.md):
# DAQP's plans differ from its by up to 1e-4 relative (docs/dpc.md, The QP)
set: {setup.plant: continuous, setup.design.qp_backend: clarabel}
retries: 1
timeout_s: 600
variants:
  corners: {set: {setup.case.noise.corners: true}}
  constant_corner: {set: {setup.case.noise.corners: true, setup.case.noise.corner_hold: 1000000}}
  delay_limit: {set: {networks.uwb: {model: constant, delay_s: 0.49}}}
  # both at once: the noise at its box's corners and every measurement at the age bound
  corners_at_delay_limit:
    set: {setup.case.noise.corners: true, networks.uwb: {model: constant, delay_s: 0.49}}
  constant_corner_at_delay_limit:
    set: {setup.case.noise.corners: true, setup.case.noise.corner_hold: 1000000,
          networks.uwb: {model: constant, delay_s: 0.49}}
metrics:
  - qp.infeasible
  - qp.fallbacks
  - sum(agents.*.tube.exits)
  - sum(agents.*.estimate_error.exits)
  - max(agents.*.tube.used)
  - max(agents.*.violations.velocity.worst_mm_s)
  - max(agents.*.violations.force.worst_mN)
