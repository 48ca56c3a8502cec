# exit: 2
# error: --out
# args: run {file} --out {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
