# exit: 2
# error: output.dir: expected a string, got 5 (int)
# args: run {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
output: {dir: 5}
