# exit: 2
# error: control.grid_spacing: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {grid_spacing: 0}
