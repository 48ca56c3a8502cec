# exit: 2
# error: is a file, not a run directory
# args: report {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
