# exit: 2
# error: output.directory: unknown key (known: dir)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
output: {directory: runs/x}
