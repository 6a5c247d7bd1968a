# Twenty carts in a ring (issue 15: M agents on a spring graph), nominal DPC
# (chapter 4) on the linearised carts, the per-agent design of docs/dpc.md
# ("M agents and graphs"): calE (20 mm, 40 mm/s), K_aux by the LMI at decay
# 0.8. The ring rests on a regular 20-gon of side l0 = 500 mm; every fourth
# cart starts displaced radially, the others at rest.
name: "agents: ring of 20, nominal DPC"
seed: 0
duration_s: 20.0
setup:
  kind: dpc_carts
  graph: {kind: ring, agents: 20}
  controller: dpc
  plant: continuous
  # radial displacements (the springs are tangential): outwards 80 mm, inwards
  # 80 mm, outwards 100, inwards 60, outwards 90 for carts 1, 5, 9, 13, 17;
  # Algorithm 4.1 finds no references from 100 mm along a spring (docs/dpc.md)
  start: [[0, 80], [0, 0], [0, 0], [0, 0],
          [76.1, -24.7], [0, 0], [0, 0], [0, 0],
          [-58.8, -80.9], [0, 0], [0, 0], [0, 0],
          [-35.3, 48.5], [0, 0], [0, 0], [0, 0],
          [85.6, 27.8], [0, 0], [0, 0], [0, 0]]
  design:
    cal_e_shape: [20, 40, 20, 40]
    kaux_decay: 0.8
