# exit: 2
# error: control.integration: expected one of exact, thesis-grid, got 'grid'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {integration: grid}
