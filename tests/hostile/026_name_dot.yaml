# exit: 2
# error: name: expected a file-name-safe run name
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
name: '..'
