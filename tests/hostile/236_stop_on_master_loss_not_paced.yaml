# exit: 2
# error: --stop-on-master-loss: only for a paced decentralised zenoh team
# args: run {file} --out {tmp}/r --stop-on-master-loss 1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
