# exit: 2
# error: unrecognized arguments: --outt
# args: run {file} --outt {tmp}/run
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
