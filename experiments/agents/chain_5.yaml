# Five carts in a chain (issue 15: M agents on a spring graph), nominal DPC
# (chapter 4) on the linearised carts, the per-agent design of docs/dpc.md
# ("M agents and graphs"): the thesis's calE (100 mm, 40 mm/s) cannot hold
# two neighbours' tubes, so calE is (20 mm, 40 mm/s) with K_aux by the LMI
# at decay 0.8. Carts 1, 3 and 5 start displaced.
name: "agents: chain of 5, nominal DPC"
seed: 0
duration_s: 30.0
setup:
  kind: dpc_carts
  graph: {kind: chain, agents: 5}
  controller: dpc
  plant: continuous
  start: [[100, -100], [0, 0], [-80, 60], [0, 0], [120, 80]]
  design:
    cal_e_shape: [20, 40, 20, 40]
    kaux_decay: 0.8
