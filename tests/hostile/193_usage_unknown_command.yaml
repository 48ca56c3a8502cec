# exit: 2
# error: argument COMMAND: invalid choice: 'runn'
# args: runn {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
