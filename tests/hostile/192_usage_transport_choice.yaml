# exit: 2
# error: argument --transport: invalid choice: 'bogus'
# args: run {file} --transport bogus
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
