# chain_5.yaml with the agents' reference updates on a lossy, delayed
# network (the thesis's future work: delays and losses on the links between
# agents). Each update is delayed by a Gaussian of mean 150 ms, std 80 ms
# (truncated at 0; about a quarter arrive after the next step, tau = 0.2 s, has
# needed them) and lost with probability 0.1; an agent extrapolates a missing reference
# by its neighbour's F_jj. The metrics count, per agent and neighbour, the
# updates received, the steps extrapolated, those whose update came late and
# those that never came (agents.<agent>.references).
name: "agents: chain of 5, lossy links between agents"
seed: 0
duration_s: 30.0
networks:
  links:
    model: gaussian
    mean_s: 0.15
    std_s: 0.08
    loss: {model: bernoulli, p: 0.1}
setup:
  kind: dpc_carts
  graph: {kind: chain, agents: 5}
  controller: dpc
  plant: continuous
  start: [[100, -100], [0, 0], [-80, 60], [0, 0], [120, 80]]
  peer_network: links
  design:
    cal_e_shape: [20, 40, 20, 40]
    kaux_decay: 0.8
